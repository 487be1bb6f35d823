// The files of `sculpt bench` (bench.h): the CSV of the data points, the CSV
// of every timing, and the gnuplot script of Figure 6 with the data inline.
#include "bench.h"

#include <sculpt/names.h>
#include <sculpt/output_file.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace sculpt {

namespace {

const char* variant_title(VicinityMethod m) {
  switch (m) {
    case VicinityMethod::kHalf: return "half-partition";
    case VicinityMethod::kMedian: return "median-partition";
    case VicinityMethod::kBrute: return "brute force";
  }
  return "?";
}

// The files are composed in memory, then written through the one output path.
void write_or_throw(const std::ostringstream& f, const std::string& path) {
  write_output_file(path, f.str(), "benchmark file");
}

}  // namespace

void write_bench_csv(const BenchReport& report, const std::string& path) {
  std::ostringstream f;
  f << "variant,aggregates,objects,connections,steps,repeats,threads,dt_s,median_s,median_err_s,mean_s,stderr_s,"
       "min_s,max_s,growth,growth_err,growth_mean,growth_mean_err,sim_real_ratio,updates_per_s,vicinity_s,forces_s,"
       "integrate_s,created,broken,final_connections,tree_builds,vicinity_phases\n";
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
      << p.created << ',' << p.broken << ',' << p.final_connections << ',' << p.tree_builds << ','
      << p.vicinity_phases << '\n';
  }
  write_or_throw(f, path);
}

void write_timings_csv(const BenchReport& report, const std::string& path) {
  std::ostringstream f;
  f << "variant,aggregates,objects,timing,seconds\n";
  char buf[32];
  for (const BenchPoint& p : report.points) {
    for (std::size_t i = 0; i < p.times.size(); ++i) {
      std::snprintf(buf, sizeof buf, "%.6g", p.times[i]);
      f << name_of(p.method) << ',' << p.aggregates << ',' << p.objects << ',' << i + 1 << ','
        << buf << '\n';
    }
  }
  write_or_throw(f, path);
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

  std::ostringstream f;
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
      // Appended piece by piece: "$" + std::string(name) draws a false -Wrestrict from GCC 12.
      line += '$';
      line += name_of(m);
      line += " using 1:2:3 lt " + std::to_string(lt++) + " title \"" + variant_title(m) + "\", \\\n     ";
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
  write_or_throw(f, path);
}

}  // namespace sculpt
