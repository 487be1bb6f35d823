// A surface mesh that follows the material: every vertex is bound to the
// objects around it at rest, and its deformed position is the same weighted
// sum of their current positions.
//
// A vertex inside a lattice cell whose 8 corners all exist gets trilinear
// weights. Otherwise it is bound to its nearest object o and the nearest
// neighbours of o along x, y and z (barycentric weights of that corner
// tetrahedron, exact for any affine motion), or to o alone with an offset.
// Fracture: each vertex belongs to the side of its nearest object (its
// primary); a bound object whose connection to the primary has broken is
// dropped and the other weights renormalized, so a crack splits the surface.
#pragma once

#include <sculpt/mesh.h>
#include <sculpt/mesh_fill.h>
#include <sculpt/world.h>

#include <array>
#include <vector>

namespace sculpt {

/// The objects one vertex follows.
struct VertexBinding {
  std::array<Index, 8> object;  ///< bound objects; unused slots kNoIndex
  std::array<float, 8> weight;  ///< weights of those objects, summing to 1
  Index primary = kNoIndex;     ///< the nearest object: the side the vertex belongs to
  Eigen::Vector3f offset = Eigen::Vector3f::Zero();  ///< added to the weighted sum, m
};

/// A mesh bound to objects of a world.
struct Surface {
  TriangleMesh rest;                     ///< the placed mesh at rest, m
  std::vector<VertexBinding> binding;    ///< one per rest.positions entry
  Eigen::Vector3f color{0.8f, 0.8f, 0.8f};  ///< display colour, linear RGB
  double spacing = 0.0;                  ///< spacing of the lattice it is bound to, m
};

/// Binds every vertex of `mesh` (placed, m) to the objects `fill` made.
Surface bind_surface(const World& world, const TriangleMesh& mesh, const MeshFill& fill);

/// Computes deformed positions from the objects' current positions, and
/// per-vertex unit normals (area-weighted over the deformed triangles).
class SurfaceDeformer {
 public:
  /// Updates positions() and normals() for `surface` bound to `world`.
  void update(const World& world, const Surface& surface);
  /// Deformed vertex positions, m.
  const std::vector<Vec3>& positions() const { return m_positions; }
  /// Unit vertex normals of the deformed surface.
  const std::vector<Vec3>& normals() const { return m_normals; }

 private:
  bool connected(Index i, Index j) const;
  std::vector<Index> m_offset;     // (objects + 1) CSR of sorted neighbours
  std::vector<Index> m_neighbour;  // (2 connections)
  std::vector<Index> m_cursor;     // (objects)
  std::vector<Vec3> m_positions;
  std::vector<Vec3> m_normals;
};

/// The deformed surface of `surface` as a mesh (positions and triangles).
TriangleMesh deformed_mesh(const World& world, const Surface& surface);

}  // namespace sculpt
