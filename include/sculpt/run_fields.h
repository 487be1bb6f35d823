// Quantities of a world that analysis output reports and the stepper does not
// keep: the strain and tension of each connection, and the most strained and
// most loaded connection of each object (the connected pieces are
// label_components, world.h). Shared by the run log (run_log.h) and the
// ParaView series (vtk_series.h), so both report the same numbers.
#pragma once

#include <sculpt/world.h>

#include <cmath>

namespace sculpt {

/// What analysis output reports of one connection of rest length l,
/// stiffness k and tolerance t at length L (the one formula of the functions below).
struct ConnectionMeasure {
  double strain;   ///< (L - l) / l, > 0 stretched; 0 when l = 0
  double tension;  ///< k (L - l), N, > 0 stretched
  double load;     ///< tension / t: 0 compressed, 1 at breaking; 1 for a stretched connection of tolerance 0
};
inline ConnectionMeasure measure_connection(double length, double rest, double stiffness, double tolerance) {
  ConnectionMeasure m;
  m.strain = rest > 0.0 ? (length - rest) / rest : 0.0;
  m.tension = stiffness * (length - rest);
  m.load = m.tension <= 0.0 ? 0.0 : tolerance > 0.0 ? m.tension / tolerance : 1.0;
  return m;
}

/// Signed strain (L - l) / l of connection c: > 0 stretched; 0 when l = 0.
double connection_strain(const World& world, Index c);
/// Spring tension k (L - l) of connection c, N: > 0 stretched (what breaks it).
double connection_tension(const World& world, Index c);
/// The connection strain of largest magnitude, signed; 0 when there are none.
double largest_strain(const World& world);

/// Per object: the signed strain of its connection of largest |strain| and
/// the tension / tolerance of its most loaded connection (ConnectionMeasure's
/// load), as the renderer's strain and load colours show them. Both are 0 for
/// an unconnected object. Start from 0 and fold in each of its connections.
inline void fold_object_fields(const ConnectionMeasure& m, double& strain, double& load) {
  // Selects rather than branches: which connection wins is unpredictable.
  const double s = strain, l = load;
  strain = std::abs(m.strain) > std::abs(s) ? m.strain : s;
  load = m.load > l ? m.load : l;
}

}  // namespace sculpt
