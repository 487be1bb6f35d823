// Sphere lists for `sculpt pairs`, and object state as CSV.
#pragma once

#include <sculpt/types.h>
#include <sculpt/world.h>

#include <string>
#include <string_view>
#include <vector>

namespace sculpt {

/// Spheres read from a text file.
struct SphereSet {
  std::vector<Vec3> centers;   ///< m
  std::vector<double> radii;   ///< m, >= 0
};

/// Reads "x y z r" lines ('#' starts a comment, blank lines are skipped).
/// Throws InputError naming the file and line of any malformed, non-finite
/// or negative value, and for a missing or empty file.
SphereSet read_sphere_file(const std::string& path);

/// Parses sphere lines from `text`; `source` names it in errors. Throws InputError.
SphereSet parse_sphere_text(std::string_view text, const std::string& source);

/// Writes one line per object, "id,x,y,z,vx,vy,vz", with a header line,
/// at full precision (17 significant digits). Throws InputError when the
/// file cannot be written.
void write_state_csv(const World& world, const std::string& path);

}  // namespace sculpt
