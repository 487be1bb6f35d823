// Materials the physics tests share.
#pragma once

#include <sculpt/world.h>

#include <limits>
#include <string>

/// A material that loses no energy and never breaks: no drag, no friction, no
/// bond damping, an infinite tolerance; its bonds of stiffness k (N/m).
inline sculpt::Material lossless_material(double k = 1000.0, const std::string& name = "plain") {
  sculpt::Material m;
  m.name = name;
  m.stiffness = k;
  m.bond_damping = 0.0;
  m.drag = 0.0;
  m.friction = 0.0;
  m.tolerance = std::numeric_limits<double>::infinity();
  return m;
}
