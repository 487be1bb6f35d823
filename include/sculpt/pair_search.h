// All intersecting pairs of a set of spheres, the work shared by a worker pool.
//
// Two schedules:
//  - balanced: the spheres are split by one plane, as the root of
//    a tree would split them, into a left, a right and a spanning set; their
//    three trees are built in parallel, and the search (each tree's own
//    pairs, cut into node ranges of about equal estimated work, and the
//    spanning set against the two sides) is taken by the workers a piece at
//    a time. Left and right spheres never touch, so every pair is found once.
//  - partitioned (the paper's; default): the spheres are cut into p index ranges
//    S_1..S_p with one tree T_i each, built in parallel; task i finds the
//    pairs inside T_i and those of S_i against T_{i+1}..T_p. Task 1 searches
//    p trees and task p one, so the work is uneven. It is the faster one for
//    a simulation, whose objects come in blocks: an index range is then a
//    compact piece of space, the cross searches are short, and each worker
//    searches the objects whose forces it computes (docs/benchmarks.md). For
//    spheres in spatially random order the balanced schedule is faster.
// Either way every pair is found once, in some worker's list. Which worker
// holds which pair depends on scheduling; the set of pairs does not.
//
// A margin (settings.margin > 0) lets one tree serve several finds: the trees
// are built over the spheres grown by the margin s, and the pairs they find
// are kept as candidates. While no sphere has moved more than s / 2 from
// where it was at that build (and no radius changed), a pair that was not a
// candidate is still at least s apart, so the intersecting pairs are exactly
// the candidates that pass the same exact test as the tree's: the same set
// as a rebuild would find, in the same find.
#pragma once

#include <sculpt/sphere_tree.h>
#include <sculpt/worker_pool.h>

#include <span>
#include <vector>

namespace sculpt {

/// How the pair search is shared among workers (docs/benchmarks.md compares them).
enum class PairSchedule : std::uint8_t {
  kBalanced,     ///< one split tree, node ranges of equal estimated work; any input order
  kPartitioned,  ///< the paper's: one tree per index range, S_i against T_i..T_p (default)
};

/// Settings of a PairSearch.
struct PairSearchSettings {
  SphereTreeParams tree;                         ///< split rule, leaf size
  bool brute = false;                            ///< O(n^2) reference instead of trees
  PairSchedule schedule = PairSchedule::kPartitioned;
  std::size_t split_minimum = 2048;  ///< balanced: fewer spheres use one tree on one thread
  double margin = 0.0;  ///< candidate margin, a fraction of the largest radius, >= 0 (0: rebuild every find)
};

/// Receives the pairs of a find() piece by piece, on the pool thread that
/// found them, while they are still in its cache: a user that filters the
/// pairs (the stepper's new contacts) saves a pass and a hand-off to the pool.
/// Each call names a slot in [0, worker_count()) and replaces what an earlier
/// call of the same find() gave that slot (a find may call a slot again when
/// its candidates no longer hold); calls for different slots may run at the
/// same time. At the end of find() the slots together hold every pair once.
class PairSink {
 public:
  virtual void take(int slot, std::span<const SpherePair> pairs) = 0;

 protected:
  ~PairSink() = default;
};

class PairSearch {
 public:
  /// Uses `pool` (which must outlive the search) for every find().
  explicit PairSearch(WorkerPool& pool);

  /// Settings of the next find().
  void set_settings(const PairSearchSettings& settings) { m_settings = settings; }
  const PairSearchSettings& settings() const { return m_settings; }

  /// Finds every intersecting pair of spheres (i < j). Allocates nothing once
  /// its buffers have grown to the largest search so far.
  void find(std::span<const Vec3> centers, std::span<const double> radii);
  /// The same, handing the pairs to `sink` as well (see PairSink).
  void find(std::span<const Vec3> centers, std::span<const double> radii, PairSink* sink);

  /// Workers whose lists together hold the pairs of the last find().
  int worker_count() const { return static_cast<int>(m_worker_pairs.size()); }
  /// The pairs that worker w found (any order).
  const std::vector<SpherePair>& worker_pairs(int w) const { return m_worker_pairs[w]; }
  /// Number of pairs found by the last find().
  std::size_t pair_count() const;
  /// Whether the last find() rebuilt the trees (always, without a margin).
  bool rebuilt() const { return m_rebuilt; }
  /// Every pair of the last find(), sorted (allocates; for listing).
  std::vector<SpherePair> sorted_pairs() const;

 private:
  void find_balanced(std::span<const Vec3> centers, std::span<const double> radii);
  void find_partitioned(std::span<const Vec3> centers, std::span<const double> radii);
  void find_trees(std::span<const Vec3> centers, std::span<const double> radii);
  bool test_candidates(std::span<const Vec3> centers, std::span<const double> radii, bool check, PairSink* sink);
  void build_candidates(std::span<const Vec3> centers, std::span<const double> radii);

  WorkerPool& m_pool;
  PairSearchSettings m_settings;
  SphereTree m_tree;                                 // one thread, or few spheres
  SphereTree m_side[3];                              // balanced: left, right, spanning
  std::vector<Index> m_side_ids[3];                  // (n) members of each side
  std::vector<double> m_coords;                      // (n) median selection scratch
  std::vector<SphereTree> m_trees;                   // (workers) partitioned schedule
  std::vector<std::vector<SpherePair>> m_worker_pairs;  // (workers) found pairs
  std::vector<std::size_t> m_bounds[2];              // node ranges of the two sides' searches
  // The margin: candidates of the last build and the spheres they were found for.
  std::vector<SpherePair> m_candidates;              // (candidates) pairs of the grown spheres
  std::vector<Vec3> m_built_centers;                 // (n) centres at the last build
  std::vector<double> m_built_radii;                 // (n) radii at the last build
  std::vector<double> m_grown_radii;                 // (n) radii + margin, for the build
  std::vector<std::uint8_t> m_part_holds;            // (workers) no sphere of the part moved too far or grew
  double m_margin = 0.0;                             // margin of the last build, m; 0: none
  bool m_rebuilt = true;
};

}  // namespace sculpt
