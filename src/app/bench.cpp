// `sculpt bench` (bench.h): the suite is built per data point from the seed,
// so every variant sees the same bars with the same velocities, and the
// trajectory itself is the same for every variant (the step is deterministic
// and the pair set does not depend on the tree). Only the clock differs.
#include "bench.h"

#include <sculpt/bench_suite.h>
#include <sculpt/names.h>
#include <sculpt/statistics.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <sys/wait.h>
#include <unistd.h>

namespace sculpt {

namespace {

using Clock = std::chrono::steady_clock;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr int kFullMaxAggregates = 512;       // --full: 1, 2, ..., 512 bars (217,600 objects)
constexpr int kGoalMaxAggregates = 128;       // the growth goal is stated over 1..128 bars
constexpr double kGoalRatioFactor = 100.0;    // the ratio goal: 100 x the paper's
constexpr double kGoalGrowth = 2.1;           // the growth goal: f(2n)/f(n) <= 2.1
constexpr double kPaperStep = kPaperSimulatedSeconds / 10.0;  // s

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

std::string trim(const std::string& s) {
  const std::size_t b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return {};
  const std::size_t e = s.find_last_not_of(" \t");
  return s.substr(b, e - b + 1);
}

std::vector<std::string> split_commas(const std::string& text) {
  std::vector<std::string> items;
  std::string item;
  std::istringstream in(text);
  while (std::getline(in, item, ',')) items.push_back(trim(item));
  if (!text.empty() && text.back() == ',') items.emplace_back();
  return items;
}

const char* variant_title(VicinityMethod m) {
  switch (m) {
    case VicinityMethod::kHalf: return "half-partition";
    case VicinityMethod::kMedian: return "median-partition";
    case VicinityMethod::kBrute: return "brute force";
  }
  return "?";
}

// Growth per doubling from (n1, f1 +- e1) to (n2, f2 +- e2): exactly
// f(2n)/f(n) when n2 = 2 n1, the geometric mean per doubling otherwise.
void growth_between(double n1, double f1, double e1, double n2, double f2, double e2, double& growth,
                    double& error) {
  const double exponent = 1.0 / std::log2(n2 / n1);
  growth = std::pow(f2 / f1, exponent);
  error = growth * exponent * std::hypot(e1 / f1, e2 / f2);
}

void set_growth(const BenchPoint& prev, BenchPoint& p) {
  growth_between(prev.objects, prev.median, prev.median_error, p.objects, p.median, p.median_error, p.growth,
                 p.growth_error);
  growth_between(prev.objects, prev.mean, prev.std_error, p.objects, p.mean, p.std_error, p.growth_mean,
                 p.growth_mean_error);
}

std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) == 0) {
      const std::size_t colon = line.find(':');
      if (colon != std::string::npos) return trim(line.substr(colon + 1));
    }
  }
  return "unknown CPU";
}

std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char ch : s) q += ch == '\'' ? std::string("'\\''") : std::string(1, ch);
  return q + "'";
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

void open_or_throw(std::ofstream& f, const std::string& path) {
  f.open(path);
  if (!f) throw std::runtime_error("cannot write " + path);
}

void close_or_throw(std::ofstream& f, const std::string& path) {
  f.close();
  if (!f) throw std::runtime_error("error while writing " + path);
}

}  // namespace

std::vector<int> doubling_list(int max_aggregates) {
  std::vector<int> list;
  for (int k = 1; k < max_aggregates; k *= 2) list.push_back(k);
  if (max_aggregates >= 1) list.push_back(max_aggregates);
  return list;
}

std::vector<int> parse_aggregate_list(const std::string& text) {
  if (trim(text).empty()) throw std::invalid_argument("expected a comma-separated list of bar counts such as 1,2,4, got ''");
  std::vector<int> list;
  for (const std::string& item : split_commas(text)) {
    long long v = 0;
    std::size_t used = 0;
    bool ok = !item.empty() && item.find_first_not_of("0123456789") == std::string::npos;
    if (ok) {
      try {
        v = std::stoll(item, &used);
      } catch (const std::exception&) {
        ok = false;
      }
    }
    if (!ok) {
      throw std::invalid_argument("expected a comma-separated list of positive whole numbers such as 1,2,4; '" +
                                  item + "' is not one (in '" + text + "')");
    }
    if (v < 1 || v > 1000000) {
      throw std::invalid_argument("a data point needs 1 to 1000000 bars, got " + item + " (in '" + text + "')");
    }
    list.push_back(static_cast<int>(v));
  }
  std::sort(list.begin(), list.end());
  list.erase(std::unique(list.begin(), list.end()), list.end());
  return list;
}

