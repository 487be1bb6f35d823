// Per-connection and per-object fields of a world for analysis output
// (include/sculpt/run_fields.h).
#include <sculpt/run_fields.h>

#include <algorithm>
#include <cmath>

namespace sculpt {

double connection_strain(const World& world, Index c) {
  const ConnectionStore& k = world.connections;
  const double rest = k.rest_length[c];
  if (!(rest > 0.0)) return 0.0;
  const double len = (world.objects.position[k.b[c]] - world.objects.position[k.a[c]]).norm();
  return (len - rest) / rest;
}

double connection_tension(const World& world, Index c) {
  const ConnectionStore& k = world.connections;
  const double len = (world.objects.position[k.b[c]] - world.objects.position[k.a[c]]).norm();
  return k.stiffness[c] * (len - k.rest_length[c]);
}

double largest_strain(const World& world) {
  double best = 0.0;
  for (Index c = 0; c < world.connections.size(); ++c) {
    const double s = connection_strain(world, c);
    if (std::abs(s) > std::abs(best)) best = s;
  }
  return best;
}

void object_strain_and_load(const World& world, std::vector<double>& strain, std::vector<double>& load) {
  const ConnectionStore& c = world.connections;
  strain.assign(world.objects.size(), 0.0);
  load.assign(world.objects.size(), 0.0);
  for (Index k = 0; k < c.size(); ++k) {
    const double s = connection_strain(world, k);
    const double tension = connection_tension(world, k);
    const double t = c.tolerance[k];
    const double l = tension <= 0.0 ? 0.0 : t > 0.0 ? tension / t : 1.0;
    for (const Index i : {c.a[k], c.b[k]}) {
      if (std::abs(s) > std::abs(strain[i])) strain[i] = s;
      load[i] = std::max(load[i], l);
    }
  }
}

}  // namespace sculpt
