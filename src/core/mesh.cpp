// Triangle mesh helpers: welding by position, bounds, volume, placement.
#include <sculpt/mesh.h>

#include <sculpt/hash.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <unordered_map>

namespace sculpt {

TriangleMesh weld_by_position(const TriangleMesh& mesh, double tolerance) {
  // Vertices are keyed by their position rounded to a cell of `tolerance`;
  // two vertices closer than the tolerance but in different cells stay apart,
  // which is harmless for exporters' rounding (they round the same way).
  struct Key {
    long long x, y, z;
    bool operator==(const Key&) const = default;
  };
  struct KeyHash {
    std::size_t operator()(const Key& k) const {
      return static_cast<std::size_t>(fnv1a(&k, sizeof k));  // three long longs, no padding
    }
  };
  const double cell = tolerance > 0.0 ? tolerance : 0.0;
  std::unordered_map<Key, Index, KeyHash> ids;
  ids.reserve(mesh.positions.size());
  std::vector<Index> remap(mesh.positions.size(), kNoIndex);
  TriangleMesh out;
  const auto key_of = [&](const Vec3& p) {
    if (cell == 0.0) {
      Key k{};
      std::memcpy(&k.x, &p.x(), sizeof(double));
      std::memcpy(&k.y, &p.y(), sizeof(double));
      std::memcpy(&k.z, &p.z(), sizeof(double));
      return k;
    }
    return Key{std::llround(p.x() / cell), std::llround(p.y() / cell), std::llround(p.z() / cell)};
  };
  for (const auto& t : mesh.triangles) {
    std::array<Index, 3> n{};
    for (int k = 0; k < 3; ++k) {
      const Index v = t[k];
      if (remap[v] == kNoIndex) {
        const Vec3 p = mesh.positions[v] + Vec3::Zero();  // -0 becomes +0
        auto [it, added] = ids.try_emplace(key_of(p), static_cast<Index>(out.positions.size()));
        if (added) out.positions.push_back(mesh.positions[v]);
        remap[v] = it->second;
      }
      n[k] = remap[v];
    }
    if (n[0] == n[1] || n[1] == n[2] || n[0] == n[2]) continue;
    out.triangles.push_back(n);
  }
  return out;
}

Box mesh_bounds(const TriangleMesh& mesh) {
  Box b;
  if (mesh.positions.empty()) return b;
  b.min = b.max = mesh.positions.front();
  for (const Vec3& p : mesh.positions) {
    b.min = b.min.cwiseMin(p);
    b.max = b.max.cwiseMax(p);
  }
  return b;
}

double mesh_volume(const TriangleMesh& mesh) {
  // Relative to the centre of the bounds, so an open mesh's value does not
  // depend on where it lies.
  const Box b = mesh_bounds(mesh);
  const Vec3 o = 0.5 * (b.min + b.max);
  double six_v = 0.0;
  for (const auto& t : mesh.triangles) {
    const Vec3 a = mesh.positions[t[0]] - o, p = mesh.positions[t[1]] - o, c = mesh.positions[t[2]] - o;
    six_v += a.dot(p.cross(c));
  }
  return six_v / 6.0;
}

double mesh_area(const TriangleMesh& mesh) {
  double twice = 0.0;
  for (const auto& t : mesh.triangles) {
    const Vec3& a = mesh.positions[t[0]];
    twice += (mesh.positions[t[1]] - a).cross(mesh.positions[t[2]] - a).norm();
  }
  return 0.5 * twice;
}

double place_mesh(TriangleMesh& mesh, const MeshPlacement& placement) {
  const Box b = mesh_bounds(mesh);
  const Vec3 c = 0.5 * (b.min + b.max);
  const double extent = (b.max - b.min).maxCoeff();
  double s = 1.0;
  if (placement.scale > 0.0) s = placement.scale;
  if (placement.size > 0.0 && extent > 0.0) s = placement.size / extent;
  for (Vec3& p : mesh.positions) p = placement.center + s * (p - c);
  return s;
}

}  // namespace sculpt