std::vector<VicinityMethod> parse_vicinity_list(const std::string& text) {
  std::vector<VicinityMethod> list;
  for (const std::string& item : split_commas(text)) {
    const std::optional<VicinityMethod> parsed = parse_name<VicinityMethod>(item);
    if (!parsed) {
      throw std::invalid_argument("unknown vicinity variant '" + item + "' (expected a comma-separated list of " +
                                  name_choices<VicinityMethod>("and") + ")");
    }
    const VicinityMethod m = *parsed;
    if (std::find(list.begin(), list.end(), m) == list.end()) list.push_back(m);
  }
  if (list.empty()) throw std::invalid_argument("expected at least one of " + name_choices<VicinityMethod>("and"));
  return list;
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
                   "%llu contacts made, %llu broken\n",
                   i + 1, report.points.size(), name_of(q.method), q.aggregates, q.objects,
                   1e3 * q.median, 1e3 * q.median_error, 1e3 * q.mean, 1e3 * q.std_error,
                   static_cast<unsigned long long>(q.created), static_cast<unsigned long long>(q.broken));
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

void write_bench_csv(const BenchReport& report, const std::string& path) {
  std::ofstream f;
  open_or_throw(f, path);
  f << "variant,aggregates,objects,connections,steps,repeats,threads,dt_s,median_s,median_err_s,mean_s,stderr_s,"
       "min_s,max_s,growth,growth_err,growth_mean,growth_mean_err,sim_real_ratio,updates_per_s,vicinity_s,forces_s,"
       "integrate_s,created,broken,final_connections\n";
  char buf[64];
  const auto num = [&](double v) -> std::string {
    if (!std::isfinite(v)) return "";
    std::snprintf(buf, sizeof buf, "%.6g", v);
    return buf;
  };
  for (const BenchPoint& p : report.points) {
    const auto [mn, mx] = std::minmax_element(p.times.begin(), p.times.end());
    f << name_of(p.method) << ',' << p.aggregates << ',' << p.objects << ',' << p.connections << ','
      << report.options.steps << ',' << p.times.size() << ',' << report.threads << ',' << num(p.dt) << ','
      << num(p.median) << ',' << num(p.median_error) << ',' << num(p.mean) << ',' << num(p.std_error) << ','
      << num(*mn) << ',' << num(*mx) << ',' << num(p.growth) << ',' << num(p.growth_error) << ','
      << num(p.growth_mean) << ',' << num(p.growth_mean_error) << ',' << num(p.sim_real_ratio) << ','
      << num(p.update_rate) << ',' << num(p.vicinity) << ',' << num(p.forces) << ',' << num(p.integrate) << ','
      << p.created << ',' << p.broken << ',' << p.final_connections << '\n';
  }
  close_or_throw(f, path);
}

void write_timings_csv(const BenchReport& report, const std::string& path) {
  std::ofstream f;
  open_or_throw(f, path);
  f << "variant,aggregates,objects,timing,seconds\n";
  char buf[32];
  for (const BenchPoint& p : report.points) {
    for (std::size_t i = 0; i < p.times.size(); ++i) {
      std::snprintf(buf, sizeof buf, "%.6g", p.times[i]);
      f << name_of(p.method) << ',' << p.aggregates << ',' << p.objects << ',' << i + 1 << ','
        << buf << '\n';
    }
  }
  close_or_throw(f, path);
}

