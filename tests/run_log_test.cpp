// The run log (`sculpt run --log`) and `sculpt plot`, used as a user would:
// a two-body oscillator's logged energies against the closed-form motion,
// the columns a plot needs, bad options and files refused with a message; a
// headless session writes the same log as a plain run.
#include <cmath>
#include <cstdint>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "check.h"
#include "run_command.h"

namespace {

void write_file(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

// Two 10 g spheres joined by an undamped spring of 100 N/m and rest length
// 1 cm, stretched by 2 mm and let go: x(t) = x0 cos(w t), w^2 = k / mu.
constexpr double kMass = 0.01, kStiffness = 100.0, kRest = 0.01, kStretch = 0.002;

const char* kOscillatorScene = R"(
[world]
integrator = "symplectic"
dt = 1e-5
gravity = [0.0, 0.0, 0.0]

[[material]]
name = "spring"
stiffness = 100.0
bond_damping = 0.0
tolerance = "inf"

[[object]]
position = [0.0, 0.0, 0.0]
radius = 0.001
mass = 0.01

[[object]]
position = [0.012, 0.0, 0.0]
radius = 0.001
mass = 0.01

[[connection]]
a = 0
b = 1
rest_length = 0.01
damping = 0.0
)";

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::istringstream in(line);
  std::string field;
  while (std::getline(in, field, ',')) out.push_back(field);
  return out;
}

// The log as a table: header names and rows of numbers.
struct Table {
  std::vector<std::string> names;
  std::vector<std::vector<double>> rows;
  double at(std::size_t row, const std::string& name) const {
    for (std::size_t k = 0; k < names.size(); ++k) {
      if (names[k] == name) return rows[row][k];
    }
    std::fprintf(stderr, "no column %s\n", name.c_str());
    return NAN;
  }
};

Table read_table(const std::string& path) {
  Table t;
  std::ifstream in(path);
  std::string line;
  if (std::getline(in, line)) t.names = split(line);
  while (std::getline(in, line)) {
    std::vector<double> row;
    for (const std::string& f : split(line)) row.push_back(std::stod(f));
    t.rows.push_back(row);
  }
  return t;
}

void test_oscillator_energies() {
  write_file("oscillator.toml", kOscillatorScene);
  const CommandResult r = run_sculpt("run oscillator.toml --steps 10000 --threads 1 --log osc_log.csv --log-every 50");
  CHECK(r.status == 0);
  CHECK_CONTAINS(r.out, "run log: 201 rows written to osc_log.csv (every 50 steps)");
  const Table t = read_table("osc_log.csv");
  for (const char* name : {"time_s", "step", "kinetic_J", "elastic_J", "connections", "created", "broken",
                           "components", "largest_strain", "vicinity_ms", "forces_ms", "integrate_ms", "step_ms"}) {
    bool found = false;
    for (const std::string& n : t.names) found = found || n == name;
    CHECK(found);
  }
  CHECK(t.rows.size() == 201);
  if (t.rows.size() != 201) return;
  const double mu = kMass * kMass / (2 * kMass);
  const double w = std::sqrt(kStiffness / mu);
  const double e0 = 0.5 * kStiffness * kStretch * kStretch;
  double worst_elastic = 0.0, worst_kinetic = 0.0;
  for (std::size_t i = 0; i < t.rows.size(); ++i) {
    const double time = t.at(i, "time_s");
    CHECK_NEAR(t.at(i, "step"), 50.0 * i, 0.0);
    CHECK_NEAR(time, 50.0 * i * 1e-5, 1e-12);
    const double c = std::cos(w * time);
    // Symplectic Euler keeps the energy within a band of relative width about
    // w dt = 0.0014 and the phase error is (w dt)^2 / 24 per radian.
    worst_elastic = std::max(worst_elastic, std::abs(t.at(i, "elastic_J") - e0 * c * c) / e0);
    worst_kinetic = std::max(worst_kinetic, std::abs(t.at(i, "kinetic_J") - e0 * (1 - c * c)) / e0);
    CHECK_NEAR(t.at(i, "kinetic_J") + t.at(i, "elastic_J"), e0, 2e-3 * e0);
    CHECK_NEAR(t.at(i, "largest_strain"), kStretch * c / kRest, 2e-3 * kStretch / kRest);
    CHECK(t.at(i, "connections") == 1);
    CHECK(t.at(i, "components") == 1);
    CHECK(t.at(i, "created") == 0);
    CHECK(t.at(i, "broken") == 0);
    CHECK(t.at(i, "step_ms") >= 0.0);
    CHECK(t.at(i, "step_ms") + 1e-3 >= t.at(i, "forces_ms"));
  }
  std::printf("oscillator: worst elastic error %.2e E0, kinetic %.2e E0 over %zu rows\n", worst_elastic,
              worst_kinetic, t.rows.size());
  CHECK(worst_elastic < 3e-3);
  CHECK(worst_kinetic < 3e-3);
  // The energy went back and forth: the log shows at least four swings.
  int turns = 0;
  for (std::size_t i = 2; i < t.rows.size(); ++i) {
    const double a = t.at(i - 2, "elastic_J"), b = t.at(i - 1, "elastic_J"), c = t.at(i, "elastic_J");
    if (b < a && b < c) ++turns;
  }
  CHECK(turns >= 4);
}

