// The step: vicinity, connection forces, integration (docs/architecture.md).
//
// The Stepper owns every scratch buffer of the step (the sphere tree, the pair
// list, per-connection forces, the object-to-connection adjacency). Buffers
// grow while the world warms up and are reused afterwards, so a step on a
// warmed-up world allocates nothing.
#pragma once

#include <sculpt/pair_search.h>
#include <sculpt/sphere_tree.h>
#include <sculpt/world.h>
#include <sculpt/worker_pool.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace sculpt {

/// Wall-clock seconds spent in each phase, summed over the steps taken.
struct StepProfile {
  double vicinity = 0.0;   ///< tree rebuild, pair search, create and remove connections
  double forces = 0.0;     ///< connection forces and their gathering per object
  double integrate = 0.0;  ///< velocity and position update
  double total = 0.0;      ///< the whole step
};

/// Counters over the steps taken.
struct StepCounters {
  std::uint64_t steps = 0;
  std::uint64_t created = 0;  ///< contact connections created
  std::uint64_t broken = 0;   ///< connections broken (tension over tolerance)
  std::uint64_t pairs = 0;    ///< intersecting pairs found by the last vicinity phase
};

/// Outcome of a step.
enum class StepStatus : std::uint8_t {
  kOk,
  kDiverged,  ///< a new position or velocity was not finite; those objects kept their old state
};

/// Steps a World.
class Stepper {
 public:
  /// thread_count >= 1 workers share the phases; `schedule` shares the pair
  /// search (the result does not depend on either).
  explicit Stepper(int thread_count = 1, PairSchedule schedule = PairSchedule::kPartitioned);
  ~Stepper();

  /// Advances `world` by one step of time_step() seconds.
  StepStatus step(World& world);
  /// The step length in use, s: settings.dt, or the auto step computed at the
  /// first step after construction or reset().
  double time_step(const World& world);
  /// The step length of the last step taken, s (0 before the first step).
  double last_time_step() const { return m_last_dt; }
  /// Forgets what was derived from the world (auto dt, adjacency); call after
  /// replacing the world or changing its objects or settings outside step().
  void reset();
  /// Index of the object that diverged in the last failed step.
  Index diverged_object() const { return m_diverged_object; }

  /// Wall-clock time per phase so far.
  const StepProfile& profile() const { return m_profile; }
  /// Counters so far.
  const StepCounters& counters() const { return m_counters; }
  /// Threads in use.
  int thread_count() const { return m_pool.thread_count(); }
  /// Contact force on each object summed over the last step's contacts, N.
  const std::vector<Vec3>& contact_forces() const { return m_contact_force; }

 private:
  void prepare(World& world);
  void vicinity_phase(World& world);
  void force_phase(const World& world);
  bool integrate_phase(World& world, double dt);
  void remove_broken(World& world);
  void rebuild_adjacency(const World& world);
  bool connected(Index i, Index j) const;

  WorkerPool m_pool;
  PairSearch m_search;                     // the pairs of the vicinity phase, per worker
  PairSchedule m_schedule;
  std::vector<std::vector<SpherePair>> m_part_new;  // (workers) new contacts of each pair list
  std::vector<SpherePair> m_new_contacts;  // (new contacts) sorted
  std::vector<Vec3> m_conn_force;          // (connections) force on a[c]; written by forces
  std::vector<std::uint8_t> m_keep;        // (connections) 0: broken this step
  std::vector<Index> m_adj_offset;         // (objects + 1) CSR offsets into m_adj
  std::vector<std::vector<Index>> m_part_count;  // (workers) x (objects) counts, then cursors, of a rebuild
  std::vector<Index> m_adj;                // (2 connections) incident connection ids, ascending
  std::vector<Index> m_adj_other;          // (2 connections) the other object of m_adj
  std::vector<Vec3> m_force;               // (objects) total force; written by forces
  std::vector<Vec3> m_contact_force;       // (objects) contact part of m_force
  std::vector<Index> m_part_diverged;      // (threads) first diverged object per part
  std::vector<std::uint32_t> m_part_broken;  // (threads) connections broken per part
  bool m_adjacency_valid = false;
  Index m_objects_seen = kNoIndex;         // object count the buffers were sized for
  Index m_connections_seen = kNoIndex;     // connection count left by the last step
  double m_dt = 0.0;                       // step length; 0 until computed
  double m_last_dt = 0.0;                  // step length of the last step
  Index m_diverged_object = kNoIndex;
  StepProfile m_profile;
  StepCounters m_counters;
};

}  // namespace sculpt