void write_figure_script(const BenchReport& report, const std::string& path, const std::string& png_name) {
  const ReferenceFit fit = fit_reference(report);
  const BenchOptions& o = report.options;
  double xmin = std::numeric_limits<double>::infinity(), xmax = 0.0;
  double ymin = std::numeric_limits<double>::infinity(), ymax = 0.0;
  for (const BenchPoint& p : report.points) {
    xmin = std::min(xmin, static_cast<double>(p.objects));
    xmax = std::max(xmax, static_cast<double>(p.objects));
    ymin = std::min(ymin, p.median);
    ymax = std::max(ymax, p.median + p.median_error);
  }
  if (report.points.empty()) xmin = ymin = 1.0, xmax = ymax = 2.0;

  std::ofstream f;
  open_or_throw(f, path);
  char buf[512];
  f << "# The paper's Figure 6, from `sculpt bench` (this file was written by the run; to redraw,\n"
       "# run `gnuplot " << std::filesystem::path(path).filename().string() << "` in its folder).\n"
    << "# Points: median wall time of " << o.steps << " steps over " << o.repeats
    << " timings, error bars one standard error of the median;\n"
    << "# seed " << o.seed << ", " << report.threads << " thread(s), " << o.warmup << " warm-up rounds.\n"
    << "#\n"
       "# Reference curves fitted as the paper fits them, through (0, 0) and the first data point\n";
  std::snprintf(buf, sizeof buf, "# (%s, n1 = %.0f objects, f(n1) = %.6g s):\n", name_of(report.points.empty() ? VicinityMethod::kHalf : report.points.front().method), fit.n1, fit.t1);
  f << buf
    << "#   g(n) = a n^2          a = f(n1) / n1^2\n"
       "#   h(n) = b n lg(c n)    c = 1 per object (lg n = the depth of the paper's tree, one sphere\n"
       "#                         per leaf), b = f(n1) / (n1 lg(c n1))\n";
  std::snprintf(buf, sizeof buf, "a = %.9g\nb = %.9g\nc = %.9g\n", fit.a, fit.b, fit.c);
  f << buf << "g(n) = a * n**2\nh(n) = b * n * log(c * n) / log(2)\n\n";

  std::vector<VicinityMethod> shown;
  for (VicinityMethod m : o.methods) {
    const std::vector<const BenchPoint*> pts = points_of(report, m);
    if (pts.empty()) continue;
    shown.push_back(m);
    f << "# objects, median s, its standard error s\n$" << name_of(m) << " << EOD\n";
    for (const BenchPoint* p : pts) {
      std::snprintf(buf, sizeof buf, "%u %.9g %.9g\n", p->objects, p->median, p->median_error);
      f << buf;
    }
    f << "EOD\n\n";
  }

  std::snprintf(buf, sizeof buf,
                "set terminal pngcairo size 1400,580 font \"sans,10\"\nset output \"%s\"\n", png_name.c_str());
  f << buf;
  std::snprintf(buf, sizeof buf,
                "set multiplot layout 1,2 title \"sculpt bench: K bars of 425 objects (3928 connections each), "
                "%d timings of %d steps per point, %d thread(s)\"\n",
                o.repeats, o.steps, report.threads);
  f << buf
    << "set xlabel \"objects n\"\nset ylabel \"time for " << o.steps << " steps, median (s)\"\n"
    << "set key top left box opaque\nset grid\nset samples 500\nset style data yerrorlines\n"
    << "set linetype 1 lc rgb \"#1f77b4\" lw 2 pt 7 ps 1.0\n"
       "set linetype 2 lc rgb \"#d62728\" lw 2 pt 5 ps 1.0\n"
       "set linetype 3 lc rgb \"#2ca02c\" lw 2 pt 9 ps 1.0\n"
       "set linetype 4 lc rgb \"#7f7f7f\" lw 1.5 dt 2\n"
       "set linetype 5 lc rgb \"#000000\" lw 1.5 dt 4\n";

  const auto plot_line = [&]() {
    std::string line = "plot ";
    int lt = 1;
    for (VicinityMethod m : shown) {
      line += "$" + std::string(name_of(m)) + " using 1:2:3 lt " + std::to_string(lt++) +
              " title \"" + variant_title(m) + "\", \\\n     ";
    }
    line += "g(x) with lines lt 4 title \"g(n) = a n^2\", \\\n"
            "     h(x) with lines lt 5 title \"h(n) = b n lg(c n), c = 1\"\n";
    return line;
  };
  std::snprintf(buf, sizeof buf,
                "set title \"linear axes, as in the paper's Figure 6\"\nset xrange [0:%.9g]\nset yrange [0:%.9g]\n",
                xmax * 1.05, ymax * 1.15);
  f << buf << plot_line();
  std::snprintf(buf, sizeof buf,
                "set title \"log-log axes (slope 1: linear growth; slope 2: n^2)\"\nset logscale xy\n"
                "set format y \"%%g\"\nset xrange [%.9g:%.9g]\nset yrange [%.9g:%.9g]\n",
                xmin / 1.4, xmax * 1.4, ymin / 2.0, ymax * 2.0);
  // Ticks at the data points' object counts (a log axis labels only decades).
  std::vector<Index> ticks;
  for (const BenchPoint& p : report.points) ticks.push_back(p.objects);
  std::sort(ticks.begin(), ticks.end());
  ticks.erase(std::unique(ticks.begin(), ticks.end()), ticks.end());
  std::string tics = "set xtics (";
  for (std::size_t i = 0; i < ticks.size(); ++i) tics += (i ? ", " : "") + std::to_string(ticks[i]);
  f << buf << tics << ") rotate by -35 offset -1,0\nset mxtics default\n" << plot_line() << "unset multiplot\n";
  close_or_throw(f, path);
}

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

