// Triangle mesh helpers: welding by position, orientation, bounds, volume,
// placement, normals.
#include <sculpt/mesh.h>

#include <sculpt/hash.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>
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

void vertex_normals(const std::vector<Vec3>& positions, const std::vector<std::array<Index, 3>>& triangles,
                    std::vector<Vec3>& normals) {
  normals.assign(positions.size(), Vec3::Zero());
  for (const auto& t : triangles) {
    const Vec3 n = (positions[t[1]] - positions[t[0]]).cross(positions[t[2]] - positions[t[0]]);
    for (Index v : t) normals[v] += n;
  }
  for (Vec3& n : normals) {
    const double len = n.norm();
    n = len > 0.0 ? Vec3(n / len) : Vec3::UnitZ();
  }
}

std::size_t orient_outward(TriangleMesh& mesh) {
  const std::size_t nt = mesh.triangles.size();
  // Each undirected edge with the triangles that use it, by sorting (edge, triangle) records.
  struct Use {
    Index lo, hi;
    std::uint32_t triangle;
  };
  std::vector<Use> uses;
  uses.reserve(3 * nt);
  for (std::size_t t = 0; t < nt; ++t) {
    for (int k = 0; k < 3; ++k) {
      const Index a = mesh.triangles[t][k], b = mesh.triangles[t][(k + 1) % 3];
      uses.push_back({std::min(a, b), std::max(a, b), static_cast<std::uint32_t>(t)});
    }
  }
  std::sort(uses.begin(), uses.end(), [](const Use& x, const Use& y) {
    return x.lo != y.lo ? x.lo < y.lo : x.hi != y.hi ? x.hi < y.hi : x.triangle < y.triangle;
  });
  // Manifold edges join their two triangles (CSR adjacency).
  std::vector<std::uint32_t> offset(nt + 1, 0);
  std::vector<std::array<std::uint32_t, 2>> pairs;
  std::vector<std::array<Index, 2>> pair_edge;
  for (std::size_t u = 0; u < uses.size();) {
    std::size_t v = u + 1;
    while (v < uses.size() && uses[v].lo == uses[u].lo && uses[v].hi == uses[u].hi) ++v;
    if (v - u == 2 && uses[u].triangle != uses[u + 1].triangle) {
      pairs.push_back({uses[u].triangle, uses[u + 1].triangle});
      pair_edge.push_back({uses[u].lo, uses[u].hi});
      ++offset[uses[u].triangle + 1];
      ++offset[uses[u + 1].triangle + 1];
    }
    u = v;
  }
  std::partial_sum(offset.begin(), offset.end(), offset.begin());
  std::vector<std::uint32_t> next(offset.back()), via(offset.back());
  std::vector<std::uint32_t> cursor(offset.begin(), offset.end() - 1);
  for (std::size_t p = 0; p < pairs.size(); ++p) {
    next[cursor[pairs[p][0]]] = pairs[p][1];
    via[cursor[pairs[p][0]]++] = static_cast<std::uint32_t>(p);
    next[cursor[pairs[p][1]]] = pairs[p][0];
    via[cursor[pairs[p][1]]++] = static_cast<std::uint32_t>(p);
  }
  // Runs a -> b in triangle t?
  const auto runs_forward = [&](std::size_t t, Index a, Index b) {
    for (int k = 0; k < 3; ++k) {
      if (mesh.triangles[t][k] == a && mesh.triangles[t][(k + 1) % 3] == b) return true;
    }
    return false;
  };
  // Breadth-first over each part: a neighbour must run the shared edge the other way.
  std::vector<std::uint8_t> seen(nt, 0);
  std::vector<std::uint32_t> part;
  std::size_t turned = 0;
  for (std::size_t start = 0; start < nt; ++start) {
    if (seen[start]) continue;
    part.clear();
    part.push_back(static_cast<std::uint32_t>(start));
    seen[start] = 1;
    std::vector<std::uint8_t> flipped_in_part;
    for (std::size_t q = 0; q < part.size(); ++q) {
      const std::uint32_t t = part[q];
      for (std::uint32_t e = offset[t]; e < offset[t + 1]; ++e) {
        const std::uint32_t n = next[e];
        if (seen[n]) continue;
        seen[n] = 1;
        const auto [lo, hi] = pair_edge[via[e]];
        if (runs_forward(t, lo, hi) == runs_forward(n, lo, hi)) {
          std::swap(mesh.triangles[n][1], mesh.triangles[n][2]);
          ++turned;
          seen[n] = 2;  // turned: counted again if the whole part is turned back
        }
        part.push_back(n);
      }
    }
    double volume6 = 0.0;
    for (std::uint32_t t : part) {
      const auto& tri = mesh.triangles[t];
      volume6 += mesh.positions[tri[0]].dot(mesh.positions[tri[1]].cross(mesh.positions[tri[2]]));
    }
    if (volume6 < 0.0) {
      for (std::uint32_t t : part) {
        std::swap(mesh.triangles[t][1], mesh.triangles[t][2]);
        turned += seen[t] == 2 ? -1 : 1;
      }
    }
  }
  return turned;
}

}  // namespace sculpt
