// Running the sculpt executable from a test, as a user would: the exit
// status and everything it printed. SCULPT_BINARY is the built executable.
#pragma once

#include <sys/wait.h>

#include <cstdio>
#include <string>

#include "check.h"

/// What a command printed (stdout and stderr together) and its exit status
/// (128 + signal when it was killed).
struct CommandResult {
  int status = -1;
  std::string out;
};

/// Runs `sculpt ARGS`, with `env` ("NAME=value ...") in front when given.
inline CommandResult run_sculpt(const std::string& args, const std::string& env = "") {
  const std::string cmd =
      env + (env.empty() ? "" : " ") + std::string(SCULPT_BINARY) + " " + args + " 2>&1";
  CommandResult r;
  FILE* pipe = popen(cmd.c_str(), "r");
  if (!pipe) return r;
  char buf[4096];
  std::size_t got;
  while ((got = std::fread(buf, 1, sizeof buf, pipe)) > 0) r.out.append(buf, got);
  const int raw = pclose(pipe);
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : 128 + WTERMSIG(raw);
  return r;
}

/// True when `text` contains `part`.
inline bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

/// Records a failure, printing the whole text, when `text` lacks `part`.
#define CHECK_CONTAINS(text, part)                                                        \
  do {                                                                                    \
    CHECK(contains(text, part));                                                          \
    if (!contains(text, part))                                                            \
      std::fprintf(stderr, "  expected \"%s\" in:\n%s\n", std::string(part).c_str(),      \
                   std::string(text).c_str());                                            \
  } while (0)
