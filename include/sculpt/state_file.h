// Save and resume: the whole simulation state in a versioned binary file
// (docs/state-format.md). Loading checks the checksum, every count against
// the bytes left and every index against its range, so a truncated or
// corrupt file is refused with a message and never allocates beyond its size.
#pragma once

#include <sculpt/surface_binding.h>
#include <sculpt/world.h>

#include <cstdint>
#include <string>
#include <vector>

namespace sculpt {

/// Version written by save_state; load_state reads this version only.
inline constexpr std::uint32_t kStateFormatVersion = 2;  // 2: floor, solver settings, plastic materials

/// What a state file holds.
struct SimulationState {
  World world;                    ///< settings, materials, objects, connections, groups, time, steps
  std::vector<Surface> surfaces;  ///< bound surface meshes (imported meshes), may be empty
  double time_step = 0.0;         ///< the step length in use when saved, s (0: unknown)
};

/// Writes the state to `path` through a temporary file renamed into place, so
/// an existing file survives a failed save. Throws InputError.
void save_state(const std::string& path, const World& world, const std::vector<Surface>& surfaces,
                double time_step);

/// Reads a state file. Throws InputError naming the file and what is wrong.
SimulationState load_state(const std::string& path);

}  // namespace sculpt
