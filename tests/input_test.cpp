// Input is checked before use: loaders read regular files only, with a size
// bound (no hang on /dev/zero, no block on a FIFO); every number of every
// source (options, scene keys, state files) finite and in range, NaN
// included; step counts that would overflow are refused; a very long run says
// so before it starts, and shows progress when stderr is not a terminal.
#include <sculpt/key_script.h>
#include <sculpt/mesh_import.h>
#include <sculpt/errors.h>
#include <sculpt/scene_loader.h>
#include <sculpt/sphere_file.h>
#include <sculpt/state_file.h>

#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <tuple>

#include "check.h"
#include "run_command.h"

using namespace sculpt;

namespace {

void write_file(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

std::string error_of(const std::function<void()>& load) {
  try {
    load();
  } catch (const InputError& e) {
    return e.what();
  }
  return {};
}

// Every loader, reading `path`.
struct Loader {
  const char* name;
  std::function<void(const std::string&)> load;
};

const Loader kLoaders[] = {
    {"scene", [](const std::string& p) { load_scene_file(p); }},
    {"sphere file", [](const std::string& p) { read_sphere_file(p); }},
    {"key script", [](const std::string& p) { read_key_script(p); }},
    {"state file", [](const std::string& p) { load_state(p); }},
    {"mesh", [](const std::string& p) { import_mesh(p); }},
};

void loaders_refuse_what_is_not_a_regular_file() {
  // A hang or a block would stop the test here: fail after 60 s instead.
  alarm(60);
  ::unlink("input.fifo");
  CHECK(::mkfifo("input.fifo", 0600) == 0);
  std::filesystem::create_directories("input.dir");
  ::unlink("input-zero");
  const bool made = ::mknod("input-zero", S_IFCHR | 0666, makedev(1, 5)) == 0;  // like /dev/zero
  if (!made) std::printf("skipped: a device node (mknod: %s; it needs root)\n", std::strerror(errno));
  for (const Loader& l : kLoaders) {
    const std::string fifo = error_of([&] { l.load("input.fifo"); });
    CHECK(message_has_all(fifo, {"'input.fifo'", "not a regular file"}));
    const std::string dir = error_of([&] { l.load("input.dir"); });
    CHECK(message_has_all(dir, {"'input.dir'", "not a regular file"}));
    if (made) {
      const std::string zero = error_of([&] { l.load("input-zero"); });
      CHECK(message_has_all(zero, {"'input-zero'", "not a regular file"}));
    }
  }
  CHECK(message_has_all(error_of([] { load_state("input.fifo"); }), {"a FIFO (named pipe)"}));
  // Through the command line: a FIFO as the scene and as the key script.
  CommandResult r = run_sculpt("run input.fifo");
  CHECK(r.status == 1);
  CHECK_CONTAINS(r.out, "FIFO");
  r = run_sculpt("run --script input.fifo");
  CHECK(r.status == 1);
  CHECK_CONTAINS(r.out, "FIFO");
  alarm(0);
  ::unlink("input.fifo");
  ::unlink("input-zero");
}

void loaders_have_a_size_bound() {
  // A sparse file just over the text bound (1 GiB) and the state bound (4 GiB):
  // refused from its size, before a byte is read.
  for (const auto& [path, bytes, loader] :
       {std::tuple<const char*, long long, int>{"huge.txt", (1LL << 30) + 1, 1},
        std::tuple<const char*, long long, int>{"huge.state", (4LL << 30) + 1, 3}}) {
    std::FILE* f = std::fopen(path, "wb");
    CHECK(f != nullptr);
    if (f == nullptr) continue;
    const bool sized = ::ftruncate(::fileno(f), bytes) == 0;
    std::fclose(f);
    if (!sized) {
      std::printf("skipped: a sparse file of %lld bytes (%s)\n", bytes, std::strerror(errno));
      continue;
    }
    const Loader& l = kLoaders[loader];  // clang 14 (the sanitizer build) cannot capture a structured binding
    const char* file = path;
    CHECK(message_has_all(error_of([&] { l.load(file); }), {file, "MiB", "more than"}));
    std::remove(path);
  }
}

void options_refuse_nan_and_inf() {
  // CLI11's range checks let NaN through; each of these used to be accepted.
  const char* options[] = {"run --duration",   "run --mesh-size",  "run --mesh-scale", "run --spacing",
                           "run --ratio",      "run --wall-limit", "run --max-fps",    "--max-fps",
                           "--ratio",          "render --zoom",    "render --azimuth", "render --elevation",
                           "bench --time-scale", "bench --speed"};
  for (const char* option : options) {
    for (const char* value : {"nan", "inf", "-nan"}) {
      const std::string args = std::string(option) + " " + value;
      const CommandResult r = run_sculpt(args);
      CHECK(r.status == 2);
      const std::string name = std::string(option).substr(std::string(option).find("--"));
      CHECK_CONTAINS(r.out, name);
      CHECK_CONTAINS(r.out, "finite");
    }
  }
}

void step_counts_do_not_overflow() {
  // 1e16 s at the default scene's 1.1e-4 s step: 9e19 steps, beyond a long long.
  CommandResult r = run_sculpt("run --duration 1e16");
  CHECK(r.status == 1);
  CHECK_CONTAINS(r.out, "--duration 1e+16 s");
  CHECK_CONTAINS(r.out, "steps, more than the limit");
  CHECK(!contains(r.out, "steps: 1\n"));
  write_file("long.toml", "[world]\nduration = 1e300\n"
                          "[[material]]\nname = \"m\"\n"
                          "[[block]]\nmaterial = \"m\"\ncounts = [2, 2, 2]\nspacing = 0.01\nradius = 0.0055\n"
                          "center = [0, 0, 0]\n");
  r = run_sculpt("run long.toml");
  CHECK(r.status == 1);
  CHECK_CONTAINS(r.out, "the scene's duration 1e+300 s");
  // The same bound for a session's --duration.
  r = run_sculpt("run --headless --duration 1e16");
  CHECK(r.status == 1);
  CHECK_CONTAINS(r.out, "steps, more than the limit");
}

void an_overflowing_spacing_is_refused() {
  // A spacing of 1e308 m is a positive finite number, but the mass of its
  // object is inf: refused before the run, not reported as a divergence.
  write_file("cube.obj",
             "v 0 0 0\nv 0.1 0 0\nv 0.1 0.1 0\nv 0 0.1 0\nv 0 0 0.1\nv 0.1 0 0.1\nv 0.1 0.1 0.1\nv 0 0.1 0.1\n"
             "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n");
  const CommandResult r = run_sculpt("run cube.obj --spacing 1e308 --steps 10");
  CHECK(r.status == 1);
  CHECK_CONTAINS(r.out, "cube.obj at --spacing 1e+308 m: object 0: mass is inf");
  CHECK(!contains(r.out, "diverged"));
}

void a_very_long_run_says_so_and_shows_progress() {
  // A stiff, light material under the explicit step: an automatic step of
  // about 1e-11 s, so 0.05 s needs about 5e9 steps. The run says so before it starts and, with
  // stderr a pipe (not a terminal), prints a progress line after 1 s.
  write_file("stiff.toml", "[world]\ndt = \"auto\"\nintegrator = \"symplectic\"\n"
                           "[[material]]\nname = \"stiff\"\ndensity = 0.001\nstiffness = 1e12\n"
                           "[[block]]\nmaterial = \"stiff\"\ncounts = [3, 3, 3]\nspacing = 0.01\nradius = 0.0055\n"
                           "center = [0, 0, 0]\n");
  const CommandResult r = run_sculpt("run stiff.toml --duration 0.05 --threads 1", "timeout -s INT 4");
  CHECK_CONTAINS(r.out, "note: this run takes");
  CHECK_CONTAINS(r.out, "it may run for hours");
  CHECK_CONTAINS(r.out, "elapsed");  // "step N / M (x%), t = ... s, 1 s elapsed"
  CHECK(r.out.find("note: this run takes") < r.out.find("elapsed"));
}

}  // namespace

int main() {
  RUN_TEST(loaders_refuse_what_is_not_a_regular_file);
  RUN_TEST(loaders_have_a_size_bound);
  RUN_TEST(options_refuse_nan_and_inf);
  RUN_TEST(step_counts_do_not_overflow);
  RUN_TEST(an_overflowing_spacing_is_refused);
  RUN_TEST(a_very_long_run_says_so_and_shows_progress);
  return check_exit_code();
}
