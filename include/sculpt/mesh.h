// Triangle meshes as the core sees them: positions and index triples, with no
// file format attached (src/io/mesh_import.cpp makes them from files).
#pragma once

#include <sculpt/errors.h>
#include <sculpt/types.h>

#include <Eigen/Geometry>

#include <array>
#include <vector>

namespace sculpt {

/// A triangle mesh: counter-clockwise triangles seen from outside.
struct TriangleMesh {
  std::vector<Vec3> positions;                  ///< m (or the file's units before placement)
  std::vector<std::array<Index, 3>> triangles;  ///< indices into positions
};

/// Merges vertices closer than `tolerance` (m; 0: exact equality) and drops
/// triangles that become degenerate (two equal corners); keeps the order of first use.
TriangleMesh weld_by_position(const TriangleMesh& mesh, double tolerance);

/// Winds every triangle of each edge-connected part of `mesh` like its
/// neighbours (across edges shared by exactly two triangles), then turns each
/// part whose signed volume is negative inside out, so inward-wound and
/// mixed-winding meshes become counter-clockwise seen from outside. Returns
/// the number of triangles turned.
std::size_t orient_outward(TriangleMesh& mesh);

/// Axis-aligned bounds of the mesh's vertices (a zero box when it has none).
Box mesh_bounds(const TriangleMesh& mesh);

/// Signed volume enclosed by the triangles (divergence theorem), m^3; an
/// approximation for meshes that are not closed.
double mesh_volume(const TriangleMesh& mesh);

/// Total area of the triangles, m^2.
double mesh_area(const TriangleMesh& mesh);

/// Unit vertex normals of `positions` and `triangles`: the area-weighted sum
/// of the triangles' normals at each vertex (+z for a vertex no triangle uses).
void vertex_normals(const std::vector<Vec3>& positions, const std::vector<std::array<Index, 3>>& triangles,
                    std::vector<Vec3>& normals);

/// How to scale and place a mesh before it is filled.
struct MeshPlacement {
  double scale = 0.0;         ///< factor applied to the file's coordinates; 0: use size or 1
  double size = 0.0;          ///< largest extent after scaling, m; 0: use scale
  Vec3 center = Vec3::Zero(); ///< where the centre of the mesh's bounds goes, m
};

/// Scales the mesh about the centre of its bounds and moves that centre to
/// placement.center. Returns the scale factor used.
double place_mesh(TriangleMesh& mesh, const MeshPlacement& placement);

}  // namespace sculpt
