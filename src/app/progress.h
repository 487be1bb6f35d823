// The progress line of long commands on stderr (`run`, headless sessions,
// export-lammps): on a terminal one line redrawn at most twice a second;
// otherwise, when the command asks for it (`run`, whose output often goes to
// a log), a line after 1 s and then every 10 s; else nothing.
#pragma once

#include <chrono>

namespace sculpt {

class ProgressLine {
 public:
  /// What to do when stderr is not a terminal.
  enum class Piped { kQuiet, kLines };
  explicit ProgressLine(Piped piped = Piped::kQuiet);
  /// Clears the terminal line.
  ~ProgressLine();
  ProgressLine(const ProgressLine&) = delete;
  ProgressLine& operator=(const ProgressLine&) = delete;

  /// True when a line is due now; cheap (one clock read), but callers ask
  /// every few hundred steps, not every step.
  bool due();
  /// True when stderr is a terminal.
  bool terminal() const { return m_terminal; }
  /// Seconds since the line was made.
  double elapsed() const;
  /// Shows `format, ...` (printf): redrawn in place on a terminal, as a line
  /// of its own otherwise. Call after due() returned true.
  void show(const char* format, ...) __attribute__((format(printf, 2, 3)));
  /// Removes the terminal line, if one is drawn (before other output).
  void clear();

 private:
  using Clock = std::chrono::steady_clock;
  bool m_terminal;
  bool m_lines;  // a line is written when due (a terminal, or Piped::kLines)
  Clock::time_point m_start = Clock::now();
  Clock::time_point m_last = m_start;
  bool m_drawn = false;  // a terminal line is shown
  int m_width = 0;       // its length
};

}  // namespace sculpt
