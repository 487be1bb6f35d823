// Persistent worker threads: started once, woken per job, joined at the end.
#include <sculpt/worker_pool.h>

#include <algorithm>

namespace sculpt {

WorkerPool::WorkerPool(int thread_count) {
  const int workers = std::max(thread_count, 1) - 1;
  m_threads.reserve(static_cast<std::size_t>(workers));
  for (int t = 0; t < workers; ++t) m_threads.emplace_back([this] { worker_main(); });
}

WorkerPool::~WorkerPool() {
  {
    std::lock_guard<std::mutex> lock(m_mutex);
    m_stop = true;
  }
  m_wake.notify_all();
  for (std::thread& t : m_threads) t.join();
}

int WorkerPool::hardware_threads() {
  return std::max(1u, std::thread::hardware_concurrency());
}

void WorkerPool::run_erased(int task_count, TaskFn fn, const void* context) {
  if (task_count <= 0) return;
  if (m_threads.empty() || task_count == 1) {
    for (int t = 0; t < task_count; ++t) fn(context, t);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(m_mutex);
    m_task = fn;
    m_context = context;
    m_task_count = task_count;
    m_next_task = 0;
    m_unfinished = task_count;
    ++m_generation;
  }
  m_wake.notify_all();
  work_on_current_job();
  std::unique_lock<std::mutex> lock(m_mutex);
  m_done.wait(lock, [this] { return m_unfinished == 0; });
  m_task = nullptr;
}

void WorkerPool::work_on_current_job() {
  // Take tasks one at a time until none are left; which thread runs which
  // task does not matter, since every task writes only its own output.
  for (;;) {
    int t;
    TaskFn fn;
    const void* context;
    {
      std::lock_guard<std::mutex> lock(m_mutex);
      if (m_task == nullptr || m_next_task >= m_task_count) return;
      t = m_next_task++;
      fn = m_task;
      context = m_context;
    }
    fn(context, t);
    bool last;
    {
      std::lock_guard<std::mutex> lock(m_mutex);
      last = --m_unfinished == 0;
    }
    if (last) m_done.notify_all();
  }
}

void WorkerPool::worker_main() {
  unsigned seen = 0;
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(m_mutex);
      m_wake.wait(lock, [&] { return m_stop || m_generation != seen; });
      if (m_stop) return;
      seen = m_generation;
    }
    work_on_current_job();
  }
}

}  // namespace sculpt