// A connection pulled apart: the log counts it broken and the two pieces.
void test_fracture_logged() {
  write_file("pull_apart.toml", R"(
[world]
integrator = "symplectic"
dt = 1e-4
[[material]]
name = "weak"
stiffness = 1000.0
tolerance = 0.5
[[object]]
position = [0.0, 0.0, 0.0]
radius = 0.004
velocity = [-1.0, 0.0, 0.0]
[[object]]
position = [0.01, 0.0, 0.0]
radius = 0.004
velocity = [1.0, 0.0, 0.0]
[[connection]]
a = 0
b = 1
)");
  // Apart at 2 m/s, the 0.5 mm stretch that breaks it comes within 3 steps.
  CommandResult r = run_sculpt("run pull_apart.toml --steps 20 --log pa_log.csv --log-every 10");
  CHECK(r.status == 0);
  const Table t = read_table("pa_log.csv");
  CHECK(t.rows.size() == 3);
  if (t.rows.size() == 3) {
    CHECK(t.at(0, "components") == 1);
    CHECK(t.at(0, "connections") == 1);
    CHECK(t.at(0, "broken") == 0);
    CHECK(t.at(1, "components") == 2);
    CHECK(t.at(1, "connections") == 0);
    CHECK(t.at(1, "broken") == 1);
    CHECK(t.at(2, "broken") == 1);
    CHECK(t.at(2, "elastic_J") == 0.0);
  }
  // A run that ends between rows gets a last row.
  r = run_sculpt("run pull_apart.toml --steps 25 --log pa_log2.csv --log-every 10");
  CHECK(r.status == 0);
  const Table t2 = read_table("pa_log2.csv");
  CHECK(t2.rows.size() == 4);
  if (t2.rows.size() == 4) CHECK(t2.at(3, "step") == 25);
}

std::uint32_t be32(const unsigned char* p) {
  return (std::uint32_t(p[0]) << 24) | (std::uint32_t(p[1]) << 16) | (std::uint32_t(p[2]) << 8) | p[3];
}

void test_plot() {
  CommandResult r = run_sculpt("plot osc_log.csv --out osc_plot.png");
  if (contains(r.out, "gnuplot not found")) {
    std::printf("skipped the drawing: no gnuplot on PATH\n");
    CHECK(r.status == 1);
    return;
  }
  CHECK(r.status == 0);
  CHECK_CONTAINS(r.out, "drew osc_plot.png");
  std::ifstream png("osc_plot.png", std::ios::binary);
  unsigned char head[24] = {};
  png.read(reinterpret_cast<char*>(head), sizeof head);
  CHECK(png.gcount() == 24);
  CHECK(head[1] == 'P' && head[2] == 'N' && head[3] == 'G');
  CHECK(be32(head + 16) == 1400);  // IHDR width and height of the four panels
  CHECK(be32(head + 20) == 900);
  std::ifstream gp("osc_plot.gp");
  std::stringstream script;
  script << gp.rdbuf();
  CHECK_CONTAINS(script.str(), "kinetic_J");
  CHECK_CONTAINS(script.str(), "osc_log.csv");
}

