// The progress line of long commands (src/app/progress.h).
#include "progress.h"

#include <cstdarg>
#include <cstdio>
#include <unistd.h>

namespace sculpt {
namespace {

/// Seconds between lines when stderr is not a terminal (the first after 1 s).
constexpr double kPipedLineSeconds = 10.0;
/// Seconds between redraws on a terminal (the first after this too).
constexpr double kTerminalSeconds = 0.5;

}  // namespace

ProgressLine::ProgressLine(Piped piped)
    : m_terminal(isatty(STDERR_FILENO) != 0), m_lines(m_terminal || piped == Piped::kLines) {}

ProgressLine::~ProgressLine() { clear(); }

double ProgressLine::elapsed() const { return std::chrono::duration<double>(Clock::now() - m_start).count(); }

bool ProgressLine::due() {
  if (!m_lines) return false;
  const Clock::time_point now = Clock::now();
  const double since = std::chrono::duration<double>(now - m_last).count();
  const double wait = m_terminal ? kTerminalSeconds : (m_last == m_start ? 1.0 : kPipedLineSeconds);
  if (since <= wait) return false;
  m_last = now;
  return true;
}

void ProgressLine::show(const char* format, ...) {
  char line[256];
  std::va_list args;
  va_start(args, format);
  const int n = std::vsnprintf(line, sizeof line, format, args);
  va_end(args);
  if (n < 0) return;
  if (m_terminal) {
    // Spaces over the rest of a longer line drawn before.
    std::fprintf(stderr, "\r%s%*s", line, m_width > n ? m_width - n : 0, "");
    m_width = n;
    m_drawn = true;
  } else {
    std::fprintf(stderr, "%s\n", line);
  }
  std::fflush(stderr);
}

void ProgressLine::clear() {
  if (!m_drawn) return;
  std::fprintf(stderr, "\r%*s\r", m_width, "");
  std::fflush(stderr);
  m_drawn = false;
  m_width = 0;
}

}  // namespace sculpt
