// Persistent worker threads: started once, spinning briefly then sleeping
// between jobs, joined at the end.
#include <sculpt/worker_pool.h>

#include <algorithm>
#include <chrono>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define SCULPT_PAUSE() _mm_pause()
#else
#define SCULPT_PAUSE() std::this_thread::yield()
#endif

namespace sculpt {

namespace {
// How long an idle worker spins before it sleeps (a step of a small scene
// takes a few tens of microseconds; waking from sleep takes about as long).
constexpr auto kSpinTime = std::chrono::microseconds(200);
// Pause instructions the caller spins for its workers before it yields.
constexpr int kWaitSpins = 2000;

std::uint32_t generation_of(std::uint64_t state) { return static_cast<std::uint32_t>(state >> 32); }
}  // namespace

WorkerPool::WorkerPool(int thread_count) {
  const int workers = std::max(thread_count, 1) - 1;
  m_threads.reserve(static_cast<std::size_t>(workers));
  for (int t = 0; t < workers; ++t) m_threads.emplace_back([this, t] { worker_main(t + 1); });
}

WorkerPool::~WorkerPool() {
  {
    std::lock_guard<std::mutex> lock(m_mutex);
    m_stop.store(true);
  }
  m_wake.notify_all();
  for (std::thread& t : m_threads) t.join();
}

int WorkerPool::hardware_threads() {
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

void WorkerPool::run_erased(int task_count, TaskFn fn, const void* context) {
  if (task_count <= 0) return;
  if (m_threads.empty() || task_count == 1) {
    for (int t = 0; t < task_count; ++t) fn(context, t, 0);
    return;
  }
  // Publish the job, then open it by moving to the next generation.
  m_task.store(fn, std::memory_order_relaxed);
  m_context.store(context, std::memory_order_relaxed);
  m_task_count.store(task_count, std::memory_order_relaxed);
  m_unfinished.store(task_count, std::memory_order_relaxed);
  const std::uint32_t generation = generation_of(m_state.load(std::memory_order_relaxed)) + 1;
  m_state.store(static_cast<std::uint64_t>(generation) << 32, std::memory_order_release);
  {
    std::lock_guard<std::mutex> lock(m_mutex);
    if (m_sleepers > 0) m_wake.notify_all();
  }
  work_on(generation, 0);
  // Wait for the tasks other threads took: spin briefly, then yield the core
  // (on a busy machine the worker we wait for may need it).
  for (int k = 0; m_unfinished.load(std::memory_order_acquire) != 0; ++k) {
    if (k < kWaitSpins) {
      SCULPT_PAUSE();
    } else {
      std::this_thread::yield();
    }
  }
}

void WorkerPool::work_on(std::uint32_t generation, int worker) {
  for (;;) {
    std::uint64_t state = m_state.load(std::memory_order_acquire);
    if (generation_of(state) != generation) return;
    const int count = m_task_count.load(std::memory_order_relaxed);
    const TaskFn fn = m_task.load(std::memory_order_relaxed);
    const void* context = m_context.load(std::memory_order_relaxed);
    const int t = static_cast<int>(state & 0xffffffffu);
    if (t >= count) return;
    // Claim task t of this generation; fails if another thread took it or a
    // new job began, in which case look again.
    if (!m_state.compare_exchange_weak(state, state + 1, std::memory_order_acq_rel)) continue;
    fn(context, t, worker);
    m_unfinished.fetch_sub(1, std::memory_order_acq_rel);
  }
}

void WorkerPool::worker_main(int worker) {
  std::uint32_t seen = 0;
  for (;;) {
    // Spin a while for the next job, then sleep until one comes.
    const auto spin_until = std::chrono::steady_clock::now() + kSpinTime;
    std::uint32_t generation = generation_of(m_state.load(std::memory_order_acquire));
    while (generation == seen && !m_stop.load(std::memory_order_relaxed)) {
      if (std::chrono::steady_clock::now() > spin_until) {
        std::unique_lock<std::mutex> lock(m_mutex);
        ++m_sleepers;
        m_wake.wait(lock, [&] {
          return m_stop.load() || generation_of(m_state.load(std::memory_order_acquire)) != seen;
        });
        --m_sleepers;
      }
      for (int k = 0; k < 64; ++k) SCULPT_PAUSE();
      std::this_thread::yield();
      generation = generation_of(m_state.load(std::memory_order_acquire));
    }
    if (m_stop.load()) return;
    seen = generation;
    work_on(generation, worker);
  }
}

}  // namespace sculpt
