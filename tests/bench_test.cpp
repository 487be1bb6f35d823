// `sculpt bench` without timing assertions: the suite (deterministic for a
// seed, bars apart at the start, the paper's counts), the option lists, the
// CSV and gnuplot files of a tiny run, and the command line's errors.
// SCULPT_BINARY is the path of the built executable.
#include <sculpt/sphere_tree.h>
#include <sculpt/stepper.h>

#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "bench.h"
#include "bench_suite.h"
#include "check.h"
#include "run_command.h"

namespace {

using sculpt::BenchSuite;
using sculpt::BenchSuiteParams;
using sculpt::Index;
using sculpt::World;

std::vector<std::string> read_lines(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  std::string line;
  while (std::getline(in, line)) lines.push_back(line);
  return lines;
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::size_t field_count(const std::string& csv_line) {
  return static_cast<std::size_t>(std::count(csv_line.begin(), csv_line.end(), ',')) + 1;
}

template <class F>
bool throws_invalid(F f) {
  try {
    f();
  } catch (const std::invalid_argument&) {
    return true;
  }
  return false;
}

BenchSuite suite_of(int k, std::uint64_t seed) {
  BenchSuiteParams p;
  p.aggregates = k;
  p.seed = seed;
  return sculpt::build_bench_suite(p);
}

void test_suite_is_deterministic() {
  const BenchSuite a = suite_of(8, 7);
  const BenchSuite b = suite_of(8, 7);
  CHECK(a.world.objects.position == b.world.objects.position);
  CHECK(a.world.objects.velocity == b.world.objects.velocity);
  CHECK(sculpt::state_hash(a.world) == sculpt::state_hash(b.world));
  const BenchSuite c = suite_of(8, 8);
  CHECK(!(a.world.objects.position == c.world.objects.position));
  CHECK(sculpt::state_hash(a.world) != sculpt::state_hash(c.world));
}

void test_counts_are_the_papers_aggregate() {
  for (int k : {1, 3, 8}) {
    const BenchSuite s = suite_of(k, 1);
    CHECK(s.bars.size() == static_cast<std::size_t>(k));
    CHECK(s.world.objects.size() == static_cast<Index>(k * 425));
    CHECK(s.world.connections.size() == static_cast<Index>(k * 3928));
    CHECK(s.world.settings.gravity.isZero());
    CHECK(s.world.settings.dt == 0.0);  // the automatic, stable step
    for (const sculpt::BenchBar& bar : s.bars) {
      CHECK((bar.center.array() >= 0.0).all() && (bar.center.array() <= s.cube_side).all());
      CHECK((bar.rotation.transpose() * bar.rotation - Eigen::Matrix3d::Identity()).norm() < 1e-12);
    }
  }
}

void test_bars_do_not_touch_at_the_start() {
  const int k = 16;
  const BenchSuite s = suite_of(k, 3);
  bool apart = true;
  for (int i = 0; i < k; ++i) {
    for (int j = i + 1; j < k; ++j) {
      apart = apart && !sculpt::oriented_boxes_overlap(s.bars[i].center, s.bars[i].rotation, s.half_extent,
                                                       s.bars[j].center, s.bars[j].rotation, s.half_extent);
    }
  }
  CHECK(apart);
  // Every touching pair lies inside one bar (and is one of its lattice links).
  std::vector<sculpt::SpherePair> pairs;
  sculpt::brute_force_pairs(s.world.objects.position, s.world.objects.radius, pairs);
  bool same_bar = !pairs.empty();
  for (const sculpt::SpherePair& p : pairs) same_bar = same_bar && p.first / 425 == p.second / 425;
  CHECK(same_bar);
  // So the first step makes no contact connection.
  World world = s.world;
  sculpt::Stepper stepper(1);
  CHECK(stepper.step(world) == sculpt::StepStatus::kOk);
  CHECK(stepper.counters().created == 0);
}

void test_velocities_differ_and_spin_is_rigid() {
  const BenchSuite s = suite_of(8, 5);
  BenchSuiteParams p;
  for (std::size_t i = 0; i < s.bars.size(); ++i) {
    const double speed = s.bars[i].velocity.norm();
    CHECK(speed >= 0.5 * p.speed - 1e-12 && speed <= 1.5 * p.speed + 1e-12);
    if (i > 0) CHECK((s.bars[i].velocity - s.bars[i - 1].velocity).norm() > 1e-6);
  }
  // The spin is a rigid rotation: the objects' velocities keep every lattice
  // length (no initial stretching).
  const World& w = s.world;
  double max_rate = 0.0;
  for (Index c = 0; c < w.connections.size(); ++c) {
    const sculpt::Vec3 d = w.objects.position[w.connections.b[c]] - w.objects.position[w.connections.a[c]];
    const sculpt::Vec3 dv = w.objects.velocity[w.connections.b[c]] - w.objects.velocity[w.connections.a[c]];
    max_rate = std::max(max_rate, std::fabs(d.dot(dv)));
  }
  CHECK(max_rate < 1e-12);
}

void test_bad_suite_parameters() {
  BenchSuiteParams p;
  p.aggregates = 0;
  CHECK(throws_invalid([&] { sculpt::build_bench_suite(p); }));
  p.aggregates = 1;
  p.volume_fraction = 0.9;
  CHECK(throws_invalid([&] { sculpt::build_bench_suite(p); }));
}

void test_time_scale_slows_the_same_motion() {
  // With stiffness / s^2, damping / s and speeds / s, the auto step is s
  // times longer and every step moves the objects as the unscaled suite's
  // step does (up to rounding and the unscaled friction slip velocity).
  BenchSuiteParams p;
  p.aggregates = 4;
  BenchSuite fast = sculpt::build_bench_suite(p);
  p.time_scale = 87.4;
  BenchSuite slow = sculpt::build_bench_suite(p);
  sculpt::Stepper a(1), b(1);
  CHECK_NEAR(b.time_step(slow.world) / a.time_step(fast.world), 87.4, 1e-9);
  for (int k = 0; k < 300; ++k) {
    a.step(fast.world);
    b.step(slow.world);
  }
  CHECK(a.counters().created > 0);  // the bars met: the scaled contacts were exercised too
  double worst = 0.0;
  const double spacing = 0.01;
  for (sculpt::Index i = 0; i < fast.world.objects.size(); ++i) {
    worst = std::max(worst, (fast.world.objects.position[i] - slow.world.objects.position[i]).norm());
  }
  CHECK(worst < 1e-6 * spacing);
  std::printf("  largest position difference after 300 steps: %.3g m\n", worst);
  p.time_scale = 0.0;
  CHECK(throws_invalid([&] { sculpt::build_bench_suite(p); }));
}

void test_adjacency_edits_match_a_layout() {
  // The stepper edits its adjacency lists in place for new contacts and
  // broken bonds (stepper.h); the force gather, the implicit solve and the
  // contact forces read them in their order, so after every step they must
  // be exactly what a layout from scratch gives. Four bars crash hard:
  // contacts are made and bonds break in many steps.
  for (const int threads : {1, 2}) {
    for (const bool implicit : {false, true}) {
      BenchSuiteParams p;
      p.aggregates = 4;
      BenchSuite suite = sculpt::build_bench_suite(p);
      if (implicit) suite.world.settings.integrator = sculpt::Integrator::kImplicitEuler;
      sculpt::Stepper stepper(threads);
      const int steps = implicit ? 12 : 400;
      int mismatches = 0, changed = 0;
      for (int k = 0; k < steps; ++k) {
        const std::uint64_t before = stepper.counters().created + stepper.counters().broken;
        stepper.step(suite.world);
        if (stepper.counters().created + stepper.counters().broken != before) ++changed;
        if (!stepper.adjacency_matches(suite.world)) ++mismatches;
      }
      const sculpt::StepCounters& c = stepper.counters();
      std::printf("  %d thread(s), %s: %llu made, %llu broken in %d steps; laid out %llu times; %d mismatches\n",
                  threads, implicit ? "implicit" : "symplectic", static_cast<unsigned long long>(c.created),
                  static_cast<unsigned long long>(c.broken), changed, static_cast<unsigned long long>(c.adjacency_builds),
                  mismatches);
      CHECK(mismatches == 0);
      CHECK(c.created > 0);
      if (!implicit) CHECK(c.broken > 0);
      // Most changes were edits, not layouts.
      CHECK(c.adjacency_builds < static_cast<std::uint64_t>(changed));
    }
  }
}

void test_option_lists() {
  CHECK((sculpt::parse_aggregate_list("4,1,2,2") == std::vector<int>{1, 2, 4}));
  CHECK((sculpt::parse_aggregate_list(" 8 , 16") == std::vector<int>{8, 16}));
  for (const char* bad : {"0", "abc", "1,,2", "", "-1", "2,", "1.5", "99999999999"}) {
    const bool threw = throws_invalid([&] { sculpt::parse_aggregate_list(bad); });
    CHECK(threw);
    if (!threw) std::fprintf(stderr, "  accepted '%s'\n", bad);
  }
  using sculpt::VicinityMethod;
  CHECK((sculpt::parse_vicinity_list("median,half") ==
         std::vector<VicinityMethod>{VicinityMethod::kMedian, VicinityMethod::kHalf}));
  CHECK(throws_invalid([] { sculpt::parse_vicinity_list("half,octree"); }));
  CHECK((sculpt::doubling_list(128) == std::vector<int>{1, 2, 4, 8, 16, 32, 64, 128}));
  CHECK((sculpt::doubling_list(6) == std::vector<int>{1, 2, 4, 6}));
}

void test_tiny_run_writes_csv_and_script() {
  sculpt::BenchOptions o;
  o.aggregates = {1, 2};
  o.repeats = 2;
  o.steps = 2;
  o.warmup = 1;
  o.threads = 1;
  const sculpt::BenchReport r = sculpt::run_bench(o, nullptr);
  CHECK(r.points.size() == 4);
  if (r.points.size() != 4) return;
  CHECK(r.points[0].objects == 425 && r.points[1].objects == 850);
  CHECK(r.points[0].connections == 3928 && r.points[1].connections == 7856);
  CHECK(r.points[2].method == sculpt::VicinityMethod::kMedian);
  for (const sculpt::BenchPoint& p : r.points) {
    CHECK(p.times.size() == 2);
    CHECK(p.median > 0.0 && p.mean > 0.0 && p.dt > 0.0);
    CHECK(std::fabs(p.update_rate * p.median - 1.0) < 1e-12);
    CHECK(std::fabs(p.sim_real_ratio - 2 * p.dt / p.median) < 1e-9 * p.sim_real_ratio);
  }
  CHECK(std::isnan(r.points[0].growth) && std::isnan(r.points[2].growth));
  CHECK(std::isfinite(r.points[1].growth) && std::isfinite(r.points[3].growth));
  CHECK_NEAR(r.points[1].growth, r.points[1].median / r.points[0].median, 1e-12);

  const sculpt::ReferenceFit fit = sculpt::fit_reference(r);
  CHECK_NEAR(fit.a * 425.0 * 425.0, r.points[0].median, 1e-12);
  CHECK_NEAR(fit.b * 425.0 * std::log2(fit.c * 425.0), r.points[0].median, 1e-12);

  std::filesystem::create_directories("bench_test_out");
  sculpt::write_bench_csv(r, "bench_test_out/bench.csv");
  const std::vector<std::string> rows = read_lines("bench_test_out/bench.csv");
  CHECK(rows.size() == 5);
  if (rows.size() != 5) return;
  CHECK(rows[0] ==
        "variant,aggregates,objects,connections,steps,repeats,threads,dt_s,median_s,median_err_s,mean_s,stderr_s,"
        "min_s,max_s,growth,growth_err,growth_mean,growth_mean_err,sim_real_ratio,updates_per_s,vicinity_s,"
        "forces_s,integrate_s,created,broken,final_connections,tree_builds,vicinity_phases");
  for (const std::string& row : rows) CHECK(field_count(row) == field_count(rows[0]));
  CHECK(rows[1].rfind("half,1,425,3928,2,2,1,", 0) == 0);
  CHECK(rows[2].rfind("half,2,850,7856,2,2,1,", 0) == 0);
  CHECK(rows[3].rfind("median,1,425,3928,", 0) == 0);
  CHECK(contains(rows[1], ",,,,"));  // the first point has no growth

  sculpt::write_timings_csv(r, "bench_test_out/timings.csv");
  const std::vector<std::string> timings = read_lines("bench_test_out/timings.csv");
  CHECK(timings.size() == 9);
  if (!timings.empty()) CHECK(timings[0] == "variant,aggregates,objects,timing,seconds");

  sculpt::write_figure_script(r, "bench_test_out/figure6.gp", "figure6.png");
  const std::string gp = read_text("bench_test_out/figure6.gp");
  CHECK_CONTAINS(gp, "$half << EOD\n425 ");
  CHECK_CONTAINS(gp, "$median << EOD\n425 ");
  CHECK_CONTAINS(gp, "g(n) = a * n**2");
  CHECK_CONTAINS(gp, "h(n) = b * n * log(c * n) / log(2)");
  CHECK_CONTAINS(gp, "set output \"figure6.png\"");
  CHECK_CONTAINS(gp, "set logscale xy");
}

void test_brute_force_is_capped() {
  sculpt::BenchOptions o;
  o.aggregates = {1, 2};
  o.repeats = 2;
  o.steps = 1;
  o.warmup = 0;
  o.methods = {sculpt::VicinityMethod::kBrute};
  o.brute_max_objects = 500;
  const sculpt::BenchReport r = sculpt::run_bench(o, nullptr);
  CHECK(r.points.size() == 1);
  if (!r.points.empty()) CHECK(r.points[0].aggregates == 1);
}

void test_bad_command_lines() {
  CommandResult r = run_sculpt("bench --aggregates 0");
  CHECK(r.status == 2);
  CHECK_CONTAINS(r.out, "--aggregates");
  CHECK_CONTAINS(r.out, "1 to 1000000 bars, got 0");
  r = run_sculpt("bench --aggregates abc");
  CHECK(r.status == 2);
  CHECK_CONTAINS(r.out, "'abc' is not one");
  r = run_sculpt("bench --aggregates 1,,2");
  CHECK(r.status == 2);
  r = run_sculpt("bench --repeats 0");
  CHECK(r.status == 2);
  CHECK_CONTAINS(r.out, "--repeats");
  CHECK_CONTAINS(r.out, "got '0'");
  r = run_sculpt("bench --repeats 1");
  CHECK(r.status == 2);
  r = run_sculpt("bench --steps 0");
  CHECK(r.status == 2);
  r = run_sculpt("bench --vicinity octree");
  CHECK(r.status == 2);
  CHECK_CONTAINS(r.out, "unknown vicinity variant 'octree'");
  r = run_sculpt("bench --full --aggregates 2");
  CHECK(r.status == 2);
  r = run_sculpt("bench --threads 0");
  CHECK(r.status == 2);
  r = run_sculpt("bench --help");
  CHECK(r.status == 0);
  CHECK_CONTAINS(r.out, "--aggregates");
  CHECK_CONTAINS(r.out, "--full");
}

void test_tiny_bench_through_the_binary() {
  std::filesystem::remove_all("bench_cli_out");
  const std::string args = "bench --aggregates 1,2 --repeats 2 --steps 2 --warmup 0 --threads 1 --out bench_cli_out";
  CommandResult r = run_sculpt(args);
  CHECK(r.status == 0);
  CHECK_CONTAINS(r.out, "425");
  CHECK_CONTAINS(r.out, "3928");
  CHECK_CONTAINS(r.out, "f(2n)/f(n)");
  CHECK_CONTAINS(r.out, "The paper at 425 objects");
  CHECK_CONTAINS(r.out, "[1/4] half");  // progress, one line per data point
  CHECK(std::filesystem::exists("bench_cli_out/bench.csv"));
  CHECK(std::filesystem::exists("bench_cli_out/figure6.gp"));
  if (!sculpt::find_on_path("gnuplot").empty()) {
    CHECK(std::filesystem::exists("bench_cli_out/figure6.png"));
    CHECK_CONTAINS(r.out, "drew bench_cli_out/figure6.png");
  }

  // Without gnuplot the run still succeeds, says so, and writes the CSV and script.
  std::filesystem::remove_all("bench_cli_out");
  r = run_sculpt(args, "PATH=/nonexistent");
  CHECK(r.status == 0);
  CHECK_CONTAINS(r.out, "gnuplot not found");
  CHECK(std::filesystem::exists("bench_cli_out/bench.csv"));
  CHECK(std::filesystem::exists("bench_cli_out/figure6.gp"));
  CHECK(!std::filesystem::exists("bench_cli_out/figure6.png"));
}

}  // namespace

int main() {
  RUN_TEST(test_suite_is_deterministic);
  RUN_TEST(test_counts_are_the_papers_aggregate);
  RUN_TEST(test_bars_do_not_touch_at_the_start);
  RUN_TEST(test_velocities_differ_and_spin_is_rigid);
  RUN_TEST(test_bad_suite_parameters);
  RUN_TEST(test_time_scale_slows_the_same_motion);
  RUN_TEST(test_adjacency_edits_match_a_layout);
  RUN_TEST(test_option_lists);
  RUN_TEST(test_tiny_run_writes_csv_and_script);
  RUN_TEST(test_brute_force_is_capped);
  RUN_TEST(test_bad_command_lines);
  RUN_TEST(test_tiny_bench_through_the_binary);
  return check_exit_code();
}
