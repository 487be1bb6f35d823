// Meshes the tests write themselves (boxes, a torus, a box with a hole) and
// writers for OBJ, ASCII STL and ASCII PLY, so no test depends on a file.
#pragma once

#include <sculpt/mesh.h>

#include <Eigen/Geometry>

#include <cmath>
#include <cstdio>
#include <string>
#include <numbers>

namespace test_meshes {

using sculpt::Index;
using sculpt::TriangleMesh;
using sculpt::Vec3;

/// Flips every triangle when the mesh's signed volume is negative.
inline void outward_by_volume(TriangleMesh& m) {
  if (sculpt::mesh_volume(m) < 0.0) {
    for (auto& t : m.triangles) std::swap(t[1], t[2]);
  }
}

/// Appends a box [lo, hi] with each face cut into n x n quads; the quad
/// (skip_u, skip_v) of the +z face is left out when skip_u >= 0 (a hole).
inline void add_box(TriangleMesh& m, const Vec3& lo, const Vec3& hi, int n = 1, int skip_u = -1, int skip_v = -1) {
  // Each face: origin corner, two edge vectors (u x v points outward).
  struct Face { Vec3 o, u, v; bool top; };
  const Vec3 d = hi - lo;
  const Face faces[6] = {
      {Vec3(lo.x(), lo.y(), lo.z()), Vec3(0, d.y(), 0), Vec3(d.x(), 0, 0), false},  // -z
      {Vec3(lo.x(), lo.y(), hi.z()), Vec3(d.x(), 0, 0), Vec3(0, d.y(), 0), true},   // +z
      {Vec3(lo.x(), lo.y(), lo.z()), Vec3(d.x(), 0, 0), Vec3(0, 0, d.z()), false},  // -y
      {Vec3(lo.x(), hi.y(), lo.z()), Vec3(0, 0, d.z()), Vec3(d.x(), 0, 0), false},  // +y
      {Vec3(lo.x(), lo.y(), lo.z()), Vec3(0, 0, d.z()), Vec3(0, d.y(), 0), false},  // -x
      {Vec3(hi.x(), lo.y(), lo.z()), Vec3(0, d.y(), 0), Vec3(0, 0, d.z()), false},  // +x
  };
  for (const Face& f : faces) {
    const Index base = static_cast<Index>(m.positions.size());
    for (int j = 0; j <= n; ++j)
      for (int i = 0; i <= n; ++i) m.positions.push_back(f.o + f.u * (double(i) / n) + f.v * (double(j) / n));
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        if (f.top && i == skip_u && j == skip_v) continue;
        const Index a = base + j * (n + 1) + i, b = a + 1, c = a + (n + 1), e = c + 1;
        m.triangles.push_back({a, b, e});
        m.triangles.push_back({a, e, c});
      }
    }
  }
}

inline TriangleMesh box(const Vec3& lo, const Vec3& hi, int n = 1) {
  TriangleMesh m;
  add_box(m, lo, hi, n);
  outward_by_volume(m);
  return m;
}

/// A torus about z: ring radius R, tube radius r.
inline TriangleMesh torus(double R, double r, int nu = 64, int nv = 24) {
  TriangleMesh m;
  const double two_pi = 2.0 * std::numbers::pi;
  for (int i = 0; i < nu; ++i) {
    for (int j = 0; j < nv; ++j) {
      const double u = two_pi * i / nu, v = two_pi * j / nv;
      m.positions.emplace_back((R + r * std::cos(v)) * std::cos(u), (R + r * std::cos(v)) * std::sin(u), r * std::sin(v));
    }
  }
  const auto id = [&](int i, int j) { return static_cast<Index>(((i + nu) % nu) * nv + (j + nv) % nv); };
  for (int i = 0; i < nu; ++i) {
    for (int j = 0; j < nv; ++j) {
      m.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      m.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  }
  outward_by_volume(m);
  return m;
}

/// A UV sphere of radius r about the origin: nu segments around z, nv from pole to pole.
inline TriangleMesh sphere(double r, int nu = 64, int nv = 32) {
  TriangleMesh m;
  const double pi = 3.14159265358979323846;
  m.positions.emplace_back(0.0, 0.0, r);
  for (int j = 1; j < nv; ++j) {
    for (int i = 0; i < nu; ++i) {
      const double u = 2.0 * pi * i / nu, v = pi * j / nv;
      m.positions.emplace_back(r * std::sin(v) * std::cos(u), r * std::sin(v) * std::sin(u), r * std::cos(v));
    }
  }
  m.positions.emplace_back(0.0, 0.0, -r);
  const Index south = static_cast<Index>(m.positions.size() - 1);
  const auto id = [&](int i, int j) { return static_cast<Index>(1 + (j - 1) * nu + (i + nu) % nu); };
  for (int i = 0; i < nu; ++i) {
    m.triangles.push_back({0, id(i, 1), id(i + 1, 1)});
    for (int j = 1; j + 1 < nv; ++j) {
      m.triangles.push_back({id(i, j), id(i, j + 1), id(i + 1, j + 1)});
      m.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i + 1, j)});
    }
    m.triangles.push_back({id(i, nv - 1), south, id(i + 1, nv - 1)});
  }
  outward_by_volume(m);
  return m;
}

/// The mesh with every triangle turned (inward-wound), or every third (mixed).
inline TriangleMesh turned(TriangleMesh m, int every = 1) {
  for (std::size_t t = 0; t < m.triangles.size(); t += static_cast<std::size_t>(every)) {
    std::swap(m.triangles[t][1], m.triangles[t][2]);
  }
  return m;
}

inline bool write_obj(const TriangleMesh& m, const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) return false;
  for (const Vec3& p : m.positions) std::fprintf(f, "v %.9g %.9g %.9g\n", p.x(), p.y(), p.z());
  for (const auto& t : m.triangles) std::fprintf(f, "f %u %u %u\n", t[0] + 1, t[1] + 1, t[2] + 1);
  return std::fclose(f) == 0;
}

inline bool write_stl(const TriangleMesh& m, const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) return false;
  std::fprintf(f, "solid test\n");
  for (const auto& t : m.triangles) {
    const Vec3 n = (m.positions[t[1]] - m.positions[t[0]]).cross(m.positions[t[2]] - m.positions[t[0]]).normalized();
    std::fprintf(f, "facet normal %g %g %g\nouter loop\n", n.x(), n.y(), n.z());
    for (Index v : t) std::fprintf(f, "vertex %.9g %.9g %.9g\n", m.positions[v].x(), m.positions[v].y(), m.positions[v].z());
    std::fprintf(f, "endloop\nendfacet\n");
  }
  std::fprintf(f, "endsolid test\n");
  return std::fclose(f) == 0;
}

inline bool write_ply(const TriangleMesh& m, const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) return false;
  std::fprintf(f, "ply\nformat ascii 1.0\nelement vertex %zu\nproperty float x\nproperty float y\nproperty float z\n",
               m.positions.size());
  std::fprintf(f, "element face %zu\nproperty list uchar int vertex_indices\nend_header\n", m.triangles.size());
  for (const Vec3& p : m.positions) std::fprintf(f, "%.9g %.9g %.9g\n", p.x(), p.y(), p.z());
  for (const auto& t : m.triangles) std::fprintf(f, "3 %u %u %u\n", t[0], t[1], t[2]);
  return std::fclose(f) == 0;
}

inline void write_text(const std::string& path, const std::string& text) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f) {
    std::fwrite(text.data(), 1, text.size(), f);
    std::fclose(f);
  }
}

}  // namespace test_meshes
