// The step: vicinity, connection forces, integration (docs/architecture.md).
//
// The Stepper owns every scratch buffer of the step (the sphere tree, the pair
// list, per-connection forces, the object-to-connection adjacency). Buffers
// grow while the world warms up and are reused afterwards, so a step on a
// warmed-up world allocates nothing.
#pragma once

#include <sculpt/block_cg.h>

#include <sculpt/pair_search.h>
#include <sculpt/solids.h>
#include <sculpt/sphere_tree.h>
#include <sculpt/substep_bound.h>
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
  double forces = 0.0;     ///< connection forces and their gathering per object (implicit: and the system's blocks)
  double solve = 0.0;      ///< implicit: the conjugate-gradient solve
  double integrate = 0.0;  ///< velocity and position update, removal of broken connections
  double total = 0.0;      ///< the whole step
};

/// Counters over the steps taken.
struct StepCounters {
  std::uint64_t steps = 0;
  std::uint64_t created = 0;  ///< contact connections created
  std::uint64_t broken = 0;   ///< connections broken (tension over tolerance)
  std::uint64_t pairs = 0;    ///< intersecting pairs found by the last vicinity phase
  std::uint64_t substeps = 0;       ///< substeps taken (implicit: >= steps; explicit: = steps)
  std::uint64_t cg_iterations = 0;  ///< implicit: CG iterations over all substeps
  std::uint64_t unconverged = 0;    ///< implicit: substeps whose CG stopped at the iteration cap
  std::uint64_t coarse_builds = 0;  ///< implicit: substeps that rebuilt the solve's coarse level
  std::uint64_t flowed = 0;         ///< connection updates by plastic flow
  std::uint64_t tree_builds = 0;    ///< vicinity phases that rebuilt the trees (the rest reused the margin's candidates)
  std::uint64_t adjacency_builds = 0;  ///< adjacency lists laid out from scratch (the rest of the changes edited them in place)
};

/// The summary lines of a run's stepping, as `run` and sessions print them:
/// each phase's milliseconds a step, and on the implicit step the substeps,
/// CG iterations a substep, capped substeps and coarse-level builds. Empty
/// before the first step.
std::string step_report(const StepProfile& profile, const StepCounters& counters, bool implicit);

/// Outcome of a step.
enum class StepStatus : std::uint8_t {
  kOk,
  kDiverged,  ///< a new position or velocity was not finite, or the energy grew without bound
};

/// Steps a World.
class Stepper {
 public:
  /// thread_count >= 1 workers share the phases; `schedule` shares the pair
  /// search (the result does not depend on either).
  explicit Stepper(int thread_count = 1, PairSchedule schedule = PairSchedule::kPartitioned);
  /// The same on a pool the caller owns and may share (a mesh fill, another
  /// stepper taking turns): it must outlive the stepper, and only one of its
  /// users may run work on it at a time.
  explicit Stepper(WorkerPool& pool, PairSchedule schedule = PairSchedule::kPartitioned);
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
  /// Index of the object that diverged in the last failed step: the first that
  /// became non-finite, or the one that jumped farthest (kNoIndex when the
  /// energy grew without bound).
  Index diverged_object() const { return m_diverged_object; }
  /// Why the last failed step failed, for messages ("" after a good step).
  const std::string& diverged_reason() const { return m_diverged_reason; }
  /// The last substep's CG solve (implicit only).
  const SolveStats& last_solve() const { return m_last_solve; }

  /// Wall-clock time per phase so far.
  const StepProfile& profile() const { return m_profile; }
  /// Counters so far.
  const StepCounters& counters() const { return m_counters; }
  /// Threads in use.
  int thread_count() const { return m_pool.thread_count(); }
  /// The pool the phases run on (its own, or the one it was given).
  WorkerPool& pool() { return m_pool; }
  const WorkerPool& pool() const { return m_pool; }  ///< the same, to look at
  /// Contact force on each object summed over the last step's contacts, N.
  const std::vector<Vec3>& contact_forces() const { return m_contact_force; }
  /// The force the material pushed solid `group` (solids.h) with over the
  /// last substep through the solid's box, N (zero for a group that is not a
  /// solid). A tool feels this plus its spheres' contact_forces().
  Vec3 solid_force(Index group) const;
  /// Whether the adjacency as edited in place since its last layout is what
  /// a layout from scratch of `world`'s connections would give: every
  /// object's entries, in the same order, and the joined masks (true before
  /// the first step). For tests; allocates.
  bool adjacency_matches(const World& world) const;

 private:
  friend class NewContactFilter;  // the vicinity phase's PairSink (stepper.cpp)
  void size_per_worker();
  void prepare(World& world);
  // Per-connection buffers and chunk sums sized for the connections' capacity.
  void reserve_connection_buffers(World& world);
  bool substep(World& world, double& h, bool implicit);
  int substep_count(const World& world, double dt);
  void vicinity_phase(World& world);
  void force_phase(World& world, double h);
  void implicit_force_phase(World& world, double h);
  void implicit_contact_forces(const World& world, double h);
  void keep_free_spin(World& world, double h);
  void solid_reactions(const World& world, double h, bool implicit);
  bool integrate_phase(World& world, double h, bool implicit);
  bool energy_runs_away(double energy);
  void lower_step_for_new_contacts(const World& world);
  double object_step_bound(const World& world, Index i) const;
  void remove_broken(World& world);
  void rebuild_adjacency(const World& world);
  bool add_to_adjacency(Index c, Index a, Index b, bool contact);
  void remove_from_adjacency();
  void update_joined_near(Index i);
  bool connected(Index i, Index j) const;
  bool joined(Index i, Index j) const;

