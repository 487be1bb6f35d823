// Number checks for command-line options. CLI11's Range and PositiveNumber
// compare with < and >, which NaN passes (every comparison with NaN is
// false), so `--duration nan` used to run; these also require a finite number.
#pragma once

#include <CLI/CLI.hpp>

#include <cmath>
#include <string>

namespace sculpt {

/// A CLI11 check: a finite number in [min, max].
inline CLI::Validator finite_range(double min, double max) {
  const std::string text = "a finite number in [" + CLI::detail::to_string(min) + ", " + CLI::detail::to_string(max) + "]";
  return CLI::Validator(
      [min, max, text](std::string& s) -> std::string {
        double v = 0.0;
        if (!CLI::detail::lexical_cast(s, v) || !std::isfinite(v) || v < min || v > max) {
          return "expected " + text + ", got '" + s + "'";
        }
        return {};
      },
      "NUMBER in [" + CLI::detail::to_string(min) + ", " + CLI::detail::to_string(max) + "]");
}

/// A CLI11 check: a finite number > 0.
inline CLI::Validator finite_positive() {
  return CLI::Validator(
      [](std::string& s) -> std::string {
        double v = 0.0;
        if (!CLI::detail::lexical_cast(s, v) || !std::isfinite(v) || !(v > 0.0)) {
          return "expected a finite number > 0, got '" + s + "'";
        }
        return {};
      },
      "POSITIVE");
}

}  // namespace sculpt
