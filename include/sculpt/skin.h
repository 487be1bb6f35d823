// The skin: a smooth closed surface around the material, built from the
// objects' spheres as they are now, one closed piece per piece of material.
//
// Why this way: the material is a union of overlapping spheres, which looks
// studded. Each piece (a connected component over the bonds and the sticky
// contacts: a crack splits it, material that stuck together is one, a touch
// that cannot pull does not join two pieces) is turned into a narrow-band level set of its spheres and
// meshed, and the mesh is smoothed so the spheres blend into one surface
// (after a closing that bridges gaps between spheres). The level set is
// computed on dense blocks of voxels and meshed by OpenVDB (VolumeToMesh);
// src/skin/skin.cpp is the only code that sees it. Rigid groups (the wall,
// the manipulators) get no skin: they are drawn as boxes.
#pragma once

#include <sculpt/mesh.h>
#include <sculpt/world.h>

#include <vector>

namespace sculpt {

/// How a skin is built.
struct SkinOptions {
  double voxel = 0.7;     ///< voxel size as a fraction of the median object radius, [0.05, 1]
  double blend = 0.8;     ///< closing distance as a fraction of the median object radius (0: none), >= 0
  int smooth = 10;        ///< Taubin smoothing iterations of the mesh (0: none), >= 0
  int threads = 1;        ///< threads OpenVDB's mesher may use, >= 1 (the skin does not depend on it)
};

/// A skin: closed triangle meshes, one piece after another.
struct Skin {
  TriangleMesh mesh;                  ///< every piece's vertices and triangles, counter-clockwise outside, m
  std::vector<Index> piece_triangles; ///< (pieces + 1) offsets of each piece's first triangle
  std::vector<Index> piece_material;  ///< (pieces) material of each piece (its first object's)
  double voxel = 0.0;                 ///< voxel size used, m
  /// Number of pieces.
  Index pieces() const { return piece_triangles.empty() ? 0 : static_cast<Index>(piece_triangles.size() - 1); }
};

/// Builds the skin of every object of `world` outside a rigid group (only
/// read). An empty skin when there is no such object.
Skin build_skin(const World& world, const SkinOptions& options = {});

/// The connected components over the bonds (lattice and explicit
/// connections) and the contacts that stick (tolerance > 0) of the objects
/// outside rigid groups: component[i] is the
/// component of object i (numbered in order of their smallest object), or
/// kNoIndex for objects in a rigid group. Returns the number of components.
Index skin_components(const World& world, std::vector<Index>& component);

}  // namespace sculpt
