// Per-connection and per-object fields of a world for analysis output
// (include/sculpt/run_fields.h).
#include <sculpt/run_fields.h>

#include <cmath>

namespace sculpt {

namespace {
ConnectionMeasure measure(const World& world, Index c) {
  const ConnectionStore& k = world.connections;
  const double len = (world.objects.position[k.b[c]] - world.objects.position[k.a[c]]).norm();
  return measure_connection(len, k.rest_length[c], k.stiffness[c], k.tolerance[c]);
}
}  // namespace

double connection_strain(const World& world, Index c) { return measure(world, c).strain; }

double connection_tension(const World& world, Index c) { return measure(world, c).tension; }

double largest_strain(const World& world) {
  double best = 0.0;
  for (Index c = 0; c < world.connections.size(); ++c) {
    const double s = connection_strain(world, c);
    if (std::abs(s) > std::abs(best)) best = s;
  }
  return best;
}

}  // namespace sculpt
