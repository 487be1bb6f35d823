// Range checks of a built world (include/sculpt/world_check.h). Comparisons
// are written so NaN fails them: !(x >= 0), not x < 0.
#include <sculpt/errors.h>
#include <sculpt/world_check.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

namespace sculpt {
namespace {

enum class Bound { kPositive, kNonNegative, kNonNegativeOrInf };

bool within(double x, Bound b) {
  switch (b) {
    case Bound::kPositive: return std::isfinite(x) && x > 0.0;
    case Bound::kNonNegative: return std::isfinite(x) && x >= 0.0;
    case Bound::kNonNegativeOrInf: return x >= 0.0;  // false for NaN
  }
  return false;
}

const char* bound_text(Bound b) {
  switch (b) {
    case Bound::kPositive: return "a finite number > 0";
    case Bound::kNonNegative: return "a finite number >= 0";
    case Bound::kNonNegativeOrInf: return "a number >= 0 or inf";
  }
  return "";
}

[[noreturn]] void refuse(const std::string& source, const char* kind, std::size_t i, const char* field, double x,
                         const char* expected) {
  char value[32];
  std::snprintf(value, sizeof value, "%.6g", x);
  throw InputError(source + ": " + kind + " " + std::to_string(i) + ": " + field + " is " + value + "; expected " +
                   expected);
}

void check_field(const std::string& source, const char* kind, const char* field, const std::vector<double>& v,
                 Bound b) {
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (!within(v[i], b)) refuse(source, kind, i, field, v[i], bound_text(b));
  }
}

void check_vectors(const std::string& source, const char* field, const std::vector<Vec3>& v, double limit) {
  for (std::size_t i = 0; i < v.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      if (!(std::fabs(v[i][k]) <= limit)) {
        char expected[64];
        std::snprintf(expected, sizeof expected, "finite numbers of magnitude <= %g", limit);
        refuse(source, "object", i, field, v[i][k], expected);
      }
    }
  }
}

}  // namespace

void check_world_values(const World& world, const std::string& source) {
  const ObjectStore& o = world.objects;
  if (o.size() == 0) throw InputError(source + ": no objects (nothing to simulate)");
  check_vectors(source, "position", o.position, kMaxWorldCoordinate);
  check_vectors(source, "velocity", o.velocity, std::numeric_limits<double>::max());
  check_field(source, "object", "mass", o.mass, Bound::kPositive);
  check_field(source, "object", "inverse mass", o.inv_mass, Bound::kNonNegative);
  check_field(source, "object", "radius", o.radius, Bound::kPositive);
  for (std::size_t i = 0; i < o.radius.size(); ++i) {
    if (o.radius[i] > kMaxWorldCoordinate) refuse(source, "object", i, "radius", o.radius[i], "a radius <= 1e9 m");
  }
  check_field(source, "object", "stiffness", o.stiffness, Bound::kNonNegative);
  check_field(source, "object", "damping", o.bond_damping, Bound::kNonNegative);
  check_field(source, "object", "drag", o.drag, Bound::kNonNegative);
  check_field(source, "object", "friction", o.friction, Bound::kNonNegative);
  check_field(source, "object", "tolerance", o.tolerance, Bound::kNonNegativeOrInf);
  const ConnectionStore& c = world.connections;
  check_field(source, "connection", "rest length", c.rest_length, Bound::kNonNegative);
  check_field(source, "connection", "stiffness", c.stiffness, Bound::kNonNegative);
  check_field(source, "connection", "damping", c.damping, Bound::kNonNegative);
  check_field(source, "connection", "friction", c.friction, Bound::kNonNegative);
  check_field(source, "connection", "tolerance", c.tolerance, Bound::kNonNegativeOrInf);
}

}  // namespace sculpt
