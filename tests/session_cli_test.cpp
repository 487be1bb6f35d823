// Sessions on the command line: `sculpt run --script/--record/--window/--ratio`
// and bad key scripts (file:line, exit 1). SCULPT_BINARY is the executable.
#include <sys/wait.h>

#include <cstdio>
#include <fstream>
#include <string>

#include "check.h"

namespace {

struct Result {
  int status = -1;
  std::string out;
};

Result run(const std::string& args) {
  const std::string cmd = std::string(SCULPT_BINARY) + " " + args + " 2>&1";
  Result r;
  FILE* pipe = popen(cmd.c_str(), "r");
  if (!pipe) return r;
  char buf[4096];
  std::size_t got;
  while ((got = std::fread(buf, 1, sizeof buf, pipe)) > 0) r.out.append(buf, got);
  const int raw = pclose(pipe);
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : 128 + WTERMSIG(raw);
  return r;
}

bool has(const Result& r, const std::string& part) {
  const bool ok = r.out.find(part) != std::string::npos;
  if (!ok) std::fprintf(stderr, "output lacks \"%s\":\n%s\n", part.c_str(), r.out.c_str());
  return ok;
}

std::string hash_of(const Result& r) {
  const std::size_t at = r.out.find("state hash: ");
  return at == std::string::npos ? std::string() : r.out.substr(at + 12, 16);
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
  std::ofstream("cli_moves.keys") << "0.01 2 down\n0.01 2 up\n0.01 left down\n0.05 left up\n0.06 end\n";
  const Result a = run("run --script cli_moves.keys --record cli_rec.keys --threads 1");
  CHECK(a.status == 0);
  CHECK(has(a, "manipulator-2: centre 0.07920"));  // 0.02 m/s for 0.04 s along -x
  CHECK(has(a, "keys recorded: cli_rec.keys (4 events)"));
  const Result b = run("run --script cli_rec.keys --threads 2");
  CHECK(b.status == 0);
  CHECK(!hash_of(a).empty() && hash_of(a) == hash_of(b));
  // Paced at a ratio (headless, live clock): the same steps, the same state.
  const Result c = run("run --script cli_rec.keys --headless --ratio 0.5");
  CHECK(c.status == 0);
  CHECK(hash_of(c) == hash_of(a));
}

}  // namespace

int main() {
  RUN_TEST(test_help_names_the_session_options);
  RUN_TEST(test_bad_scripts);
  RUN_TEST(test_script_record_replay);
  return check_exit_code();
}
