// The run of `sculpt bench` (bench.h): the suite is built per data point from
// the seed, so every variant sees the same bars with the same velocities, and
// the trajectory itself is the same for every variant (the step is
// deterministic and the pair set does not depend on the tree). Only the clock
// differs.
#include "bench.h"
#include "bench_suite.h"

#include <sculpt/names.h>
#include <sculpt/statistics.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>

namespace sculpt {

namespace {

using Clock = std::chrono::steady_clock;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

void set_growth(const BenchPoint& prev, BenchPoint& p) {
  growth_between(prev.objects, prev.median, prev.median_error, p.objects, p.median, p.median_error, p.growth,
                 p.growth_error);
  growth_between(prev.objects, prev.mean, prev.std_error, p.objects, p.mean, p.std_error, p.growth_mean,
                 p.growth_mean_error);
}

}  // namespace

void growth_between(double n1, double f1, double e1, double n2, double f2, double e2, double& growth,
                    double& error) {
  const double exponent = 1.0 / std::log2(n2 / n1);
  growth = std::pow(f2 / f1, exponent);
  error = growth * exponent * std::hypot(e1 / f1, e2 / f2);
}

const BenchPoint* find_point(const BenchReport& r, VicinityMethod m, int aggregates) {
  for (const BenchPoint& p : r.points) {
    if (p.method == m && p.aggregates == aggregates) return &p;
  }
  return nullptr;
}

std::vector<const BenchPoint*> points_of(const BenchReport& r, VicinityMethod m) {
  std::vector<const BenchPoint*> out;
  for (const BenchPoint& p : r.points) {
    if (p.method == m) out.push_back(&p);
  }
  return out;
}

BenchReport run_bench(const BenchOptions& options, std::FILE* progress, bool live) {
  if (options.aggregates.empty() || options.methods.empty()) throw std::invalid_argument("bench: nothing to run");
  if (options.repeats < 2 || options.steps < 1 || options.warmup < 0 || options.threads < 1) {
    throw std::invalid_argument("bench: repeats >= 2, steps >= 1, warmup >= 0 and threads >= 1 are needed");
  }
  BenchReport report;
  report.options = options;
  const Clock::time_point start = Clock::now();

  // Every data point keeps its own world and stepper for the whole run.
  struct Run {
    BenchPoint point;
    World world;
    std::unique_ptr<Stepper> stepper;
    StepProfile phases;  // summed over the timed steps only
  };
  std::vector<std::unique_ptr<Run>> runs;
  const std::size_t total = options.aggregates.size() * options.methods.size();
  std::size_t index = 0;
  const auto take_steps = [](Run& run, int steps, const char* what, int round) {
    for (int s = 0; s < steps; ++s) {
      if (run.stepper->step(run.world) != StepStatus::kOk) {
        throw std::runtime_error("the simulation diverged (" + std::string(name_of(run.point.method)) +
                                 ", " + std::to_string(run.point.aggregates) + " bars, " + what + " " +
                                 std::to_string(round + 1) + ", object " +
                                 std::to_string(run.stepper->diverged_object()) + ")");
      }
    }
  };

  // 1. Build and warm up each point (per point on `progress`).
  for (VicinityMethod method : options.methods) {
    for (int k : options.aggregates) {
      ++index;
      BenchSuiteParams params;
      params.aggregates = k;
      params.seed = options.seed;
      params.speed = options.speed;
      params.time_scale = options.time_scale;
      auto run = std::make_unique<Run>();
      run->world = build_bench_suite(params).world;
      if (method == VicinityMethod::kBrute && run->world.objects.size() > options.brute_max_objects) {
        if (progress) {
          std::fprintf(progress, "[%zu/%zu] %-6s %5d bars: skipped (brute force is O(n^2); it runs up to %u objects)\n",
                       index, total, name_of(method), k, options.brute_max_objects);
        }
        continue;
      }
      run->world.settings.vicinity = method;
      run->stepper = std::make_unique<Stepper>(options.threads);
      report.threads = run->stepper->thread_count();
      BenchPoint& p = run->point;
      p.method = method;
      p.aggregates = k;
      p.objects = run->world.objects.size();
      p.connections = run->world.connections.size();
      p.dt = run->stepper->time_step(run->world);
      p.times.reserve(static_cast<std::size_t>(options.repeats));
      for (int w = 0; w < options.warmup; ++w) take_steps(*run, options.steps, "warm-up round", w);
      if (progress) {
        std::fprintf(progress, "[%zu/%zu] %-6s %5d bars %7u objects %8u connections: built, %d warm-up steps (%.0f s)\n",
                     index, total, name_of(method), k, p.objects, p.connections,
                     options.warmup * options.steps, seconds_since(start));
        std::fflush(progress);
      }
      runs.push_back(std::move(run));
    }
  }

  // 2. Timing rounds, each over every point in turn, so that a busy spell of
  // other processes falls on all points alike. One untimed step before each
  // timing brings that world back into the cache.
  for (int r = 0; r < options.repeats; ++r) {
    for (const std::unique_ptr<Run>& run : runs) {
      take_steps(*run, 1, "cache step of round", r);
      const StepProfile before = run->stepper->profile();
      const Clock::time_point t = Clock::now();
      take_steps(*run, options.steps, "timing round", r);
      run->point.times.push_back(seconds_since(t));
      const StepProfile& after = run->stepper->profile();
      run->phases.vicinity += after.vicinity - before.vicinity;
      run->phases.forces += after.forces - before.forces;
      run->phases.integrate += after.integrate - before.integrate;
    }
    if (progress && (live || r + 1 == options.repeats || (r + 1) % 10 == 0)) {
      std::fprintf(progress, "%stiming round %d/%d over %zu points (%.0f s)%s", live ? "\r" : "", r + 1,
                   options.repeats, runs.size(), seconds_since(start), live && r + 1 < options.repeats ? "" : "\n");
      std::fflush(progress);
    }
  }

  // 3. Statistics; growth against the previous point of the same variant.
  report.points.reserve(runs.size());  // `prev` points into it
  const BenchPoint* prev = nullptr;
  for (const std::unique_ptr<Run>& run : runs) {
    BenchPoint p = std::move(run->point);
    const double n = static_cast<double>(p.times.size());
    double sum = 0.0;
    for (double t : p.times) sum += t;
    p.mean = sum / n;
    double ss = 0.0;
    for (double t : p.times) ss += (t - p.mean) * (t - p.mean);
    p.std_error = std::sqrt(ss / (n - 1.0) / n);
    p.median = median(p.times);
    std::vector<double> deviation;
    for (double t : p.times) deviation.push_back(std::fabs(t - p.median));
    // Normal-equivalent: sigma = 1.4826 MAD; the median's error is 1.2533 sigma / sqrt(n).
    p.median_error = 1.2533 * 1.4826 * median(deviation) / std::sqrt(n);
    p.sim_real_ratio = options.steps * p.dt / p.median;
    p.update_rate = 1.0 / p.median;
    p.vicinity = run->phases.vicinity / n;
    p.forces = run->phases.forces / n;
    p.integrate = run->phases.integrate / n;
    p.created = run->stepper->counters().created;
    p.broken = run->stepper->counters().broken;
    p.tree_builds = run->stepper->counters().tree_builds;
    p.vicinity_phases = run->stepper->counters().substeps;
    p.final_connections = run->world.connections.size();
    p.growth = p.growth_error = p.growth_mean = p.growth_mean_error = kNaN;
    if (prev && prev->method == p.method) set_growth(*prev, p);
    report.points.push_back(std::move(p));
    prev = &report.points.back();
  }
  if (progress) {
    for (std::size_t i = 0; i < report.points.size(); ++i) {
      const BenchPoint& q = report.points[i];
      std::fprintf(progress,
                   "[%zu/%zu] %-6s %5d bars %7u objects: median %.4g ms +- %.2g, mean %.4g ms +- %.2g; "
                   "%llu contacts made, %llu broken; trees built in %llu of %llu steps\n",
                   i + 1, report.points.size(), name_of(q.method), q.aggregates, q.objects,
                   1e3 * q.median, 1e3 * q.median_error, 1e3 * q.mean, 1e3 * q.std_error,
                   static_cast<unsigned long long>(q.created), static_cast<unsigned long long>(q.broken),
                   static_cast<unsigned long long>(q.tree_builds), static_cast<unsigned long long>(q.vicinity_phases));
    }
    std::fflush(progress);
  }
  return report;
}

ReferenceFit fit_reference(const BenchReport& report) {
  ReferenceFit fit;
  if (report.points.empty()) return fit;
  const BenchPoint& first = report.points.front();  // first variant, fewest bars
  fit.n1 = first.objects;
  fit.t1 = first.median;
  fit.c = 1.0;  // lg n: the depth of the paper's full partition (one sphere per leaf)
  fit.a = fit.t1 / (fit.n1 * fit.n1);
  const double lg = std::log2(fit.c * fit.n1);
  fit.b = lg > 0.0 ? fit.t1 / (fit.n1 * lg) : 0.0;
  return fit;
}

}  // namespace sculpt
