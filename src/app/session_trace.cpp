// The latency trace of a window session (session_trace.h).
#include "session_trace.h"

#include <cerrno>
#include <cstdlib>
#include <cstring>

namespace sculpt {

SessionTrace::SessionTrace() {
  const char* path = std::getenv("SCULPT_TRACE");
  if (!path || !*path) return;
  m_file = std::fopen(path, "w");
  if (!m_file) std::fprintf(stderr, "warning: SCULPT_TRACE: cannot write %s (%s): no trace\n", path, std::strerror(errno));
}

SessionTrace::~SessionTrace() {
  if (m_file) std::fclose(m_file);
}

void SessionTrace::event(const char* what, std::uint64_t a, std::uint64_t b) {
  if (!m_file) return;
  const double now = std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
  std::lock_guard<std::mutex> lock(m_mutex);
  std::fprintf(m_file, "%.6f %s %llu %llu\n", now, what, static_cast<unsigned long long>(a),
               static_cast<unsigned long long>(b));
}

}  // namespace sculpt
