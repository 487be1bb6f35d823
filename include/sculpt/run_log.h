// The run log (`sculpt run --log FILE --log-every N`): one CSV row every N
// steps of what a long run does over time, the numbers a user plots to see
// whether it settled, blew up or broke: energies, connection counts, pieces,
// the largest strain and the cost of each phase of the step. `sculpt plot`
// draws it (docs/analysis.md lists the columns).
#pragma once

#include <sculpt/stepper.h>
#include <sculpt/world.h>

#include <cstdio>
#include <string>
#include <vector>

namespace sculpt {

/// The log's columns, in order (the CSV header), with their units in the names.
inline constexpr const char* kRunLogHeader =
    "time_s,step,kinetic_J,elastic_J,connections,created,broken,components,largest_strain,"
    "vicinity_ms,forces_ms,integrate_ms,step_ms";

/// One row of the log.
struct RunLogRow {
  double time = 0.0;          ///< simulated time, s
  unsigned long long step = 0;  ///< steps of the world so far
  double kinetic = 0.0;       ///< kinetic energy of the free objects, J
  double elastic = 0.0;       ///< elastic energy of the connections, J
  Index connections = 0;      ///< connections now
  unsigned long long created = 0;  ///< contacts created since the log started
  unsigned long long broken = 0;   ///< connections broken since the log started
  Index components = 0;       ///< connected pieces of free objects (count_components)
  double largest_strain = 0.0;  ///< signed strain (L - l) / l of largest magnitude
  double vicinity_ms = 0.0;   ///< mean wall ms per step since the last row, per phase
  double forces_ms = 0.0;
  double integrate_ms = 0.0;
  double step_ms = 0.0;       ///< the whole step
};

/// Writes the run log: the header when opened, then a row per record().
class RunLog {
 public:
  /// Creates (truncates) `path` and writes the header; throws InputError naming it.
  RunLog(const std::string& path, long long every);
  ~RunLog();
  RunLog(const RunLog&) = delete;
  RunLog& operator=(const RunLog&) = delete;

  /// Steps between rows, >= 1.
  long long every() const { return m_every; }
  /// True when the step just taken (world.step_count) is due for a row.
  bool due(const World& world) const;
  /// Appends the row of `world` now; phase times are the means since the last
  /// row (0 in the first). Flushed, so the file can be followed while it grows.
  /// Throws InputError when the file cannot be written.
  void record(const World& world, const Stepper& stepper);
  /// Appends a last row unless this step already has one; closes the file.
  void finish(const World& world, const Stepper& stepper);
  /// Rows written.
  long long rows() const { return m_rows; }
  /// The file.
  const std::string& path() const { return m_path; }

 private:
  std::string m_path;
  long long m_every;
  std::FILE* m_file = nullptr;
  long long m_rows = 0;
  unsigned long long m_last_step = ~0ull;
  StepCounters m_counters0;   // counters at the log's start
  StepProfile m_profile_last; // profile at the last row
  std::uint64_t m_steps_last = 0;
};

/// Reads a run log back (for `sculpt plot` and tests). Throws InputError
/// naming the file and line when it is not a run log.
std::vector<RunLogRow> read_run_log(const std::string& path);

}  // namespace sculpt
