// The last check at the edge: every number of a built world finite and in
// range, whichever source it came from (a scene, a mesh fill, a state file).
// A value can be in range on its own and still overflow once combined (a
// spacing of 1e308 m gives a mass of inf kg), and the core assumes valid data,
// so io checks the world it hands on.
#pragma once

#include <sculpt/world.h>

#include <string>

namespace sculpt {

/// Largest coordinate or radius accepted, m: differences of positions stay finite.
inline constexpr double kMaxWorldCoordinate = 1e9;

/// Throws InputError "SOURCE: object I: FIELD is VALUE; expected ..." for the
/// first value out of range: positions and velocities finite (|x| <= kMaxWorldCoordinate),
/// mass and radius finite and > 0, inverse mass, stiffness, damping, drag,
/// friction finite and >= 0, tolerances >= 0 (inf allowed), the same for
/// connections (rest length finite >= 0), at least one object.
void check_world_values(const World& world, const std::string& source);

}  // namespace sculpt
