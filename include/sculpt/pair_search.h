// All intersecting pairs of a set of spheres, the work shared by a worker pool.
//
// Two schedules:
//  - balanced (default): one sphere tree, built on the calling thread; the
//    search is cut into node ranges of about equal estimated work, taken by
//    the workers a range at a time.
//  - partitioned (the paper's): the spheres are cut into p index ranges
//    S_1..S_p with one tree T_i each, built in parallel; task i finds the
//    pairs inside T_i and those of S_i against T_{i+1}..T_p. Task 1 searches
//    p trees and task p one, so the work is uneven.
// Either way every pair is found once, in some worker's list. Which worker
// holds which pair depends on scheduling; the set of pairs does not.
#pragma once

#include <sculpt/sphere_tree.h>
#include <sculpt/worker_pool.h>

#include <span>
#include <vector>

namespace sculpt {

/// How the pair search is shared among workers.
enum class PairSchedule : std::uint8_t {
  kBalanced,     ///< one tree, node ranges of equal estimated work
  kPartitioned,  ///< the paper's: one tree per index range, S_i against T_i..T_p
};

/// Settings of a PairSearch.
struct PairSearchSettings {
  SphereTreeParams tree;                         ///< split rule, leaf size
  bool brute = false;                            ///< O(n^2) reference instead of trees
  PairSchedule schedule = PairSchedule::kBalanced;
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

  /// Workers whose lists together hold the pairs of the last find().
  int worker_count() const { return static_cast<int>(m_worker_pairs.size()); }
  /// The pairs that worker w found (any order).
  const std::vector<SpherePair>& worker_pairs(int w) const { return m_worker_pairs[w]; }
  /// Number of pairs found by the last find().
  std::size_t pair_count() const;
  /// Every pair of the last find(), sorted (allocates; for listing).
  std::vector<SpherePair> sorted_pairs() const;

 private:
  void find_balanced(std::span<const Vec3> centers, std::span<const double> radii);
  void find_partitioned(std::span<const Vec3> centers, std::span<const double> radii);

  WorkerPool& m_pool;
  PairSearchSettings m_settings;
  SphereTree m_tree;                                 // balanced schedule
  std::vector<SphereTree> m_trees;                   // (workers) partitioned schedule
  std::vector<std::vector<SpherePair>> m_worker_pairs;  // (workers) found pairs
  std::vector<std::size_t> m_bounds;                 // node ranges of the balanced search
};

}  // namespace sculpt
