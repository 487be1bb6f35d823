// `sculpt bench`: the paper's timing experiment (its "Results" and Figure 6),
// repeated on this machine.
//
// For each vicinity variant and each number of bars K, the suite of
// bench_suite.h is built from the seed and stepped through a few untimed
// warm-up rounds. Then come `repeats` timing rounds; each round times
// `steps` steps of every point's continuing simulation in turn (the whole
// step, as the paper timed the whole system without its visualization), so
// that other processes on a shared machine disturb all points alike. The
// report gives the median and mean per point with their standard errors, the
// growth f(2n)/f(n) between consecutive points, the ratio of simulated to
// real time and the update rate (1 / time of `steps` steps, the paper's
// definition). It is written as CSV, and Figure 6 as a gnuplot script, which
// is run when gnuplot is on PATH.
#pragma once

#include <sculpt/stepper.h>
#include <sculpt/world.h>

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

namespace CLI {
class App;
class Option;
}

namespace sculpt {

/// Objects of the paper's aggregate.
inline constexpr int kPaperObjects = 425;
/// Connections of the paper's aggregate (ours: 3928, the full 26-neighbour lattice).
inline constexpr int kPaperConnections = 3883;
/// The paper's time for 10 Euler steps of 425 objects, s (two 450 MHz Celerons).
inline constexpr double kPaperTenStepSeconds = 0.22;
/// Simulated time covered by those 10 steps, s (a step of 3.4 ms).
inline constexpr double kPaperSimulatedSeconds = 0.034;
/// The paper's ratio of simulated to real time at 425 objects.
inline constexpr double kPaperRatio = 0.15;
/// The paper's update rate at 425 objects, 1/s.
inline constexpr double kPaperUpdateRate = 4.5;
/// The paper's f(7000)/f(3500) for the half-partition tree.
inline constexpr double kPaperGrowthHalf = 2.25;
/// The paper's f(7000)/f(3500) for the median-partition tree.
inline constexpr double kPaperGrowthMedian = 3.0;

/// What `sculpt bench` runs.
struct BenchOptions {
  std::vector<int> aggregates{1, 2, 4, 8, 16, 32, 64, 128};  ///< bars per data point, ascending, >= 1
  int repeats = 30;                   ///< timings per data point, >= 2
  int steps = 10;                     ///< steps per timing (the paper's 10 Euler iterations), >= 1
  int warmup = 3;                     ///< untimed rounds of `steps` steps per point before the timings, >= 0
  int threads = 1;                    ///< worker threads, >= 1
  std::vector<VicinityMethod> methods{VicinityMethod::kHalf, VicinityMethod::kMedian};  ///< variants
  std::uint64_t seed = 1;             ///< seed of the suite
  double speed = 2.0;                 ///< mean bar speed, m/s (bench_suite.h)
  double time_scale = 1.0;            ///< suite slowed down in time by this factor (bench_suite.h)
  Index brute_max_objects = 7000;     ///< brute force is skipped above this many objects
};

/// One data point: one variant at one number of bars.
struct BenchPoint {
  VicinityMethod method = VicinityMethod::kHalf;  ///< the variant
  int aggregates = 0;                  ///< bars K
  Index objects = 0;                   ///< K * 425
  Index connections = 0;               ///< at the start: K * 3928
  double dt = 0.0;                     ///< time step, s
  std::vector<double> times;           ///< wall seconds of each timing (`steps` steps)
  double mean = 0.0;                   ///< mean of times, s
  double std_error = 0.0;              ///< standard error of the mean, s
  double median = 0.0;                 ///< median of times, s
  double median_error = 0.0;           ///< standard error of the median, s (1.2533 * 1.4826 MAD / sqrt(n))
  double growth = 0.0;                 ///< f(2n)/f(n) of the medians from the previous point (NaN for the first)
  double growth_error = 0.0;           ///< its standard error (propagated from both medians)
  double growth_mean = 0.0;            ///< f(2n)/f(n) of the means (the paper's statistic; NaN for the first)
  double growth_mean_error = 0.0;      ///< its standard error (propagated from both means)
  double sim_real_ratio = 0.0;         ///< simulated seconds per wall second (steps * dt / median)
  double update_rate = 0.0;            ///< 1 / median, updates per second
  double vicinity = 0.0;               ///< mean seconds per timing in the vicinity phase
  double forces = 0.0;                 ///< mean seconds per timing in the force phase
  double integrate = 0.0;              ///< mean seconds per timing in the integration phase
  std::uint64_t created = 0;           ///< contacts created, warm-up included
  std::uint64_t broken = 0;            ///< connections broken, warm-up included
  Index final_connections = 0;         ///< connections after the last timing
  std::uint64_t tree_builds = 0;       ///< vicinity phases that rebuilt the trees, warm-up included
  std::uint64_t vicinity_phases = 0;   ///< vicinity phases run, warm-up included
};

/// The outcome of a run.
struct BenchReport {
  BenchOptions options;                ///< what was run
  int threads = 1;                     ///< threads the stepper used
  std::vector<BenchPoint> points;      ///< by variant (in options order), then by bars
};

/// The reference curves g(n) = a n^2 and h(n) = b n lg(c n) through (0, 0) and
/// the first point (median) of the first variant (the paper's fit).
struct ReferenceFit {
  double n1 = 0.0;  ///< objects of the first point
  double t1 = 0.0;  ///< its median time, s
  double a = 0.0;   ///< g's constant, s
  double b = 0.0;   ///< h's constant, s
  double c = 1.0;   ///< h's constant inside the logarithm: 1 per object
};

/// 1, 2, 4, ... up to max_aggregates (max itself is included when not a power of two).
std::vector<int> doubling_list(int max_aggregates);
/// Parses "1,2,4": ascending distinct counts >= 1; throws std::invalid_argument naming the bad item.
std::vector<int> parse_aggregate_list(const std::string& text);
/// Parses "half,median,brute"; throws std::invalid_argument naming an unknown variant.
std::vector<VicinityMethod> parse_vicinity_list(const std::string& text);

/// Runs the experiment; one line per data point (built, then measured) and per
/// tenth timing round goes to `progress` (null: none), every round in place
/// when `live` is set. Throws std::runtime_error when the simulation diverges.
BenchReport run_bench(const BenchOptions& options, std::FILE* progress, bool live = false);

/// Growth per doubling from (n1, f1 +- e1) to (n2, f2 +- e2): exactly
/// f(2n)/f(n) when n2 = 2 n1, the geometric mean per doubling otherwise.
void growth_between(double n1, double f1, double e1, double n2, double f2, double e2, double& growth,
                    double& error);
/// The data point of variant `m` at `aggregates` bars, or null.
const BenchPoint* find_point(const BenchReport& r, VicinityMethod m, int aggregates);
/// The data points of variant `m`, in the report's order.
std::vector<const BenchPoint*> points_of(const BenchReport& r, VicinityMethod m);

/// The paper's fit of the reference curves to `report`.
ReferenceFit fit_reference(const BenchReport& report);
/// Writes one row per data point (header: variant,aggregates,objects,...). Throws std::runtime_error.
void write_bench_csv(const BenchReport& report, const std::string& path);
/// Writes every single timing (variant,aggregates,objects,timing,seconds). Throws std::runtime_error.
void write_timings_csv(const BenchReport& report, const std::string& path);
/// Writes the gnuplot script of Figure 6, with the data inline; it draws
/// `png_name` relative to the folder it is run in. Throws std::runtime_error.
void write_figure_script(const BenchReport& report, const std::string& path, const std::string& png_name);
/// Prints the table, then the comparison with the paper and the goals.
void print_bench_report(const BenchReport& report, std::FILE* out);
/// Full path of an executable `program` found on PATH, or "" when there is none.
std::string find_on_path(const std::string& program);

/// What run_gnuplot did.
enum class GnuplotResult : std::uint8_t {
  kDrawn,     ///< gnuplot ran the script and exited 0
  kNotFound,  ///< no gnuplot on PATH: nothing was run
  kFailed,    ///< gnuplot exited non-zero (its status goes to *status)
};
/// Runs gnuplot on the script at `script` in the script's folder, so the
/// files the script names are relative to it (`sculpt bench`, `sculpt plot`).
GnuplotResult run_gnuplot(const std::string& script, int* status = nullptr);

/// The `bench` subcommand: registers its options, then runs them.
class BenchCommand {
 public:
  /// Adds `bench` and its options to `app`.
  explicit BenchCommand(CLI::App& app);
  /// True when the parsed command line chose `bench`.
  bool selected() const;
  /// Runs the parsed command; returns the exit status (0, or 1 for a failed run).
  int run();

 private:
  CLI::App* m_command = nullptr;
  const CLI::Option* m_vicinity_option = nullptr;
  std::string m_aggregates;
  std::string m_vicinity = "half,median";
  std::string m_out = "bench-out";
  bool m_full = false;
  BenchOptions m_options;
};

}  // namespace sculpt
