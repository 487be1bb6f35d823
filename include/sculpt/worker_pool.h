// A persistent pool of worker threads for the step's parallel phases.
//
// Threads are started once. A job is a function called with task indices
// 0..task_count-1, spread over the workers and the calling thread, which also
// works; run() returns when every task has finished. The tasks are cut into
// one contiguous block per thread, and thread w runs block w first (the
// caller block 0) before it takes what is left of the others' blocks: on an
// idle machine each thread runs the same index range in every job, so the
// objects or connections it wrote in one phase are still in its own cache in
// the next, and a thread that is late (a busy machine) is relieved. Jobs come every few
// tens of microseconds during a simulation, so an idle worker spins briefly
// (with a pause instruction) before it sleeps on a condition variable; waking
// a sleeping thread costs more than a small job.
//
// Results never depend on which thread ran a task: each task writes only its
// own range or its own buffer (docs/architecture.md, "Determinism").
//
// Threading: run() must be called from one thread at a time, and a task must
// not call run() itself. run() allocates nothing.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <thread>
#include <type_traits>
#include <vector>

namespace sculpt {

class WorkerPool {
 public:
  /// Starts thread_count - 1 workers (the caller is the last); thread_count >= 1.
  explicit WorkerPool(int thread_count = 1);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  /// Threads that run tasks, the caller included.
  int thread_count() const { return static_cast<int>(m_threads.size()) + 1; }

  /// Calls task(t) for t = 0..task_count-1 and waits for all of them. The
  /// task may also take the index of the worker running it, task(t, worker),
  /// worker in [0, thread_count()), 0 being the caller: a task may write a
  /// per-worker buffer, as long as what it writes does not depend on which
  /// worker ran which task.
  template <class Task>
  void run(int task_count, const Task& task) {
    run_erased(task_count, &call_task<Task>, &task);
  }

  /// Calls body(begin, end) over [0, n) cut into thread_count() equal chunks.
  template <class Body>
  void parallel_for(std::size_t n, const Body& body) {
    const int parts = thread_count();
    if (parts == 1 || n < 2) {
      body(std::size_t{0}, n);
      return;
    }
    run(parts, [&](int t) {
      const std::size_t b = n * static_cast<std::size_t>(t) / static_cast<std::size_t>(parts);
      const std::size_t e = n * static_cast<std::size_t>(t + 1) / static_cast<std::size_t>(parts);
      body(b, e);
    });
  }

  /// The machine's hardware threads (at least 1).
  static int hardware_threads();

 private:
  using TaskFn = void (*)(const void* context, int task, int worker);
  template <class Task>
  static void call_task(const void* context, int t, int worker) {
    if constexpr (std::is_invocable_v<const Task&, int, int>) {
      (*static_cast<const Task*>(context))(t, worker);
    } else {
      (*static_cast<const Task*>(context))(t);
    }
  }
  void run_erased(int task_count, TaskFn fn, const void* context);
  void worker_main(int worker);
  // Claims and runs tasks of the job of generation `generation` until none is left.
  void work_on(std::uint32_t generation, int worker);

  // Runs tasks offset + [0, task_count) as one job; task_count <= kMaxBlockTasks per block.
  void run_job(int offset, int task_count, TaskFn fn, const void* context);
  // Claims a task of block `block` of job `generation`; -1 when none is left.
  int claim(int block, std::uint32_t generation);
  static constexpr int kMaxBlockTasks = 0xffff;

  std::vector<std::thread> m_threads;
  // One block of the current job's tasks in one word: bits 32-63 the job
  // generation, 16-31 the block's end, 0-15 its next unclaimed task (so a
  // task can only be claimed for the job it belongs to). One cache line
  // each, so that threads claiming in their own blocks do not contend.
  struct alignas(64) Block {
    std::atomic<std::uint64_t> word{0};
  };
  std::vector<Block> m_blocks;  // (threads)
  // The current job: published before m_state, read after it.
  std::atomic<TaskFn> m_task{nullptr};
  std::atomic<const void*> m_context{nullptr};
  std::atomic<int> m_offset{0};  // added to the block's task numbers
  // The job generation, which workers watch (own cache line: it is read
  // while spinning).
  alignas(64) std::atomic<std::uint32_t> m_state{0};
  alignas(64) std::atomic<int> m_unfinished{0};
  std::atomic<bool> m_stop{false};
  // Workers asleep on m_wake. Atomic, so that run() takes the mutex only
  // when some worker sleeps (a sleeper counts itself, then looks at
  // m_state; run() opens the job, then looks at the count: both sequentially
  // consistent, so one of them sees the other).
  std::atomic<int> m_sleepers{0};
  std::mutex m_mutex;  // guards sleeping only
  std::condition_variable m_wake;
};

/// A worker's list, held on the stack of the thread that appends to it and
/// given back at the end of the scope: the buffers are swapped, nothing is
/// allocated or copied. Per-worker vectors stored side by side share cache
/// lines through their own words (begin, end, capacity), so appending to them
/// in place from several threads would make those lines bounce between
/// cores; appending to this local copy keeps each thread's writes its own.
template <class T>
struct OwnList {
  explicit OwnList(std::vector<T>& home) : home(home) { list.swap(home); }
  ~OwnList() { list.swap(home); }
  OwnList(const OwnList&) = delete;
  OwnList& operator=(const OwnList&) = delete;
  std::size_t size() const { return list.size(); }
  std::vector<T>& home;
  std::vector<T> list;
};

}  // namespace sculpt
