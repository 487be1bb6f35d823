// Sessions on the command line: `sculpt run --script/--record/--window/--ratio`
// and bad key scripts (file:line, exit 1). SCULPT_BINARY is the executable.
#include <dirent.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <string>

#include "check.h"
#include "run_command.h"

namespace {

using Result = CommandResult;

Result run(const std::string& args, const std::string& env = "") { return run_sculpt(args, env); }

bool has(const Result& r, const std::string& part) {
  const bool ok = r.out.find(part) != std::string::npos;
  if (!ok) std::fprintf(stderr, "output lacks \"%s\":\n%s\n", part.c_str(), r.out.c_str());
  return ok;
}

std::string hash_of(const Result& r) {
  const std::size_t at = r.out.find("state hash: ");
  return at == std::string::npos ? std::string() : r.out.substr(at + 12, 16);
}

// Runs `sculpt ARGS` (its output to /dev/null) and counts its threads
// (/proc/PID/task) every millisecond until it exits; returns the most seen
// at once, `status` the exit status.
int most_threads_of(const std::string& args, int& status) {
  const std::string command = "exec " + std::string(SCULPT_BINARY) + " " + args + " >/dev/null 2>&1";
  const pid_t pid = fork();
  if (pid == 0) {
    execl("/bin/sh", "sh", "-c", command.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  const std::string tasks = "/proc/" + std::to_string(pid) + "/task";
  int most = 0, raw = 0;
  while (waitpid(pid, &raw, WNOHANG) == 0) {
    if (DIR* dir = opendir(tasks.c_str())) {
      int n = 0;
      while (const dirent* e = readdir(dir)) n += e->d_name[0] != '.';
      closedir(dir);
      most = std::max(most, n);
    }
    usleep(1000);
  }
  status = WIFEXITED(raw) ? WEXITSTATUS(raw) : 128 + WTERMSIG(raw);
  return most;
}

void test_threads_in_all() {
  // --threads N is N threads in all: the session's stepper runs on the run's
  // pool (the one the mesh fills use), not on a second pool beside it. So
  // --threads 3 has two threads more than --threads 1 (its two workers), not
  // four. Headless, as fast as possible: the session steps on the main thread.
  std::ofstream("cli_threads.keys") << "0 1 down\n0 1 up\n0 right down\n2 right up\n2 end\n";
  int one_status = -1, three_status = -1;
  const int one = most_threads_of("run --script cli_threads.keys --threads 1 --quiet", one_status);
  const int three = most_threads_of("run --script cli_threads.keys --threads 3 --quiet", three_status);
  std::printf("threads of a scripted session: %d with --threads 1, %d with --threads 3\n", one, three);
  CHECK(one_status == 0 && three_status == 0);
  CHECK(one >= 1);
  CHECK(three - one == 2);
}

void test_help_names_the_session_options() {
  const Result r = run("run --help");
  CHECK(r.status == 0);
  CHECK(has(r, "--script"));
  CHECK(has(r, "--record"));
  CHECK(has(r, "--window"));
  CHECK(has(r, "--ratio"));
}

void test_bad_scripts() {
  std::ofstream("cli_bad.keys") << "# a comment\n0.1 left down\n0.2 fly down\n";
  Result r = run("run --script cli_bad.keys");
  CHECK(r.status == 1);
  CHECK(has(r, "cli_bad.keys:3:"));
  CHECK(has(r, "unknown key 'fly'"));
  std::ofstream("cli_bad2.keys") << "0.5 right down\n0.1 right up\n";
  r = run("run --script cli_bad2.keys");
  CHECK(r.status == 1);
  CHECK(has(r, "cli_bad2.keys:2:"));
  r = run("run --script no_such_file.keys");
  CHECK(r.status == 2);
  r = run("run --window --headless");
  CHECK(r.status == 2);
  r = run("run --ratio 0");
  CHECK(r.status == 2);
  r = run("run --script cli_bad2.keys --steps 10");
  CHECK(r.status == 2);
  CHECK(has(r, "--duration"));
}

void test_script_record_replay() {
  // Key events apply at step boundaries: the default scene's steps are 1/60 s.
  std::ofstream("cli_moves.keys") << "0 2 down\n0 2 up\n0 left down\n0.0333 left up\n0.06 end\n";
  const Result a = run("run --script cli_moves.keys --record cli_rec.keys --threads 1");
  CHECK(a.status == 0);
  CHECK(has(a, "manipulator-2: centre 0.07933"));  // 0.02 m/s for two steps (1/30 s) along -x
  CHECK(has(a, "keys recorded: cli_rec.keys (4 events)"));
  const Result b = run("run --script cli_rec.keys --threads 2");
  CHECK(b.status == 0);
  CHECK(!hash_of(a).empty() && hash_of(a) == hash_of(b));
  // Paced at a ratio (headless, live clock): the same steps, the same state.
  const Result c = run("run --script cli_rec.keys --headless --ratio 0.5");
  CHECK(c.status == 0);
  CHECK(hash_of(c) == hash_of(a));
}

void test_export_and_save_keys() {
  // E writes the skin (a smooth closed surface of the default bar) as OBJ, K
  // the whole state, which a later run continues.
  std::remove("sculpt-export-000.obj");
  std::remove("sculpt-session-000.state");
  std::ofstream("cli_io.keys") << "0.01 e down\n0.01 e up\n0.02 k down\n0.02 k up\n0.03 end\n";
  Result r = run("run --script cli_io.keys --threads 1");
  CHECK(r.status == 0);
  CHECK(has(r, "skin written: sculpt-export-000.obj"));
  CHECK(has(r, "state saved: sculpt-session-000.state"));
  {
    std::ifstream obj("sculpt-export-000.obj");
    int vertices = 0, faces = 0;
    std::string line;
    while (std::getline(obj, line)) {
      vertices += line.rfind("v ", 0) == 0;
      faces += line.rfind("f ", 0) == 0;
    }
    CHECK(vertices > 1000);
    CHECK(faces > 2 * vertices - 100 && faces < 2 * vertices + 100);  // closed, genus 0: F = 2V - 4
  }
  r = run("run --load sculpt-session-000.state --steps 20 --threads 1");
  CHECK(r.status == 0);
  CHECK(has(r, "objects: 587"));

  // With a mesh, E writes its deformed surface as OBJ.
  std::ofstream cube("cli_cube.obj");
  cube << "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
          "f 1 3 2\nf 1 4 3\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\nf 2 3 7\nf 2 7 6\n"
          "f 3 4 8\nf 3 8 7\nf 4 1 5\nf 4 5 8\n";
  cube.close();
  std::remove("sculpt-export-000.obj");
  r = run("run cli_cube.obj --mesh-size 0.05 --objects 500 --script cli_io.keys --threads 1");
  CHECK(r.status == 0);
  CHECK(has(r, "surface written: sculpt-export-000.obj"));
  std::ifstream obj("sculpt-export-000.obj");
  int vertices = 0;
  std::string line;
  while (std::getline(obj, line)) vertices += line.rfind("v ", 0) == 0;
  CHECK(vertices == 8);
}

void test_undo_redo_reset() {
  // Undo after a press restores the state of before it (the hash at the
  // boundary where the press went in); redo restores the state undo left.
  std::ofstream("cli_u0.keys") << "0.02 end\n";
  std::ofstream("cli_u1.keys") << "0.02 shift down\n0.02 3 down\n0.02 3 up\n0.02 right down\n"
                                  "0.06 right up\n0.07 end\n";
  std::ofstream("cli_u2.keys") << "0.02 shift down\n0.02 3 down\n0.02 3 up\n0.02 right down\n"
                                  "0.06 right up\n0.07 undo\n0.07 end\n";
  std::ofstream("cli_u3.keys") << "0.02 shift down\n0.02 3 down\n0.02 3 up\n0.02 right down\n"
                                  "0.06 right up\n0.07 undo\n0.08 redo\n0.08 end\n";
  const Result before = run("run --script cli_u0.keys --threads 1");
  const Result after = run("run --script cli_u1.keys --threads 1");
  const Result undone = run("run --script cli_u2.keys --threads 1 --record cli_u2_rec.keys");
  const Result redone = run("run --script cli_u3.keys --threads 2");
  CHECK(before.status == 0 && after.status == 0 && undone.status == 0 && redone.status == 0);
  CHECK(!hash_of(before).empty() && hash_of(before) != hash_of(after));
  CHECK(hash_of(undone) == hash_of(before));
  CHECK(hash_of(redone) == hash_of(after));
  CHECK(has(undone, "manipulator-3: centre 0.08000 0.00000"));
  // 0.1 m/s from the step boundary after 0.02 s (2/60) to the one after 0.06 s (4/60): 1/30 s.
  CHECK(has(redone, "manipulator-3: centre 0.08333 0.00000"));
  // The record keeps the undo; its replay is the same state.
  const Result replay = run("run --script cli_u2_rec.keys --threads 2");
  CHECK(hash_of(replay) == hash_of(undone));
  // Reset: back to the start (the material too); undoable.
  std::ofstream("cli_u4.keys") << "0.02 3 down\n0.02 3 up\n0.02 up down\n0.05 up up\n0.05 g down\n"
                                  "0.05 g up\n0.06 reset\n0.06 end\n";
  const Result reset = run("run --script cli_u4.keys --threads 1");
  std::ofstream("cli_u7.keys") << "0 end\n";
  const Result start = run("run --script cli_u7.keys --threads 1");
  CHECK(has(reset, "manipulator-3: centre 0.08000 0.00000 0.04000"));
  CHECK(!hash_of(start).empty() && hash_of(reset) == hash_of(start));
  // Bad commands are refused with the line.
  std::ofstream("cli_u5.keys") << "0.01 speed -1\n";
  Result bad = run("run --script cli_u5.keys");
  CHECK(bad.status == 1);
  CHECK(has(bad, "cli_u5.keys:1:"));
  std::ofstream("cli_u6.keys") << "0.01 view 1.0\n";
  bad = run("run --script cli_u6.keys");
  CHECK(bad.status == 1);
  CHECK(has(bad, "'view' takes 2 number(s), got 1"));
}

void test_outputs_of_a_scripted_session() {
  // Every output option with --script: the state to continue, frames coloured
  // by strain, the points; the saved state continues to the hash of an
  // uninterrupted session.
  std::ofstream("cli_o1.keys") << "0.01 3 down\n0.01 3 up\n0.01 shift down\n0.01 up down\n0.03 up up\n"
                                  "0.03 shift up\n0.04 end\n";
  std::ofstream("cli_o2.keys") << "0.06 end\n";
  std::ofstream("cli_o12.keys") << "0.01 3 down\n0.01 3 up\n0.01 shift down\n0.01 up down\n0.03 up up\n"
                                   "0.03 shift up\n0.06 end\n";
  std::remove("cli_o.state");
  std::remove("cli_o.ply");
  std::system("rm -rf cli_o_frames");
  const Result a = run("run --script cli_o1.keys --save cli_o.state --frames cli_o_frames --color-by strain "
                       "--export-points cli_o.ply --threads 1");
  CHECK(a.status == 0);
  CHECK(has(a, "frames: "));
  CHECK(has(a, "state saved to cli_o.state"));
  CHECK(has(a, "points written to cli_o.ply"));
  std::ifstream frame("cli_o_frames/frame_000001.png");
  CHECK(frame.good());
  std::ifstream ply("cli_o.ply");
  CHECK(ply.good());
  const Result b = run("run --load cli_o.state --script cli_o2.keys --threads 1");
  const Result whole = run("run --script cli_o12.keys --threads 1");
  CHECK(b.status == 0 && whole.status == 0);
  CHECK(!hash_of(whole).empty() && hash_of(b) == hash_of(whole));
  // --quiet: nothing on stdout, for a plain run too.
  const Result q = run("run --steps 5 --quiet --threads 1", "");
  CHECK(q.status == 0 && q.out.empty());
  const Result qs = run("run --script cli_o2.keys --quiet --threads 1");
  CHECK(qs.status == 0 && qs.out.empty());
  // Session-only options without a session are refused, not ignored.
  const Result shots = run("run --steps 5 --shots x");
  CHECK(shots.status == 2);
  CHECK(has(shots, "--shots applies to a session"));
  // --export with no mesh: the session writes the skin at its end.
  const Result ex = run("run --script cli_o2.keys --threads 1 --export cli_session_skin.obj");
  CHECK(ex.status == 0);
  CHECK(has(ex, "skin written to cli_session_skin.obj"));
}

}  // namespace

int main() {
  RUN_TEST(test_help_names_the_session_options);
  RUN_TEST(test_bad_scripts);
  RUN_TEST(test_script_record_replay);
  RUN_TEST(test_export_and_save_keys);
  RUN_TEST(test_undo_redo_reset);
  RUN_TEST(test_outputs_of_a_scripted_session);
  RUN_TEST(test_threads_in_all);
  return check_exit_code();
}
