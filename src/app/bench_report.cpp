// The report of `sculpt bench` (bench.h): the table of data points and the
// goals (the ratio against the paper's, the growth per doubling) checked
// against what was measured.
#include "bench.h"

#include <sculpt/names.h>

#include <algorithm>
#include <cmath>

namespace sculpt {

namespace {

constexpr int kGoalMaxAggregates = 128;       // the growth goal is stated over 1..128 bars
constexpr double kGoalRatioFactor = 100.0;    // the ratio goal: 100 x the paper's
constexpr double kGoalGrowth = 2.1;           // the growth goal: f(2n)/f(n) <= 2.1
constexpr double kPaperStep = kPaperSimulatedSeconds / 10.0;  // s

}  // namespace

void print_bench_report(const BenchReport& report, std::FILE* out) {
  const BenchOptions& o = report.options;
  std::fprintf(out,
               "\nTimes are for %d steps. f(2n)/f(n), sim/real and updates/s come from the medians, which other "
               "processes\non a shared machine disturb far less than the means; the mean +- standard error is "
               "the paper's statistic.\n",
               o.steps);
  std::fprintf(out, "\n%-7s %5s %8s %11s %10s %8s %10s %8s %-16s %9s %10s %8s %7s\n", "variant", "bars",
               "objects", "connections", "median ms", "+-se", "mean ms", "+-se", "f(2n)/f(n)", "sim/real",
               "updates/s", "created", "broken");
  for (const BenchPoint& p : report.points) {
    char growth[32] = "-";
    if (std::isfinite(p.growth)) std::snprintf(growth, sizeof growth, "%.3f +- %.3f", p.growth, p.growth_error);
    std::fprintf(out, "%-7s %5d %8u %11u %10.4g %8.2g %10.4g %8.2g %-16s %9.4g %10.4g %8llu %7llu\n",
                 name_of(p.method), p.aggregates, p.objects, p.connections, 1e3 * p.median,
                 1e3 * p.median_error, 1e3 * p.mean, 1e3 * p.std_error, growth, p.sim_real_ratio, p.update_rate,
                 static_cast<unsigned long long>(p.created), static_cast<unsigned long long>(p.broken));
  }
  if (report.points.empty()) return;

  // The paper's 425-object point against ours.
  std::fprintf(out,
               "\nThe paper at 425 objects (2 x 450 MHz Celeron): %.2f s for 10 Euler steps covering %.3f s "
               "(step %.1f ms): ratio %.2f, %.1f updates/s.\n",
               kPaperTenStepSeconds, kPaperSimulatedSeconds, 1e3 * kPaperStep, kPaperRatio, kPaperUpdateRate);
  for (VicinityMethod m : o.methods) {
    const BenchPoint* p = find_point(report, m, 1);
    if (!p) continue;
    const double per_ten = p->median * 10.0 / o.steps;
    const double goal = kGoalRatioFactor * kPaperRatio;
    std::fprintf(out,
                 "Ours, %s, 1 bar (425 objects, %d thread(s)): %.4g ms for %d steps covering %.3g s (step %.3g ms): "
                 "ratio %.3g (%.3gx the paper's), %.4g updates/s;\n"
                 "  10 steps take 1/%.0f of the paper's time; with the paper's %.1f ms step that would be ratio %.3g.\n"
                 "  Goal ratio >= %.0f: %s.\n",
                 name_of(m), report.threads, 1e3 * p->median, o.steps, o.steps * p->dt, 1e3 * p->dt,
                 p->sim_real_ratio, p->sim_real_ratio / kPaperRatio, p->update_rate, kPaperTenStepSeconds / per_ten,
                 1e3 * kPaperStep, kPaperSimulatedSeconds / per_ten, goal,
                 p->sim_real_ratio >= goal ? "met"
                                           : "MISSED: the clay's stable time step is far shorter than the paper's "
                                             "(docs/benchmarks.md)");
  }

  // The paper's f(7000)/f(3500) against our 6800 / 3400.
  bool any = false;
  for (VicinityMethod m : o.methods) {
    const BenchPoint* p = find_point(report, m, 16);
    if (!p || !find_point(report, m, 8)) continue;
    if (!any) {
      std::fprintf(out, "\nf(7000)/f(3500), the paper: half %.2f, median %.2f. Ours, f(6800)/f(3400):",
                   kPaperGrowthHalf, kPaperGrowthMedian);
      any = true;
    }
    std::fprintf(out, " %s %.3f +- %.3f", name_of(m), p->growth, p->growth_error);
  }
  if (any) std::fprintf(out, ".\n");

  // Growth over the whole run for each variant, and the goal for the first.
  std::fprintf(out, "\n");
  for (VicinityMethod m : o.methods) {
    const std::vector<const BenchPoint*> pts = points_of(report, m);
    if (pts.size() < 2) continue;
    const BenchPoint* worst = nullptr;
    for (const BenchPoint* p : pts) {
      if (std::isfinite(p->growth) && (!worst || p->growth > worst->growth)) worst = p;
    }
    const BenchPoint& a = *pts.front();
    const BenchPoint& b = *pts.back();
    double overall = 0.0, overall_error = 0.0;
    growth_between(a.objects, a.median, a.median_error, b.objects, b.median, b.median_error, overall, overall_error);
    std::fprintf(out, "Growth per doubling, %s, %d..%d bars: largest %.3f +- %.3f (to %d bars), overall %.3f +- %.3f",
                 name_of(m), a.aggregates, b.aggregates, worst->growth, worst->growth_error,
                 worst->aggregates, overall, overall_error);
    if (m == o.methods.front()) {
      const BenchPoint* goal_end = find_point(report, m, kGoalMaxAggregates);
      if (a.aggregates != 1 || !goal_end) {
        std::fprintf(out, "; goal <= %.1f over 1..%d bars: not covered by this run", kGoalGrowth,
                     kGoalMaxAggregates);
      } else {
        const BenchPoint* over = nullptr;
        for (const BenchPoint* p : pts) {
          if (p->aggregates <= kGoalMaxAggregates && std::isfinite(p->growth) && p->growth > kGoalGrowth) {
            if (!over || p->growth > over->growth) over = p;
          }
        }
        if (!over) {
          std::fprintf(out, "; goal <= %.1f at every doubling over 1..%d bars: met", kGoalGrowth, kGoalMaxAggregates);
        } else {
          std::fprintf(out, "; goal <= %.1f at every doubling over 1..%d bars: MISSED (%.3f to %d bars)", kGoalGrowth,
                       kGoalMaxAggregates, over->growth, over->aggregates);
        }
      }
    }
    std::fprintf(out, "\n");
  }
}

}  // namespace sculpt
