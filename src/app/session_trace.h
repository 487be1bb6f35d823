// A key's way to the screen, timed (session_trace.cpp): when the environment
// variable SCULPT_TRACE names a file, a window session writes there when each
// keyboard event reaches the window thread, when the simulation applies it and
// steps, when a snapshot is handed over, drawn and shown. A debugging aid for
// the latency (docs/sessions.md, "Latency"; tests/bench/latency_bench.py
// reads it); without SCULPT_TRACE it costs one branch an event.
#pragma once

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <mutex>

namespace sculpt {

/// The trace: one line an event, `SECONDS EVENT A B`, SECONDS on the steady
/// clock (CLOCK_MONOTONIC on Linux, so another process's clock compares).
class SessionTrace {
 public:
  /// Opens $SCULPT_TRACE when it is set (a file that cannot be written: a
  /// warning on stderr, no trace).
  SessionTrace();
  ~SessionTrace();
  SessionTrace(const SessionTrace&) = delete;
  SessionTrace& operator=(const SessionTrace&) = delete;
  /// True when events are written.
  bool on() const { return m_file != nullptr; }
  /// Writes `now EVENT a b` (any thread).
  void event(const char* what, std::uint64_t a, std::uint64_t b = 0);

 private:
  std::FILE* m_file = nullptr;
  std::mutex m_mutex;
};

}  // namespace sculpt