std::string find_on_path(const std::string& program) {
  const char* path = std::getenv("PATH");
  if (!path) return {};
  std::string dirs = path;
  std::size_t start = 0;
  while (start <= dirs.size()) {
    std::size_t end = dirs.find(':', start);
    if (end == std::string::npos) end = dirs.size();
    const std::string dir = end > start ? dirs.substr(start, end - start) : ".";
    const std::string candidate = dir + "/" + program;
    std::error_code ec;
    if (std::filesystem::is_regular_file(candidate, ec) && access(candidate.c_str(), X_OK) == 0) return candidate;
    start = end + 1;
  }
  return {};
}

BenchCommand::BenchCommand(CLI::App& app) {
  m_options.threads = WorkerPool::hardware_threads();
  m_command = app.add_subcommand(
      "bench", "The paper's timing experiment: K bars of its 425-object aggregate, timed for each tree variant");
  const auto list_check = [](auto parse, const char* what) {
    return CLI::Validator(
        [parse](std::string& s) -> std::string {
          try {
            parse(s);
          } catch (const std::invalid_argument& e) {
            return e.what();
          }
          return {};
        },
        what);
  };
  CLI::Option* aggregates =
      m_command
          ->add_option("--aggregates", m_aggregates,
                       "Bars per data point, comma-separated (default 1,2,4,...,128; --full: up to 512)")
          ->check(list_check(parse_aggregate_list, "K,K,..."));
  CLI::Option* full =
      m_command->add_flag("--full", m_full, "The full suite: 1, 2, 4, ..., 512 bars (up to 217,600 objects), and brute force up to 7000 objects");
  full->excludes(aggregates);
  m_command->add_option("--repeats", m_options.repeats, "Timings per data point (the paper: 30)")
      ->capture_default_str()
      ->check(CLI::Validator(
          [](std::string& s) -> std::string {
            try {
              std::size_t used = 0;
              const long v = std::stol(s, &used);
              if (used == s.size() && v >= 2 && v <= 100000) return {};
            } catch (const std::exception&) {
            }
            return "expected 2 to 100000 timings (an uncertainty needs two), got '" + s + "'";
          },
          "N"));
  m_command->add_option("--steps", m_options.steps, "Steps per timing (the paper: 10 Euler iterations)")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000000));
  m_command->add_option("--warmup", m_options.warmup, "Untimed rounds of --steps steps before the timings")
      ->capture_default_str()
      ->check(CLI::Range(0, 1000000));
  m_command->add_option("--threads", m_options.threads, "Worker threads (default: hardware threads)")
      ->check(CLI::Range(1, 256));
  m_vicinity_option = m_command
      ->add_option("--vicinity", m_vicinity, "Tree variants, comma-separated: half, median, brute (brute only up to 7000 objects)")
      ->capture_default_str()
      ->check(list_check(parse_vicinity_list, "LIST"));
  m_command->add_option("--out", m_out, "Folder for bench.csv, timings.csv, figure6.gp and figure6.png")
      ->capture_default_str();
  m_command->add_option("--time-scale", m_options.time_scale,
                        "Run the suite this many times slower: stiffness / s^2, damping / s, speeds / s; "
                        "the stable step grows s times (87.4 gives the paper's 3.4 ms)")
      ->check(CLI::PositiveNumber);
  m_command->add_option("--speed", m_options.speed, "Mean speed of a bar, m/s (each draws 0.5 to 1.5 times it)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 100.0));
  m_command->add_option("--seed", m_options.seed, "Seed of the suite (the same seed: the same bars)")
      ->capture_default_str();
}

