// The names of the run's enums as they are written in scene files, on the
// command line and in reports: one table per enum, so a new enumerator is one
// new row here and every parser, help text and report knows it (like Box2D's
// and Jolt's ...ToString). Text never reaches the core: io and app parse with
// these tables, the core only sees the enums.
#pragma once

#include <sculpt/pair_search.h>
#include <sculpt/sphere_tree.h>
#include <sculpt/world.h>

#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace sculpt {

/// One row of a names table: an enumerator and its name.
template <class Enum>
struct EnumName {
  Enum value;        ///< the enumerator
  const char* name;  ///< its name in files and on the command line (lower case)
};

/// The table of an enum's names; specialised once per enum below, in the
/// order help texts list them.
template <class Enum>
struct EnumNames;

template <>
struct EnumNames<VicinityMethod> {
  static constexpr EnumName<VicinityMethod> kRows[] = {
      {VicinityMethod::kHalf, "half"},
      {VicinityMethod::kMedian, "median"},
      {VicinityMethod::kBrute, "brute"},
  };
};

template <>
struct EnumNames<Integrator> {
  static constexpr EnumName<Integrator> kRows[] = {
      {Integrator::kSymplecticEuler, "symplectic"},
      {Integrator::kForwardEuler, "euler"},
      {Integrator::kImplicitEuler, "implicit"},
  };
};

template <>
struct EnumNames<PairSchedule> {
  static constexpr EnumName<PairSchedule> kRows[] = {
      {PairSchedule::kBalanced, "balanced"},
      {PairSchedule::kPartitioned, "partitioned"},
  };
};

/// The name of `value` ("half"), or "?" for a value outside the table.
template <class Enum>
constexpr const char* name_of(Enum value) {
  for (const EnumName<Enum>& row : EnumNames<Enum>::kRows) {
    if (row.value == value) return row.name;
  }
  return "?";
}

/// The enumerator named `text` (exact, lower case), or nullopt.
template <class Enum>
constexpr std::optional<Enum> parse_name(std::string_view text) {
  for (const EnumName<Enum>& row : EnumNames<Enum>::kRows) {
    if (std::string_view(row.name) == text) return row.value;
  }
  return std::nullopt;
}

/// Every name of the enum, in table order (for CLI11's IsMember, did-you-mean).
template <class Enum>
std::vector<std::string> names_of() {
  std::vector<std::string> names;
  for (const EnumName<Enum>& row : EnumNames<Enum>::kRows) names.emplace_back(row.name);
  return names;
}

/// The names joined for a message: "half, median or brute" (`last` = "or"),
/// "half, median and brute" (`last` = "and").
template <class Enum>
std::string name_choices(std::string_view last = "or") {
  std::string text;
  const std::size_t n = std::size(EnumNames<Enum>::kRows);
  for (std::size_t i = 0; i < n; ++i) {
    if (i > 0) {
      text += i + 1 == n ? " " : ", ";
      if (i + 1 == n) (text += last) += ' ';
    }
    text += EnumNames<Enum>::kRows[i].name;
  }
  return text;
}

/// The sphere tree's split rule for a vicinity method (kBrute builds no tree;
/// its rule is kHalf, unused).
constexpr SplitRule split_rule_of(VicinityMethod method) {
  return method == VicinityMethod::kMedian ? SplitRule::kMedian : SplitRule::kHalf;
}

}  // namespace sculpt
