// How often the outputs that make a film of a run take a frame when not told:
// PNG frames (--frames), ParaView frames (--vtk) and LAMMPS dumps
// (export-lammps), in plain runs and sessions alike, so their films play at
// the same rate.
#pragma once

#include <algorithm>
#include <cmath>

namespace sculpt {

/// Frames a simulated second that a run's films take by default.
inline constexpr double kFramesPerSimulatedSecond = 30.0;

/// Steps of `time_step` s (> 0) between two frames of a film by default:
/// the nearest whole number to 1 / (kFramesPerSimulatedSecond time_step), at least 1.
inline long long default_frame_every(double time_step) {
  return std::max<long long>(1, std::llround(1.0 / (kFramesPerSimulatedSecond * time_step)));
}

}  // namespace sculpt
