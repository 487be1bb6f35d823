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

std::uint32_t generation_of(std::uint64_t word) { return static_cast<std::uint32_t>(word >> 32); }
int end_of(std::uint64_t word) { return static_cast<int>((word >> 16) & 0xffffu); }
int next_of(std::uint64_t word) { return static_cast<int>(word & 0xffffu); }
}  // namespace

WorkerPool::WorkerPool(int thread_count) : m_blocks(static_cast<std::size_t>(std::max(thread_count, 1))) {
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
  // A block holds at most kMaxBlockTasks tasks: more run as several jobs.
  const int most = kMaxBlockTasks * static_cast<int>(m_blocks.size());
  for (int offset = 0; offset < task_count; offset += most) {
    run_job(offset, std::min(most, task_count - offset), fn, context);
  }
}

void WorkerPool::run_job(int offset, int task_count, TaskFn fn, const void* context) {
  // Publish the job, its blocks, then open it by moving to the next generation.
  m_task.store(fn, std::memory_order_relaxed);
  m_context.store(context, std::memory_order_relaxed);
  m_offset.store(offset, std::memory_order_relaxed);
  m_unfinished.store(task_count, std::memory_order_relaxed);
  const std::uint32_t generation = m_state.load(std::memory_order_relaxed) + 1;
  const std::size_t parts = m_blocks.size();
  for (std::size_t b = 0; b < parts; ++b) {
    const auto first = static_cast<std::uint64_t>(static_cast<std::size_t>(task_count) * b / parts);
    const auto end = static_cast<std::uint64_t>(static_cast<std::size_t>(task_count) * (b + 1) / parts);
    m_blocks[b].word.store((static_cast<std::uint64_t>(generation) << 32) | (end << 16) | first,
                           std::memory_order_relaxed);
  }
  m_state.store(generation, std::memory_order_seq_cst);
  if (m_sleepers.load(std::memory_order_seq_cst) > 0) {
    std::lock_guard<std::mutex> lock(m_mutex);
    m_wake.notify_all();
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

int WorkerPool::claim(int block, std::uint32_t generation) {
  std::atomic<std::uint64_t>& word = m_blocks[static_cast<std::size_t>(block)].word;
  std::uint64_t w = word.load(std::memory_order_acquire);
  for (;;) {
    if (generation_of(w) != generation || next_of(w) >= end_of(w)) return -1;
    // Fails if another thread took the task, in which case look again.
    if (word.compare_exchange_weak(w, w + 1, std::memory_order_acq_rel, std::memory_order_acquire)) return next_of(w);
  }
}

void WorkerPool::work_on(std::uint32_t generation, int worker) {
  // The worker's own block first, then the others' in turn.
  const int parts = static_cast<int>(m_blocks.size());
  for (int k = 0; k < parts; ++k) {
    const int block = worker + k < parts ? worker + k : worker + k - parts;
    for (;;) {
      const int t = claim(block, generation);
      if (t < 0) break;
      // A claimed task belongs to this generation, whose job cannot end
      // before the task does: the job's fields are still this job's.
      const TaskFn fn = m_task.load(std::memory_order_relaxed);
      const void* context = m_context.load(std::memory_order_relaxed);
      fn(context, m_offset.load(std::memory_order_relaxed) + t, worker);
      m_unfinished.fetch_sub(1, std::memory_order_acq_rel);
    }
  }
}

void WorkerPool::worker_main(int worker) {
  std::uint32_t seen = 0;
  for (;;) {
    // Spin a while for the next job, then sleep until one comes.
    const auto spin_until = std::chrono::steady_clock::now() + kSpinTime;
    std::uint32_t generation = m_state.load(std::memory_order_acquire);
    while (generation == seen && !m_stop.load(std::memory_order_relaxed)) {
      if (std::chrono::steady_clock::now() > spin_until) {
        std::unique_lock<std::mutex> lock(m_mutex);
        m_sleepers.fetch_add(1, std::memory_order_seq_cst);
        m_wake.wait(lock, [&] { return m_stop.load() || m_state.load(std::memory_order_seq_cst) != seen; });
        m_sleepers.fetch_sub(1, std::memory_order_relaxed);
      }
      for (int k = 0; k < 16; ++k) {
        SCULPT_PAUSE();
        if (m_state.load(std::memory_order_relaxed) != seen) break;
      }
      generation = m_state.load(std::memory_order_acquire);
      if (generation == seen) std::this_thread::yield();
    }
    if (m_stop.load()) return;
    seen = generation;
    work_on(generation, worker);
  }
}

}  // namespace sculpt
