// Minimal test macros: no framework. A test file defines test functions,
// runs them from main() with RUN_TEST, and returns check_exit_code().
#pragma once

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <initializer_list>
#include <string>

namespace check_detail {
inline int& failures() {
  static int count = 0;
  return count;
}
inline int& checks() {
  static int count = 0;
  return count;
}
}  // namespace check_detail

/// Records a failure (printing file:line and the expression) when `cond` is false.
#define CHECK(cond)                                                              \
  do {                                                                           \
    ++check_detail::checks();                                                    \
    if (!(cond)) {                                                               \
      ++check_detail::failures();                                                \
      std::fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond); \
    }                                                                            \
  } while (0)

/// Records a failure when |a - b| > tol, printing both values.
#define CHECK_NEAR(a, b, tol)                                                          \
  do {                                                                                 \
    ++check_detail::checks();                                                          \
    const double check_a_ = static_cast<double>(a);                                    \
    const double check_b_ = static_cast<double>(b);                                    \
    if (!(std::fabs(check_a_ - check_b_) <= static_cast<double>(tol))) {               \
      ++check_detail::failures();                                                      \
      std::fprintf(stderr, "%s:%d: CHECK_NEAR failed: %s = %.17g, %s = %.17g, tol %g\n", \
                   __FILE__, __LINE__, #a, check_a_, #b, check_b_,                     \
                   static_cast<double>(tol));                                          \
    }                                                                                  \
  } while (0)

/// Runs one test function and reports its name and its wall time (to see
/// where a test's time goes, e.g. under the sanitizers; no check on it).
#define RUN_TEST(fn)                                              \
  do {                                                            \
    const int check_before_ = check_detail::failures();           \
    const auto check_t0_ = std::chrono::steady_clock::now();      \
    fn();                                                         \
    std::printf("%s %s (%.2f s)\n",                               \
                check_detail::failures() == check_before_ ? "ok  " : "FAIL", #fn, \
                std::chrono::duration<double>(std::chrono::steady_clock::now() - check_t0_).count()); \
    std::fflush(stdout);                                          \
  } while (0)

/// True when `message` contains every one of `parts`; prints each missing part.
inline bool message_has_all(const std::string& message, std::initializer_list<const char*> parts) {
  bool all = true;
  for (const char* part : parts) {
    if (message.find(part) == std::string::npos) {
      std::fprintf(stderr, "message lacks \"%s\": %s\n", part, message.c_str());
      all = false;
    }
  }
  return all;
}

/// Exit code for main(): 0 when every check passed; also fails a file that
/// checked nothing, so an empty test cannot pass.
inline int check_exit_code() {
  std::printf("%d checks, %d failed\n", check_detail::checks(), check_detail::failures());
  if (check_detail::checks() == 0) return 1;
  return check_detail::failures() == 0 ? 0 : 1;
}
