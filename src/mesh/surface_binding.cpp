// Binding mesh vertices to lattice objects, and the deformed surface.
#include <sculpt/surface_binding.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace sculpt {
namespace {

VertexBinding empty_binding() {
  VertexBinding b;
  b.object.fill(kNoIndex);
  b.weight.fill(0.0f);
  return b;
}

// The nearest object to lattice coordinates q (in spacings), searched in
// growing shells of lattice points; kNoIndex when the fill is empty.
Index nearest_object(const World& world, const MeshFill& fill, const Vec3& p, std::array<int, 3>& cell_out) {
  const Vec3 q = (p - fill.origin) / fill.spacing;
  const int cx = static_cast<int>(std::lround(q.x())), cy = static_cast<int>(std::lround(q.y())),
            cz = static_cast<int>(std::lround(q.z()));
  const int max_r = std::max({fill.dims[0], fill.dims[1], fill.dims[2]});
  Index best = kNoIndex;
  double best_d = std::numeric_limits<double>::infinity();
  for (int r = 0; r <= max_r; ++r) {
    for (int z = cz - r; z <= cz + r; ++z) {
      for (int y = cy - r; y <= cy + r; ++y) {
        for (int x = cx - r; x <= cx + r; ++x) {
          if (std::max({std::abs(x - cx), std::abs(y - cy), std::abs(z - cz)}) != r) continue;
          const Index o = fill.at(x, y, z);
          if (o == kNoIndex) continue;
          const double d = (world.objects.position[o] - p).squaredNorm();
          if (d < best_d) {
            best_d = d;
            best = o;
            cell_out = {x, y, z};
          }
        }
      }
    }
    // Anything in a further shell is at least (r + 0.5) spacings away.
    if (best != kNoIndex && std::sqrt(best_d) <= (r + 0.5) * fill.spacing) break;
  }
  return best;
}

}  // namespace

Surface bind_surface(const World& world, const TriangleMesh& mesh, const MeshFill& fill) {
  Surface s;
  s.rest = mesh;
  s.spacing = fill.spacing;
  s.binding.reserve(mesh.positions.size());
  for (const Vec3& p : mesh.positions) {
    VertexBinding b = empty_binding();
    std::array<int, 3> nc{0, 0, 0};
    b.primary = nearest_object(world, fill, p, nc);
    if (b.primary == kNoIndex) {
      s.binding.push_back(b);
      continue;
    }
    const Vec3 q = (p - fill.origin) / fill.spacing;
    const int x0 = static_cast<int>(std::floor(q.x())), y0 = static_cast<int>(std::floor(q.y())),
              z0 = static_cast<int>(std::floor(q.z()));
    const Vec3 f = q - Vec3(x0, y0, z0);
    bool full = true;
    for (int k = 0; k < 8 && full; ++k) {
      full = fill.at(x0 + (k & 1), y0 + ((k >> 1) & 1), z0 + ((k >> 2) & 1)) != kNoIndex;
    }
    if (full) {
      for (int k = 0; k < 8; ++k) {
        const int ix = k & 1, iy = (k >> 1) & 1, iz = (k >> 2) & 1;
        b.object[k] = fill.at(x0 + ix, y0 + iy, z0 + iz);
        b.weight[k] = static_cast<float>((ix ? f.x() : 1.0 - f.x()) * (iy ? f.y() : 1.0 - f.y()) *
                                         (iz ? f.z() : 1.0 - f.z()));
      }
      s.binding.push_back(b);
      continue;
    }
    // The corner tetrahedron of the nearest object and one neighbour per axis
    // (towards the vertex when it exists, else away from it).
    const Vec3 d = q - Vec3(nc[0], nc[1], nc[2]);
    std::array<Index, 3> axis_obj{kNoIndex, kNoIndex, kNoIndex};
    std::array<double, 3> coord{0, 0, 0};
    bool tet = true;
    for (int a = 0; a < 3 && tet; ++a) {
      const int toward = d[a] >= 0.0 ? 1 : -1;
      for (int sgn : {toward, -toward}) {
        std::array<int, 3> c = nc;
        c[a] += sgn;
        const Index o = fill.at(c[0], c[1], c[2]);
        if (o != kNoIndex) {
          axis_obj[a] = o;
          coord[a] = d[a] * sgn;  // in units of that edge
          break;
        }
      }
      tet = axis_obj[a] != kNoIndex;
    }
    b.object[0] = b.primary;
    if (tet) {
      b.weight[0] = static_cast<float>(1.0 - coord[0] - coord[1] - coord[2]);
      for (int a = 0; a < 3; ++a) {
        b.object[1 + a] = axis_obj[a];
        b.weight[1 + a] = static_cast<float>(coord[a]);
      }
    } else {
      b.weight[0] = 1.0f;
      b.offset = (p - world.objects.position[b.primary]).cast<float>();
    }
    s.binding.push_back(b);
  }
  return s;
}