bool BenchCommand::selected() const { return m_command && m_command->parsed(); }

int BenchCommand::run() {
  try {
    BenchOptions opt = m_options;
    if (m_full) {
      opt.aggregates = doubling_list(kFullMaxAggregates);
    } else if (!m_aggregates.empty()) {
      opt.aggregates = parse_aggregate_list(m_aggregates);
    }
    // --full adds brute force (up to brute_max_objects) unless the variants were chosen.
    opt.methods = parse_vicinity_list(m_full && m_vicinity_option->count() == 0 ? m_vicinity + ",brute" : m_vicinity);

    std::error_code ec;
    std::filesystem::create_directories(m_out, ec);
    if (ec) {
      std::fprintf(stderr, "error: cannot create the output folder %s: %s\n", m_out.c_str(), ec.message().c_str());
      return 1;
    }
    std::string variants;
    for (VicinityMethod m : opt.methods) variants += std::string(variants.empty() ? "" : ", ") + name_of(m);
    std::printf("sculpt bench: the paper's timing experiment (Results, Figure 6), the whole step without visualization\n");
    std::printf("suite: K bars of %d x %d x %d objects (425 objects, 3928 connections each), clay, no gravity, "
                "volume fraction 0.2, seed %llu\n",
                5, 5, 17, static_cast<unsigned long long>(opt.seed));
    std::printf("timing: %d timings of %d steps per point after %d warm-up rounds; variants %s; %d thread(s)\n",
                opt.repeats, opt.steps, opt.warmup, variants.c_str(), opt.threads);
    std::printf("machine: %s, %d hardware threads\n", cpu_model().c_str(), WorkerPool::hardware_threads());
    std::fflush(stdout);

    const BenchReport report = run_bench(opt, stderr, isatty(STDERR_FILENO) != 0);
    if (!report.points.empty()) {
      std::printf("time step: %.6g s (auto, symplectic Euler)\n", report.points.front().dt);
    }
    print_bench_report(report, stdout);

    const std::filesystem::path dir(m_out);
    const std::string csv = (dir / "bench.csv").string();
    const std::string timings = (dir / "timings.csv").string();
    const std::string gp = (dir / "figure6.gp").string();
    write_bench_csv(report, csv);
    write_timings_csv(report, timings);
    write_figure_script(report, gp, "figure6.png");
    std::printf("\nwrote %s, %s, %s\n", csv.c_str(), timings.c_str(), gp.c_str());

    const std::string gnuplot = find_on_path("gnuplot");
    if (gnuplot.empty()) {
      std::printf("gnuplot not found on PATH: skipped %s (install gnuplot-nox, then run `gnuplot figure6.gp` in %s)\n",
                  (dir / "figure6.png").string().c_str(), m_out.c_str());
      return 0;
    }
    const std::string cmd = "cd " + shell_quote(m_out) + " && " + shell_quote(gnuplot) + " figure6.gp";
    const int status = std::system(cmd.c_str());
    if (status != 0) {
      std::fprintf(stderr, "error: gnuplot failed (status %d) on %s\n",
                   WIFEXITED(status) ? WEXITSTATUS(status) : status, gp.c_str());
      return 1;
    }
    std::printf("drew %s\n", (dir / "figure6.png").string().c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}

}  // namespace sculpt
