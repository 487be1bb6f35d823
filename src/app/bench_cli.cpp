// `sculpt bench` on the command line (bench.h): its options, the lists they
// take, and the command that runs the experiment and writes its files (the
// run is bench_run.cpp, the files bench_files.cpp, the report bench_report.cpp).
#include "bench.h"
#include "cli_checks.h"

#include <sculpt/names.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <stdexcept>
#include <sys/wait.h>
#include <unistd.h>

namespace sculpt {

namespace {

constexpr int kFullMaxAggregates = 512;       // --full: 1, 2, ..., 512 bars (217,600 objects)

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

GnuplotResult run_gnuplot(const std::string& script, int* status) {
  const std::string gnuplot = find_on_path("gnuplot");
  if (gnuplot.empty()) return GnuplotResult::kNotFound;
  const std::filesystem::path path(script);
  const std::string folder = path.has_parent_path() ? path.parent_path().string() : ".";
  const std::string cmd = "cd " + shell_quote(folder) + " && " + shell_quote(gnuplot) + " " +
                          shell_quote(path.filename().string());
  const int code = std::system(cmd.c_str());
  if (code == 0) return GnuplotResult::kDrawn;
  if (status) *status = WIFEXITED(code) ? WEXITSTATUS(code) : code;
  return GnuplotResult::kFailed;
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
      ->check(finite_positive());
  m_command->add_option("--speed", m_options.speed, "Mean speed of a bar, m/s (each draws 0.5 to 1.5 times it)")
      ->capture_default_str()
      ->check(finite_range(0.0, 100.0));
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

    int gnuplot_status = 0;
    const GnuplotResult drawn = run_gnuplot(gp, &gnuplot_status);
    if (drawn == GnuplotResult::kNotFound) {
      std::printf("gnuplot not found on PATH: skipped %s (install gnuplot-nox, then run `gnuplot figure6.gp` in %s)\n",
                  (dir / "figure6.png").string().c_str(), m_out.c_str());
      return 0;
    }
    if (drawn == GnuplotResult::kFailed) {
      std::fprintf(stderr, "error: gnuplot failed (status %d) on %s\n", gnuplot_status, gp.c_str());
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
