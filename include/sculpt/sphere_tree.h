// The BSP sphere tree of the vicinity phase: all pairs of intersecting spheres.
//
// The tree is rebuilt from scratch at each build (the spheres all move;
// PairSearch's margin lets one build serve several steps). Each
// node splits its spheres by an axis-aligned plane, cycling x, y, z with
// depth; a sphere that crosses the plane stays at that node ("spanning"), the
// others go to the child on their side. Because no sphere of the left subtree
// can touch one of the right subtree, the pairs of a node are: spanning with
// spanning, spanning with each subtree, and the pairs inside each subtree.
// Every pair is therefore found exactly once, at the highest node that holds
// one of its spheres.
//
// Memory: the tree copies the spheres into its own array, permuted so that
// every subtree is one contiguous range (a node's spanning spheres first, then
// its left subtree, then its right). Its buffers grow to the largest tree
// built so far and are reused: after the first build of a given size, build()
// and find_pairs() allocate nothing (the paper's node pool).
//
// Threading: build() must not run concurrently with anything else on the same
// tree. find_pairs() and the other const member functions keep no state in the
// tree (find_pairs works on its own stack: an 8 KB pair buffer, and a 64-bit
// mask and a few hundred bytes per tree level), so several threads may call
// them at the same time on one built tree, each appending to its own vector.
#pragma once

#include <sculpt/types.h>

#include <span>
#include <utility>
#include <vector>

namespace sculpt {

/// One intersecting pair, first < second (object indices).
using SpherePair = std::pair<Index, Index>;

/// How a node chooses its split plane.
enum class SplitRule : std::uint8_t {
  kHalf,    ///< the midpoint of the node's box of sphere centres
  kMedian,  ///< the median sphere centre (linear-time selection)
};

/// Tree parameters.
struct SphereTreeParams {
  SplitRule split = SplitRule::kHalf;  ///< split plane rule
  int leaf_size = 32;                  ///< at most this many spheres in a leaf, >= 1
  int max_depth = 64;                  ///< deeper nodes become leaves (degenerate input), 1..128
};

/// Two spheres intersect when the distance of their centres is strictly less
/// than the sum of their radii.
inline bool spheres_intersect(const Vec3& pa, double ra, const Vec3& pb, double rb) {
  const double s = ra + rb;
  return (pa - pb).squaredNorm() < s * s;
}

/// The BSP sphere tree.
class SphereTree {
 public:
  /// Rounding allowance of the plane and box tests, relative to the scene's
  /// coordinate scale: a sphere this close to a plane counts as spanning it.
  static constexpr double kRelativeSlack = 1e-12;

  explicit SphereTree(SphereTreeParams params = {}) : m_params(params) {}

  /// Parameters in use.
  const SphereTreeParams& params() const { return m_params; }
  /// Replaces the parameters (takes effect at the next build).
  void set_params(const SphereTreeParams& params) { m_params = params; }

  /// Rebuilds the tree over spheres i = 0..n-1 (centres in metres, radii >= 0);
  /// pairs report sphere i as first_id + i.
  void build(std::span<const Vec3> centers, std::span<const double> radii, Index first_id = 0);

  /// Rebuilds the tree over the spheres listed in `subset` (indices into
  /// centers and radii, which pairs then report).
  void build(std::span<const Vec3> centers, std::span<const double> radii,
             std::span<const Index> subset);

  /// Appends every intersecting pair (i < j) to `pairs`, each exactly once, in
  /// an order fixed by the input (not sorted).
  void find_pairs(std::vector<SpherePair>& pairs) const;

  /// The part of find_pairs() found at the nodes [first_node, last_node) (in
  /// build order): the pairs whose higher sphere is stored at one of them.
  /// The ranges of a partition of [0, node_count()) together find every pair
  /// once, so threads can share the search.
  void find_pairs(std::vector<SpherePair>& pairs, std::size_t first_node,
                  std::size_t last_node) const;

  /// Appends every intersecting pair of one sphere of this tree and one of
  /// `other` (two disjoint sets of spheres; ids as given to each build).
  void find_pairs_with(const SphereTree& other, std::vector<SpherePair>& pairs) const;
  /// The part of find_pairs_with() for this tree's spheres [first, last) in
  /// tree order (clamped to the tree; `first` a multiple of 64 keeps the
  /// groups of the whole search): the ranges of a partition of
  /// [0, sphere_count()) together find every pair once, so threads can
  /// share the search.
  void find_pairs_with(const SphereTree& other, std::vector<SpherePair>& pairs, std::size_t first,
                       std::size_t last) const;
  /// Number of spheres of the last build.
  std::size_t sphere_count() const { return m_count; }

  /// Cuts [0, node_count()) into `parts` consecutive node ranges of about
  /// equal estimated search work: bounds gets parts + 1 ascending entries.
  void split_work(std::size_t parts, std::vector<std::size_t>& bounds) const;

  /// Number of nodes of the last build.
  std::size_t node_count() const { return m_nodes.size(); }
  /// Depth of the last build (a lone leaf has depth 1).
  int depth() const { return m_depth; }

 private:
  struct Sphere {    // packed copy (32 B); the caller's index is in a parallel array
    double c[3];     // centre
    double r;        // radius
  };
  struct Node {
    // Box reached by the subtree's spheres: |c - mid| < half on every axis,
    // from the box of centres grown by the largest radius and the slack.
    double mid[3], half[3];
    double own_mid[3], own_half[3];  // the same box for the node's own spheres only
    double own_rmax;         // largest radius among the node's own spheres
    Index begin;             // first sphere of the subtree (in m_spheres)
    Index own_end;           // end of this node's own spheres (spanning, or a leaf's)
    Index end;               // end of the subtree
    Index left, right;       // children; kNoIndex when absent
    std::uint8_t sort_axis;  // own spheres sorted by centre along it (when sorted)
    bool sorted;             // own spheres sorted (only larger sets)
  };
  struct Bounds {            // box of the centres and largest radius of a range
    double lo[3], hi[3], rmax;
  };
  struct Search;             // the pair search (find_pairs), in the .cpp

  void prepare_buffers(std::size_t n);
  void build_from_work(const Vec3* centers, const double* radii, std::size_t n);
  Index build_node(int buf, Index lo, Index hi, Index fin, int depth, const Bounds& bounds);
  void finish_own(Node& node, int split_axis);

  SphereTreeParams m_params;
  // Buffers only grow (never shrink), so a rebuild of a size seen before
  // allocates nothing; m_count is the number of spheres of the last build.
  std::vector<Sphere> m_spheres;    // (n) spheres in tree order
  std::vector<Index> m_ids;         // (n) the caller's index of each sphere of m_spheres
  std::vector<Index> m_work[3];     // (n) index buffers of the partition: in, left, right
  std::vector<double> m_select;     // (n) scratch for the median selection
  std::vector<std::pair<double, Index>> m_keys;  // scratch for sorting own sets
  std::vector<Node> m_nodes;        // node pool
  std::size_t m_count = 0;
  Index m_first_id = 0;             // added to every reported index
  double m_slack = 0.0;             // rounding allowance of the plane and box tests
  const Vec3* m_in_centers = nullptr;  // the caller's arrays, during build() only
  const double* m_in_radii = nullptr;
  int m_depth = 0;
};

/// All intersecting pairs by comparing every sphere with every other: O(n^2).
/// The reference the tree is tested against. Appends to `pairs` in (i, j) order.
void brute_force_pairs(std::span<const Vec3> centers, std::span<const double> radii,
                       std::vector<SpherePair>& pairs);

}  // namespace sculpt
