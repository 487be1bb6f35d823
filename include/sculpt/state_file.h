// Save and resume: the whole simulation state in a versioned binary file
// (docs/state-format.md). Loading checks the checksum, every count against
// the bytes left and every index against its range, so a truncated or
// corrupt file is refused with a message and never allocates beyond its size.
#pragma once

#include <sculpt/surface_binding.h>
#include <sculpt/world.h>

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace sculpt {

/// Version written by save_state. load_state reads versions 1 to this one:
/// 1 and 2 were checksummed with a mistyped FNV offset basis, and 1 has no
/// floor, solver settings, plastic material values or solver guess.
inline constexpr std::uint32_t kStateFormatVersion = 4;

/// Largest state file load_state reads, bytes.
inline constexpr std::size_t kMaxStateFileBytes = std::size_t(4) << 30;

/// What a state file holds.
struct SimulationState {
  World world;                    ///< settings, materials, objects, connections, groups, time, steps
  std::vector<Surface> surfaces;  ///< bound surface meshes (imported meshes), may be empty
  double time_step = 0.0;         ///< the step length in use when saved, s (0: unknown)
};

/// Writes the state to `path` through a temporary file renamed into place, so
/// an existing file survives a failed save (a device or FIFO is written
/// directly: output_file.h). Throws InputError naming the file and the reason.
void save_state(const std::string& path, const World& world, const std::vector<Surface>& surfaces,
                double time_step);

/// Reads a state file (a regular file of at most kMaxStateFileBytes). Throws
/// InputError naming the file and what is wrong: a bad header or checksum, a
/// count beyond the file, an index out of range, a clock, setting or per-object
/// value that is not finite or out of range, no objects.
SimulationState load_state(const std::string& path);

/// Reads a state from the bytes of a state file; `source` names it in
/// errors ("state file 'x.state'"). Throws InputError as load_state.
SimulationState parse_state(std::string_view bytes, const std::string& source);

}  // namespace sculpt
