// A thread that does one job at a time in the background: the writing of a
// frame (PNG frames of a run, VTK frames) while the caller goes on stepping.
// The caller hands over a job only once the previous one is done, so it owns
// the job's data again as soon as wait() returns; a writer that falls behind
// slows the caller down instead of piling up frames in memory.
#pragma once

#include <condition_variable>
#include <functional>
#include <mutex>
#include <string>
#include <thread>

namespace sculpt {

/// One background job at a time.
class WriterThread {
 public:
  /// Starts the thread.
  WriterThread();
  /// Waits for the job in hand, then stops the thread.
  ~WriterThread();
  WriterThread(const WriterThread&) = delete;
  WriterThread& operator=(const WriterThread&) = delete;

  /// Waits until the job in hand (if any) is done; returns the message of the
  /// first job that threw (its what()), "" when none did.
  std::string wait();
  /// Waits for the job in hand, then hands `job` to the thread. An exception
  /// it throws is kept as the error wait() returns.
  void post(std::function<void()> job);

 private:
  void loop();

  std::mutex m_mutex;
  std::condition_variable m_cv;
  std::function<void()> m_job;  // the job in hand, while m_busy
  bool m_busy = false;
  bool m_stop = false;
  std::string m_error;
  std::thread m_thread;
};

}  // namespace sculpt
