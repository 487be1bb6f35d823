// How many substeps the implicit step needs: a bound on the RELATIVE motion
// of whatever could meet within the step (docs/model.md, "Step length,
// substeps and tunnelling").
//
// A substep exists so that a pair that is not joined is seen overlapping at
// some vicinity phase (and gets its connection) with bounded overlap, and so
// that nothing passes through a layer between two vicinity phases. That is a
// matter of how fast two objects can approach, not of how fast each moves:
// a piece that flies and spins as one body needs no substeps among its own
// objects, and two pieces far apart need none between them.
//
// The objects are grouped into clusters: the aggregates of the implicit
// solve's coarse level (world.coarse, small groups of joined objects) where it
// covers them, else runs of consecutive, nearby objects of one kind. Each
// cluster gets a bounding sphere, the rigid motion that fits its velocities
// best (velocity V of its centre c, angular velocity w) and the largest
// deviation of its objects from that motion. For two objects a, b of
// clusters i, j,
//   v_a - v_b = w_i x (p_a - p_b) + u,
//   |u| <= dev_i + dev_j + |V_i + w_i x (c_j - c_i) - V_j| + |w_i - w_j| rho_j
// (rho_j: the largest distance of j's centres from c_j), and the first term
// never shortens p_a - p_b, so their distance falls by at most |u| per unit
// time (also within a substep, positions moving linearly). Two clusters of
// one rigid motion approach at 0 however fast they fly or turn. Cluster
// pairs come from a sphere tree over the clusters' spheres inflated by each
// one's largest speed times the step; a pair counts only if its gap can
// close within the step at that bound. Then a substep of length h must keep
// every counted bound times h within max_travel of the two clusters' smallest
// radii (the relative travel the old per-object rule allowed a pair), and,
// within a cluster, 2 dev h within max_travel of twice its smallest radius.
// The floor (objects that can reach it within the step, by their downward
// speed) and the solids' boxes (objects whose swept sphere can reach a box,
// by their speed relative to it) are bounded per object, by the object's own
// radius, as before. And a movable cluster turns by at most 0.1 rad a
// substep: not for contacts, but because the implicit step keeps a turning
// piece's spin only while its turn per substep is small.
//
// While a tool is at work (material can reach a solid's box within the step,
// or a moving immovable cluster can meet material) the count is the
// per-object rule's, as before: clay squeezed between tools flows and tears
// as the step length there has it (the cut demo's outcome depends on it).
//
// The per-object rule this replaces (no object travels more than max_travel
// of its own radius in a substep) bounds every relative travel as well, so
// the count is never more than it asks: where the clusters' bound is the
// looser one (material squeezed between tools, its aggregates far from
// rigid), the step takes what that rule takes.
//
// The velocities are those at the start of the step, as the per-object rule
// used. Everything is deterministic: each cluster is fitted by one worker in
// object order, pairs come in the tree's fixed order, and only maxima are
// reduced. Buffers are sized when the object count changes and then reused.
#pragma once

#include <sculpt/sphere_tree.h>
#include <sculpt/types.h>
#include <sculpt/world.h>

#include <cstdint>
#include <vector>

namespace sculpt {

struct Solid;
class WorkerPool;

/// What substep_rate found, for tests and reports.
struct SubstepBoundStats {
  Index clusters = 0;      ///< clusters fitted
  Index candidates = 0;    ///< cluster pairs from the broad phase
  Index counted = 0;       ///< of those, pairs that can meet within the step
  double pair_rate = 0.0;  ///< largest relative travel rate of cluster pairs, allowed lengths a second
  double self_rate = 0.0;  ///< largest within a cluster
  double object_rate = 0.0;  ///< largest of one object towards the floor or a solid's box, or of a cluster's turn
  double absolute_rate = 0.0;  ///< the per-object rule's: largest speed over radius
  bool tool = false;         ///< a tool is at work (material can reach a solid, or a moving immovable cluster): the per-object rule counts
};

class SubstepBound {
 public:
  /// The largest relative travel rate over the step of length dt, in
  /// "allowed lengths" a second: a substep of length h keeps every relative
  /// travel within max_travel of its allowed length when rate * h <=
  /// max_travel. `solids` are the world's solid boxes (find_solids).
  double rate(const World& world, double dt, const std::vector<Solid>& solids, WorkerPool& pool);

  /// What the last rate() call found.
  const SubstepBoundStats& stats() const { return m_stats; }

 private:
  struct Cluster {
    Vec3 centre = Vec3::Zero();    // mean of the centres, m
    Vec3 velocity = Vec3::Zero();  // V: the fitted velocity at the centre, m/s
    Vec3 spin = Vec3::Zero();      // w: the fitted angular velocity, rad/s
    double deviation = 0.0;        // largest |v - (V + w x (p - c))|, m/s
    double reach = 0.0;            // rho: largest |p - c|, m
    double bound_radius = 0.0;     // largest |p - c| + r, m
    double min_radius = 0.0;       // smallest r, m
    double speed = 0.0;            // largest object speed bound |V| + |w| rho + dev, m/s
    bool immovable = false;        // all its objects are immovable
    bool tool = false;             // one of its objects can reach a solid's box within the step
    double object_rate = 0.0;      // largest of its objects towards the floor or a solid; its turn
    double self_rate = 0.0;        // within the cluster: dev / min_radius
  };

  void reserve(const World& world);
  void make_clusters(const World& world);
  void fit(const World& world, double dt, const std::vector<Solid>& solids, Index k);

  std::vector<std::int32_t> m_cluster_of;  // (objects) cluster index
  std::vector<Index> m_offset;             // (clusters + 1) CSR into m_members
  std::vector<Index> m_members;            // (objects) by cluster, ascending
  std::vector<Index> m_cursor;             // (clusters) scratch of the counting sort
  std::vector<Cluster> m_clusters;         // (clusters)
  std::vector<Vec3> m_tree_centre;         // (clusters) inflated spheres of the broad phase
  std::vector<double> m_tree_radius;
  std::vector<double> m_chunk_rate;        // (chunks) largest rate of a chunk of clusters or pairs
  std::vector<double> m_chunk_object;      // (cluster chunks) largest object rate
  std::vector<double> m_chunk_absolute;    // (object chunks) largest |v| / r
  std::vector<Index> m_chunk_count;        // (cluster chunks) clusters at a tool; (pair chunks) pairs counted
  std::vector<std::uint8_t> m_chunk_tool;  // (pair chunks) 1: a moving immovable cluster is near material
  SphereTree m_tree;
  std::vector<SpherePair> m_pairs;
  SubstepBoundStats m_stats;
  Index m_objects_seen = kNoIndex;         // object count reserve() made room for
};

}  // namespace sculpt