void test_bad_input() {
  CommandResult r = run_sculpt("run oscillator.toml --steps 10 --log-every 5");
  CHECK(r.status == 2);
  CHECK_CONTAINS(r.out, "--log");
  r = run_sculpt("run oscillator.toml --steps 10 --log osc.csv --log-every 0");
  CHECK(r.status == 2);
  CHECK_CONTAINS(r.out, "--log-every");
  r = run_sculpt("run oscillator.toml --steps 10 --log no_such_dir/log.csv");
  CHECK(r.status == 1);
  CHECK_CONTAINS(r.out, "cannot write the run log 'no_such_dir/log.csv'");
  write_file("not_a_log.csv", "id,x,y,z\n0,1,2,3\n");
  r = run_sculpt("plot not_a_log.csv");
  CHECK(r.status == 1);
  CHECK_CONTAINS(r.out, "not_a_log.csv:1: not a sculpt run log");
  std::ifstream good("osc_log.csv");
  std::string header, row;
  std::getline(good, header);
  std::getline(good, row);
  write_file("cut_log.csv", header + "\n" + row + "\n" + row.substr(0, row.size() / 2) + ",x\n");
  r = run_sculpt("plot cut_log.csv");
  CHECK(r.status == 1);
  CHECK_CONTAINS(r.out, "cut_log.csv:3: expected 13 finite numbers");
  write_file("empty_log.csv", header + "\n");
  r = run_sculpt("plot empty_log.csv");
  CHECK(r.status == 1);
  CHECK_CONTAINS(r.out, "has no rows");
  r = run_sculpt("plot osc_log.csv --out osc.jpg");
  CHECK(r.status == 1);
  CHECK_CONTAINS(r.out, "expected a .png");
  r = run_sculpt("plot missing.csv");
  CHECK(r.status == 2);
}

// A session (headless, as fast as possible) writes the log too: rows at the
// start, every N steps and at the end, the oscillator's energies, and the
// same numbers as a plain run of as many steps.
void test_session_log() {
  CommandResult r = run_sculpt("run oscillator.toml --headless --duration 0.001 --log s.csv --log-every 40");
  CHECK(r.status == 0);
  CHECK_CONTAINS(r.out, "run log: 4 rows written to s.csv (every 40 steps)");
  const Table t = read_table("s.csv");
  CHECK(t.rows.size() == 4);
  if (t.rows.size() != 4) return;
  CHECK(t.at(0, "step") == 0 && t.at(1, "step") == 40 && t.at(2, "step") == 80 && t.at(3, "step") == 100);
  const double e0 = 0.5 * kStiffness * kStretch * kStretch;
  const double w = std::sqrt(kStiffness / (kMass / 2));
  for (std::size_t i = 0; i < t.rows.size(); ++i) {
    const double c = std::cos(w * t.at(i, "time_s"));
    CHECK_NEAR(t.at(i, "time_s"), 1e-5 * t.at(i, "step"), 1e-12);
    CHECK_NEAR(t.at(i, "kinetic_J") + t.at(i, "elastic_J"), e0, 2e-3 * e0);
    CHECK_NEAR(t.at(i, "elastic_J"), e0 * c * c, 3e-3 * e0);
    CHECK(t.at(i, "connections") == 1 && t.at(i, "components") == 1);
  }
  CHECK(t.at(3, "kinetic_J") > 0.01 * e0);  // it moved: 1 ms is a sixth of a swing
  // A plain run of the same 100 steps logs the same physics, to the digit.
  r = run_sculpt("run oscillator.toml --steps 100 --threads 1 --log p.csv --log-every 40");
  CHECK(r.status == 0);
  const Table plain = read_table("p.csv");
  CHECK(plain.rows.size() == 4);
  if (plain.rows.size() == 4) {
    for (std::size_t i = 0; i < 4; ++i) {
      for (const char* name : {"time_s", "step", "kinetic_J", "elastic_J", "largest_strain"}) {
        CHECK(plain.at(i, name) == t.at(i, name));
      }
    }
  }
  // --quiet: the log, and nothing on stdout.
  r = run_sculpt("run oscillator.toml --headless --duration 0.001 --log q.csv --quiet");
  CHECK(r.status == 0);
  CHECK(r.out.empty());
  CHECK(read_table("q.csv").rows.size() == 2);
  // A log that cannot be written stops the session before it steps.
  r = run_sculpt("run oscillator.toml --headless --duration 0.001 --log no_such_dir/s.csv");
  CHECK(r.status == 1);
  CHECK_CONTAINS(r.out, "cannot write the run log 'no_such_dir/s.csv'");
  CHECK(!contains(r.out, "steps:"));
}

}  // namespace

int main() {
  RUN_TEST(test_oscillator_energies);
  RUN_TEST(test_fracture_logged);
  RUN_TEST(test_plot);
  RUN_TEST(test_bad_input);
  RUN_TEST(test_session_log);
  return check_exit_code();
}