bool SurfaceDeformer::connected(Index i, Index j) const {
  const auto begin = m_neighbour.begin() + m_offset[i], end = m_neighbour.begin() + m_offset[i + 1];
  return std::binary_search(begin, end, j);
}

void SurfaceDeformer::update(const World& world, const Surface& surface) {
  // Sorted neighbour lists of every object (CSR).
  const Index n = world.objects.size();
  const ConnectionStore& c = world.connections;
  m_offset.assign(static_cast<std::size_t>(n) + 1, 0);
  for (Index k = 0; k < c.size(); ++k) {
    ++m_offset[c.a[k] + 1];
    ++m_offset[c.b[k] + 1];
  }
  for (Index i = 0; i < n; ++i) m_offset[i + 1] += m_offset[i];
  m_cursor.assign(m_offset.begin(), m_offset.end() - 1);
  m_neighbour.resize(m_offset[n]);
  for (Index k = 0; k < c.size(); ++k) {
    m_neighbour[m_cursor[c.a[k]]++] = c.b[k];
    m_neighbour[m_cursor[c.b[k]]++] = c.a[k];
  }
  for (Index i = 0; i < n; ++i) {
    std::sort(m_neighbour.begin() + m_offset[i], m_neighbour.begin() + m_offset[i + 1]);
  }

  const std::size_t vn = surface.rest.positions.size();
  m_positions.resize(vn);
  for (std::size_t v = 0; v < vn; ++v) {
    const VertexBinding& b = surface.binding[v];
    if (b.primary == kNoIndex || b.primary >= n) {
      m_positions[v] = surface.rest.positions[v];
      continue;
    }
    Vec3 sum = Vec3::Zero();
    double w_sum = 0.0;
    for (int k = 0; k < 8; ++k) {
      const Index o = b.object[k];
      if (o == kNoIndex || o >= n) continue;
      if (o != b.primary && !connected(b.primary, o)) continue;  // across a crack
      sum += static_cast<double>(b.weight[k]) * world.objects.position[o];
      w_sum += b.weight[k];
    }
    if (std::fabs(w_sum) > 1e-6 && std::fabs(w_sum - 1.0) < 1e-4) {
      m_positions[v] = sum + b.offset.cast<double>();
    } else if (std::fabs(w_sum) > 0.25) {
      m_positions[v] = sum / w_sum + b.offset.cast<double>();
    } else {
      // Too little of the binding is left on this side: follow the primary.
      m_positions[v] = world.objects.position[b.primary] + b.offset.cast<double>();
    }
  }

  vertex_normals(m_positions, surface.rest.triangles, m_normals);
}

TriangleMesh deformed_mesh(const World& world, const Surface& surface) {
  SurfaceDeformer d;
  d.update(world, surface);
  TriangleMesh m;
  m.positions = d.positions();
  m.triangles = surface.rest.triangles;
  return m;
}

}  // namespace sculpt
