// The command line as a user meets it: exit codes and messages of `sculpt`
// for good and bad input. SCULPT_BINARY is the path of the built executable.
#include <cstdio>
#include <fstream>
#include <sstream>
#include <cstdlib>
#include <string>

#include "check.h"
#include "run_command.h"

namespace {

void write_file(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
}


void test_version_and_help() {
  CommandResult r = run_sculpt("--version");
  CHECK(r.status == 0);
  CHECK_CONTAINS(r.out, "sculpt ");
  r = run_sculpt("run --help");
  CHECK(r.status == 0);
  CHECK_CONTAINS(r.out, "--steps");
  r = run_sculpt("pairs --help");
  CHECK(r.status == 0);
  CHECK_CONTAINS(r.out, "--leaf-size");
}

void test_run_default_scene() {
  const CommandResult r = run_sculpt("run --steps 200 --threads 2 --state-out cli_state.csv");
  CHECK(r.status == 0);
  CHECK_CONTAINS(r.out, "objects: 587");
  CHECK_CONTAINS(r.out, "steps: 200");
  CHECK_CONTAINS(r.out, "ratio simulated/real:");
  CHECK_CONTAINS(r.out, "connections created:");
  std::ifstream csv("cli_state.csv");
  std::string line;
  int lines = 0;
  std::getline(csv, line);
  CHECK(line == "id,x,y,z,vx,vy,vz");
  while (std::getline(csv, line)) ++lines;
  CHECK(lines == 587);
}

void test_bad_command_lines() {
  CommandResult r = run_sculpt("run --steps abc");
  CHECK(r.status == 2);
  CHECK_CONTAINS(r.out, "--steps");
  r = run_sculpt("run --dt -1");
  CHECK(r.status == 2);
  CHECK_CONTAINS(r.out, "positive number of seconds");
  r = run_sculpt("run --threads 0");
  CHECK(r.status == 2);
  CHECK_CONTAINS(r.out, "--threads");
  r = run_sculpt("run --vicinity octree");
  CHECK(r.status == 2);
  CHECK_CONTAINS(r.out, "octree");
  r = run_sculpt("run --steps 10 --duration 1");
  CHECK(r.status == 2);
  r = run_sculpt("run no_such_scene.toml");
  CHECK(r.status == 2);
  CHECK_CONTAINS(r.out, "no_such_scene.toml");
  r = run_sculpt("frobnicate");
  CHECK(r.status == 2);
}

void test_bad_scene_file() {
  write_file("cli_bad.toml", "[world]\ndt = \"auto\"\n\n[[material]]\nname = \"m\"\nstifness = 3.0\n");
  const CommandResult r = run_sculpt("run cli_bad.toml --steps 1");
  CHECK(r.status == 1);
  CHECK_CONTAINS(r.out, "cli_bad.toml:6");
  CHECK_CONTAINS(r.out, "stifness");
}

void test_pairs() {
  write_file("cli_spheres.txt",
             "# three spheres in a row, one far away\n"
             "0 0 0 0.6\n1 0 0 0.6  # touches the first and the third\n2 0 0 0.6\n\n"
             "10 10 10 1\n");
  for (const char* method : {"half", "median", "brute"}) {
    const CommandResult r = run_sculpt(std::string("pairs cli_spheres.txt --list --repeat 3 --vicinity ") + method);
    CHECK(r.status == 0);
    CHECK_CONTAINS(r.out, "n: 4");
    CHECK_CONTAINS(r.out, "pairs: 2");
    CHECK_CONTAINS(r.out, "median: ");
    CHECK_CONTAINS(r.out, "\n0 1\n1 2\n");
  }
  write_file("cli_bad_spheres.txt", "0 0 0 1\n1 2 x 1\n");
  const CommandResult r = run_sculpt("pairs cli_bad_spheres.txt");
  CHECK(r.status == 1);
  CHECK_CONTAINS(r.out, "cli_bad_spheres.txt:2");
}

void test_divergence_is_reported() {
  // Two objects on an unbreakable, stiff spring, stepped 10x over the
  // stability limit (w dt = 20): the run stops with a message that names the
  // cause, instead of printing NaN.
  write_file("cli_diverge.toml",
             "[[material]]\nname = \"stiff\"\nstiffness = 1e4\nbond_damping = 0.0\ntolerance = \"inf\"\n"
             "[[object]]\nposition = [0.0, 0.0, 0.0]\nradius = 0.001\nmass = 0.001\n"
             "[[object]]\nposition = [0.011, 0.0, 0.0]\nradius = 0.001\nmass = 0.001\n"
             "[[connection]]\na = 0\nb = 1\nrest_length = 0.01\n");
  const CommandResult r = run_sculpt("run cli_diverge.toml --integrator symplectic --dt 0.01 --steps 100000 --threads 1");
  CHECK(r.status == 1);
  // Warned up front, with the bound named.
  CHECK_CONTAINS(r.out, "above the stability bound");
  // Stopped within a few steps, not after values overflowed.
  CHECK_CONTAINS(r.out, "diverged at step ");
  const std::size_t at = r.out.find("diverged at step ");
  const long step = at == std::string::npos ? -1 : std::atol(r.out.c_str() + at + 17);
  std::printf("  --dt 0.01 (symplectic): stopped at step %ld\n", step);
  CHECK(step >= 1 && step <= 10);
  CHECK_CONTAINS(r.out, "diverged");
  CHECK_CONTAINS(r.out, "--dt");
  CHECK(!contains(r.out, "nan"));
  // The same scene with the automatic step runs to the end.
  const CommandResult ok = run_sculpt("run cli_diverge.toml --steps 1000 --threads 1");
  CHECK(ok.status == 0);
}

// Exit status 3 (cli.h): a window session with no display to open a window
// on; the message says how to run the same session without one.
void test_no_window_is_status_3() {
  const CommandResult r = run_sculpt("run --window --duration 0.01", "env -u DISPLAY -u WAYLAND_DISPLAY SDL_VIDEODRIVER=x11");
  CHECK(r.status == 3);
  CHECK_CONTAINS(r.out, "--headless");
  const CommandResult headless = run_sculpt("run --headless --duration 0.01", "env -u DISPLAY SDL_VIDEODRIVER=x11");
  CHECK(headless.status == 0);
}

}  // namespace

int main() {
  RUN_TEST(test_version_and_help);
  RUN_TEST(test_run_default_scene);
  RUN_TEST(test_bad_command_lines);
  RUN_TEST(test_bad_scene_file);
  RUN_TEST(test_pairs);
  RUN_TEST(test_divergence_is_reported);
  RUN_TEST(test_no_window_is_status_3);
  return check_exit_code();
}