  std::unique_ptr<WorkerPool> m_own_pool;  // null when the pool was handed in
  WorkerPool& m_pool;
  PairSearch m_search;                     // the pairs of the vicinity phase, per worker
  PairSchedule m_schedule;
  std::vector<std::vector<SpherePair>> m_part_new;  // (workers) new contacts of each pair list
  std::vector<SpherePair> m_new_contacts;  // (new contacts) sorted
  std::vector<Vec3> m_conn_force;          // (connections) force on a[c]; written by forces
  std::vector<std::uint8_t> m_keep;        // (connections) 0: broken this step
  // The adjacency: object i's incident connections are m_adj[m_adj_offset[i]
  // .. m_adj_end[i]), in ascending connection order; its slots run to
  // m_adj_offset[i + 1], so that new contacts and broken bonds edit two
  // lists instead of laying them all out again (rebuild_adjacency).
  std::vector<Index> m_adj_offset;         // (objects + 1) first slot of each object's list
  std::vector<Index> m_adj_end;            // (objects) end of its entries (<= the next offset)
  std::vector<std::vector<Index>> m_part_count;  // (workers) x (objects) counts, then cursors, of a rebuild
  std::vector<Index> m_adj;                // (2 connections + slack) incident connection ids, ascending
  std::vector<Index> m_adj_other;          // (2 connections + slack) the other object of m_adj
  std::vector<Index> m_removed;            // (connections broken) their indices before compaction, ascending
  std::vector<Index> m_removed_ends;       // (2 connections broken) their objects
  std::vector<std::uint64_t> m_joined_near;  // (objects) bit k of i: joined to object i + 1 + k
  std::vector<Vec3> m_force;               // (objects) total force; written by forces
  std::vector<Vec3> m_contact_force;       // (objects) contact part of m_force
  std::vector<Solid> m_solids;             // (solids) this substep's solid boxes
  std::vector<std::uint8_t> m_solid_scratch;  // (groups) find_solids' marks
  std::vector<std::uint8_t> m_box_groups;  // (groups) 1: box-shaped (find_box_groups)
  std::vector<Vec3> m_solid_force;         // (solids) what the material pushed each with
  std::vector<Index> m_chunk_diverged;     // (object chunks) first diverged object per chunk
  std::vector<double> m_chunk_value;       // (object chunks) kinetic energy
  std::vector<double> m_chunk_travel;      // (object chunks) largest step of a free object, radii
  std::vector<Index> m_chunk_farthest;     // (object chunks) the object that took it
  std::vector<std::uint32_t> m_chunk_broken;  // (connection chunks) connections broken
  std::vector<std::uint32_t> m_chunk_flowed;  // (connection chunks) connections that flowed
  std::vector<double> m_chunk_elastic;     // (connection chunks) elastic energy
  std::vector<double> m_material_yield;    // (materials) yield strain; 0 with no flow
  std::vector<double> m_material_flow;     // (materials) flow rate, 1/s
  // Implicit integrator: the system A dv = rhs of each substep.
  BlockCG m_cg;
  std::vector<ConnectionBlock> m_conn_block;  // (connections) C_c = h^2 K_c + h D_c
  std::vector<Sym3> m_diag;                // (objects) mass, drag, floor, point springs
  std::vector<Vec3> m_rhs;                 // (objects) h (f + h K v)
  SolveStats m_last_solve;
  SubstepBound m_substep_bound;            // how many substeps a step needs (substep_count)
  // Free pieces' angular momentum through the implicit substep (keep_free_spin).
  // The pieces (label_pieces): kept for as long as the connections (the
  // adjacency), the ones kept and the movable objects stay the same.
  void label_pieces(const World& world);
  void spin_piece(World& world, double h, Index piece) const;
  std::vector<std::uint8_t> m_held;        // (objects) 1: touches the floor, a solid or a spring this substep
  std::vector<Index> m_piece;              // (objects) its piece (numbered in the order of their smallest objects); kNoIndex: immovable
  std::vector<Index> m_piece_parent;       // (objects) the union-find of the pieces
  std::vector<Index> m_piece_member_offset;  // (pieces + 1) into m_piece_member
  std::vector<Index> m_piece_member;       // (movable objects) grouped by piece, in object order within each
  std::vector<Index> m_piece_conn_offset;  // (pieces + 1) into m_piece_conn
  std::vector<Index> m_piece_conn;         // (kept connections between movable objects) grouped by piece, in connection order
  std::vector<std::uint8_t> m_piece_anchored;  // (pieces) 1: a kept connection joins it to an immovable object
  std::vector<std::uint8_t> m_piece_movable;   // (objects) inv_mass != 0 when the pieces were labelled
  std::vector<Index> m_piece_task;         // (workers + 1) the first piece of each task of keep_free_spin
  Index m_piece_count = 0;
  std::uint64_t m_adjacency_version = 0;   // counts rebuild_adjacency
  std::uint64_t m_pieces_version = ~std::uint64_t{0};  // the adjacency the pieces were labelled on; ~0: none
  // Divergence watch of the explicit integrators: energy growth per step.
  double m_last_energy = 0.0;
  int m_growth_steps = 0;
  std::string m_diverged_reason;
  bool m_adjacency_valid = false;
  bool m_integrated = false;               // the explicit force phase has integrated the objects too
  Index m_objects_seen = kNoIndex;         // object count the buffers were sized for
  Index m_connections_seen = kNoIndex;     // connection count left by the last step
  double m_dt = 0.0;                       // explicit auto step; 0 until computed, lowered as contacts form
  double m_last_dt = 0.0;                  // step length of the last step
  Index m_diverged_object = kNoIndex;
  StepProfile m_profile;
  StepCounters m_counters;
};

}  // namespace sculpt
