// Turning a closed-ish triangle mesh into material: a cubic lattice of objects
// on the points inside the mesh, joined to their 26 neighbours as blocks are.
//
// "Inside" is decided by the generalized winding number (the solid angle the
// surface subtends, over 4 pi): 1 inside a closed surface, 0 outside, and a
// smooth value in between near holes, so slightly open, self-intersecting or
// multi-part meshes still give a sensible inside. A bounding-volume tree with
// a dipole (area-weighted normal) approximation for distant nodes makes one
// evaluation cost O(log n) triangles far from the surface.
#pragma once

#include <sculpt/lattice.h>
#include <sculpt/mesh.h>
#include <sculpt/world.h>
#include <sculpt/worker_pool.h>

#include <functional>
#include <vector>

namespace sculpt {

/// The generalized winding number of a triangle mesh, accelerated by a tree.
class WindingNumber {
 public:
  /// Builds the tree over `mesh` (copied; the mesh may go away).
  explicit WindingNumber(const TriangleMesh& mesh);
  /// Winding number at p: about 1 inside, 0 outside. `beta` >= 1: a node is
  /// approximated when p is further than beta times its radius (larger: more exact).
  double at(const Vec3& p, double beta = 3.0) const;
  /// Exact value summed over every triangle (the reference for tests).
  double exact(const Vec3& p) const;

 private:
  struct Node {
    Box box;
    Vec3 center = Vec3::Zero();       // area-weighted centroid
    Vec3 normal_area = Vec3::Zero();  // sum of area * unit normal
    double radius = 0.0; // from center to the farthest corner of box
    Index first = 0, count = 0; // triangle range (leaves), or children at first, first + 1
    bool leaf = false;
  };
  Index build(Index first, Index count, int depth);
  double triangle(Index t, const Vec3& p) const;

  std::vector<Vec3> m_a, m_b, m_c;  // triangle corners, in tree order
  std::vector<Node> m_nodes;
};

/// Called with the fraction done (0..1) while a fill runs.
using ProgressFn = std::function<void(double fraction)>;

/// Options of fill_mesh.
struct MeshFillOptions {
  double spacing = 0.0;          ///< lattice spacing, m; 0: chosen from target_objects
  long long target_objects = 4000;  ///< wanted object count when spacing is 0, >= 1
  double radius_factor = 0.55;   ///< object radius = radius_factor * spacing
  Index material = 0;            ///< index into World::materials
  Vec3 velocity = Vec3::Zero();  ///< initial velocity, m/s
  std::vector<Box> fixed_boxes;  ///< world-space boxes: objects inside are fixed
  Index group = kNoGroup;        ///< rigid group of every object
  long long max_objects = 5'000'000;  ///< refuse fills larger than this (MeshError)
  /// Workers that evaluate the winding number, borrowed (the run's pool of
  /// --threads, shared with its stepper or not); null: the calling thread
  /// alone. The fill is the same whatever the pool's size.
  WorkerPool* pool = nullptr;
  bool thin_features = true;     ///< parts thinner than the spacing (down to half of it) get material too
  ProgressFn progress;           ///< may be empty
};

/// Where a fill put its objects: the lattice and the object at each point.
struct MeshFill {
  Index first = 0;          ///< first object added
  Index count = 0;          ///< objects added
  double spacing = 0.0;     ///< m
  Vec3 origin = Vec3::Zero();  ///< position of lattice point (0, 0, 0), m
  std::array<int, 3> dims{0, 0, 0};  ///< lattice points along x, y, z
  std::vector<Index> object;  ///< (dims product) object at each point, x fastest, or kNoIndex
  /// The object at lattice point (x, y, z), kNoIndex outside the lattice or the material.
  Index at(int x, int y, int z) const {
    if (x < 0 || y < 0 || z < 0 || x >= dims[0] || y >= dims[1] || z >= dims[2]) return kNoIndex;
    return object[(static_cast<std::size_t>(z) * dims[1] + y) * dims[0] + x];
  }
};

/// Fills the inside of `mesh` (already placed, metres) with objects of
/// options.material and connects lattice neighbours (rest = lattice
/// distance). Throws MeshError for a mesh with no volume or an impossible size.
MeshFill fill_mesh(World& world, const TriangleMesh& mesh, const MeshFillOptions& options);

}  // namespace sculpt
