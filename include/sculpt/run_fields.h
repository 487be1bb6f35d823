// Quantities of a world that analysis output reports and the stepper does not
// keep: the strain and tension of each connection, and the most strained and
// most loaded connection of each object (the connected pieces are
// label_components, world.h). Shared by the run log (run_log.h) and the
// ParaView series (vtk_series.h), so both report the same numbers.
#pragma once

#include <sculpt/world.h>

#include <cstdint>
#include <vector>

namespace sculpt {

/// Signed strain (L - l) / l of connection c: > 0 stretched; 0 when l = 0.
double connection_strain(const World& world, Index c);
/// Spring tension k (L - l) of connection c, N: > 0 stretched (what breaks it).
double connection_tension(const World& world, Index c);
/// The connection strain of largest magnitude, signed; 0 when there are none.
double largest_strain(const World& world);

/// Per object: the signed strain of its connection of largest |strain| and
/// the tension / tolerance of its most loaded connection (0 unloaded, 1 at
/// breaking; 1 for a stretched connection of tolerance 0), as the renderer's
/// strain and load colours show them. Both are 0 for an unconnected object.
void object_strain_and_load(const World& world, std::vector<double>& strain, std::vector<double>& load);

}  // namespace sculpt
