// One background job at a time (include/sculpt/writer_thread.h).
#include <sculpt/writer_thread.h>

#include <exception>

namespace sculpt {

WriterThread::WriterThread() : m_thread([this] { loop(); }) {}

WriterThread::~WriterThread() {
  {
    std::unique_lock<std::mutex> lock(m_mutex);
    m_cv.wait(lock, [this] { return !m_busy; });
    m_stop = true;
  }
  m_cv.notify_all();
  m_thread.join();
}

std::string WriterThread::wait() {
  std::unique_lock<std::mutex> lock(m_mutex);
  m_cv.wait(lock, [this] { return !m_busy; });
  return m_error;
}

void WriterThread::post(std::function<void()> job) {
  std::unique_lock<std::mutex> lock(m_mutex);
  m_cv.wait(lock, [this] { return !m_busy; });
  m_job = std::move(job);
  m_busy = true;
  lock.unlock();
  m_cv.notify_all();
}

void WriterThread::loop() {
  std::unique_lock<std::mutex> lock(m_mutex);
  for (;;) {
    m_cv.wait(lock, [this] { return m_busy || m_stop; });
    if (!m_busy) return;
    lock.unlock();
    std::string error;
    try {
      m_job();
    } catch (const std::exception& e) {
      error = e.what();
    }
    lock.lock();
    if (!error.empty() && m_error.empty()) m_error = error;
    m_busy = false;
    m_cv.notify_all();
  }
}

}  // namespace sculpt
