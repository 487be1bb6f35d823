// The analysis side of the command line (docs/analysis.md): the run log and
// the ParaView series that `run` writes as it goes (--log, --vtk), `sculpt
// plot` of a run log, `sculpt export-lammps` and `sculpt import-lammps`. Kept apart from cli.cpp so
// that `run` and sessions gain them with a few lines each: a session is told
// of its steps through StepObserver (step_observer.h), which RunOutputs is.
#pragma once

#include "step_observer.h"

#include <sculpt/run_log.h>
#include <sculpt/vtk_series.h>
#include <sculpt/stepper.h>
#include <sculpt/world.h>

#include <cstdio>
#include <memory>
#include <optional>
#include <string>

namespace CLI {
class App;
}

namespace sculpt {

/// What `run` writes while it steps.
struct AnalysisCliOptions {
  std::string log;                   ///< --log FILE: the run log (CSV); "" none
  std::optional<long long> log_every;  ///< --log-every N steps (default kDefaultLogEvery)
  std::string vtk;                   ///< --vtk DIR: the ParaView series; "" none
  std::optional<long long> vtk_every;  ///< --vtk-every N steps (default: about 30 frames a simulated second)
};

/// Steps between run log rows when --log-every is not given.
inline constexpr long long kDefaultLogEvery = 100;
/// Where T in a session writes its VTK frames when --vtk is not given.
inline constexpr const char* kDefaultVtkDirectory = "sculpt-vtk";

/// Adds --log, --log-every, --vtk and --vtk-every to `run`.
void add_analysis_options(CLI::App& run, AnalysisCliOptions& options);

/// The outputs of one run (a plain `run`, or a session through StepObserver):
/// a row / frame at the start, every N steps and at the end; T's frames.
class RunOutputs : public StepObserver {
 public:
  /// Opens what the options ask for; throws InputError naming a file that cannot be written.
  explicit RunOutputs(const AnalysisCliOptions& options);
  ~RunOutputs() override;
  /// Writes the first row / frame, of the world before its first step;
  /// `time_step` (s) sets the default VTK frame interval.
  void start(const World& world, const Stepper& stepper, double time_step) override;
  /// After each step: writes what is due at world.step_count.
  void after_step(const World& world, const Stepper& stepper) override;
  /// Writes the last row / frame (unless this step has one) and closes the files.
  void finish(const World& world, const Stepper& stepper) override;
  /// A frame of `world` now (the T key): into the --vtk series, or, without
  /// one, into a series of T's frames only in kDefaultVtkDirectory. Returns its path.
  std::string vtk_frame(const World& world) override;
  /// Prints one line per output (what was written where) to `out`.
  void print_summary(std::FILE* out) const;

 private:
  std::unique_ptr<RunLog> m_log;
  std::unique_ptr<VtkSeries> m_vtk;
  std::unique_ptr<VtkSeries> m_key_vtk;  // T's frames when there is no --vtk (made at the first T)
  std::optional<long long> m_vtk_every_option;
  long long m_vtk_every = 1;
  WorkerPool* m_pool = nullptr;  // the stepper's, as last told (T's frames use it too)
  WorkerPool* frame_pool(const Stepper& stepper);
};

/// The `plot` subcommand: draws a run log to PNG with gnuplot.
class PlotCommand {
 public:
  /// Adds `plot` and its options to `app`.
  explicit PlotCommand(CLI::App& app);
  /// True when the parsed command line chose `plot`.
  bool selected() const;
  /// Runs it; returns the exit status (0; 1 for a bad log or a failed gnuplot).
  int run();

 private:
  CLI::App* m_command = nullptr;
  std::string m_log;
  std::string m_out;
};

/// The `export-lammps` subcommand: a scene or state as a LAMMPS data file and deck.
class ExportLammpsCommand {
 public:
  /// Adds `export-lammps` and its options to `app`.
  explicit ExportLammpsCommand(CLI::App& app);
  /// True when the parsed command line chose `export-lammps`.
  bool selected() const;
  /// Runs it; returns the exit status. Throws InputError for a bad source or directory.
  int run();

 private:
  CLI::App* m_command = nullptr;
  std::string m_source;
  std::string m_directory;
  double m_duration = 0.0;
  long long m_dump_every = 0;
};

/// The `import-lammps` subcommand: the results of an exported deck run in
/// LAMMPS back into the exported source, saved as a state file.
class ImportLammpsCommand {
 public:
  /// Adds `import-lammps` and its options to `app`.
  explicit ImportLammpsCommand(CLI::App& app);
  /// True when the parsed command line chose `import-lammps`.
  bool selected() const;
  /// Runs it; returns the exit status (0). Throws InputError for a bad source, LAMMPS file or state file.
  int run();

 private:
  CLI::App* m_command = nullptr;
  std::string m_source;
  std::string m_directory;
  std::string m_save;
  std::string m_state_out;
};

}  // namespace sculpt
