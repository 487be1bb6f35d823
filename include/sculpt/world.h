// The simulated world: objects (spheres with mass), connections (damped
// springs with friction and a breaking tolerance) and the settings of the run.
//
// Layout follows the hot loops: each per-object and per-connection field is
// one dense array (structure of arrays), indexed by Index. The stepper reads
// and writes these arrays; everything else (names, colours, groups) is cold.
// Settings (WorldSettings, Material) describe the run and do not change while
// it steps; the stores are the changing state.
#pragma once

#include <sculpt/types.h>

#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

namespace sculpt {

/// Time integration scheme.
enum class Integrator : std::uint8_t {
  kSymplecticEuler,  ///< v += dt a; p += dt v (default; energy stays bounded)
  kForwardEuler,     ///< p += dt v; v += dt a (the paper's; energy grows)
  kImplicitEuler,    ///< backward Euler, linearized once per step, solved by CG: any step is stable
};

/// The step of the implicit integrator when WorldSettings::dt is 0 (auto): one frame at 60 Hz, s.
inline constexpr double kImplicitFrameStep = 1.0 / 60.0;

/// Split rule of the sphere tree used by the vicinity phase.
enum class VicinityMethod : std::uint8_t {
  kHalf,    ///< split each node's box at its midpoint
  kMedian,  ///< split at the median sphere centre
  kBrute,   ///< O(n^2) reference, for tests and small scenes
};

/// How a connection came to be; kept for statistics and rendering only.
enum class ConnectionKind : std::uint8_t {
  kLattice,   ///< built with a block or an imported mesh
  kExplicit,  ///< listed in the scene file
  kContact,   ///< created by the vicinity phase when two spheres touched
};

/// Parameters of a material; every object records the material it came from.
struct Material {
  std::string name;               ///< unique name used by scene files
  double density = 1000.0;        ///< kg/m^3; lattice object mass = density * spacing^3
  double stiffness = 1000.0;      ///< spring constant k of its bonds, N/m, > 0
  double bond_damping = 0.05;     ///< damping b along a bond, N s/m, >= 0
  double drag = 0.0;              ///< drag d on each object, N s/m, >= 0
  double friction = 0.0;          ///< friction coefficient u of its bonds, >= 0
  double tolerance = 1.0;         ///< tension t at which a bond breaks, N, >= 0 (inf: never)
  double adhesion = -1.0;         ///< tension at which its contacts let go, N (0: never sticks; inf: welds); < 0: the same as tolerance
  double yield_strain = 0.0;      ///< strain |L - l| / l above which its bonds flow, >= 0
  double flow_rate = 0.0;         ///< 1/s, >= 0: how fast the strain past the yield flows into the rest length; 0: elastic
  Eigen::Vector3f color{0.8f, 0.5f, 0.3f};  ///< display colour, linear RGB in [0, 1]
};

/// The clay of the default scene (assets/scenes/default.toml): soft, plastic
/// past 1% strain, a little sticky, breaks at 4 N; 2000 kg/m^3, the density
/// of real clay. The same as material_preset("clay").
Material default_clay();

/// The names of the material presets: clay, plasticine, dough, rubber, steel.
std::vector<std::string> material_preset_names();
/// The preset of that name (docs/scene-format.md lists their values and
/// behaviour); the name must be one of material_preset_names().
Material material_preset(const std::string& name);

/// A ground plane z = height that pushes objects up out of it, with friction.
struct Floor {
  bool enabled = false;
  double height = 0.0;      ///< m, the plane's z
  double stiffness = 2e4;   ///< N/m per object, per metre its sphere is below the plane, > 0
  double damping = 2.0;     ///< N s/m against an object's downward speed while in contact, >= 0
  double friction = 0.5;    ///< Coulomb coefficient against sliding on it, >= 0
};

/// Run-wide settings; constant while stepping.
struct WorldSettings {
  double dt = 0.0;               ///< time step, s; 0 means "auto" (see auto_time_step)
  double dt_safety = 0.5;        ///< fraction of the stability limit used by auto dt, (0, 1]
  Integrator integrator = Integrator::kSymplecticEuler;
  Vec3 gravity = Vec3::Zero();   ///< m/s^2
  double duration = 1.0;         ///< default simulated time of `sculpt run`, s
  double slip_velocity = 1e-4;   ///< friction direction is smoothed below this slip, m/s, > 0
  VicinityMethod vicinity = VicinityMethod::kHalf;
  int leaf_size = 32;            ///< spheres per tree leaf, >= 1
  Floor floor;                   ///< the ground plane (off unless enabled)
  int substeps = 1;              ///< implicit: each step is split into this many, >= 1
  double solver_tolerance = 1e-3;  ///< implicit: CG stops at this relative residual, (0, 1)
  int solver_iterations = 60;    ///< implicit: at most this many CG iterations a substep, >= 1
  double max_travel = 0.4;       ///< implicit: in a substep nothing that can meet closes in by more than this fraction of its radii (more substeps are taken; substep_bound.h), (0, 1]
};

/// Marks an object as not belonging to any rigid group.
inline constexpr Index kNoGroup = kNoIndex;

/// Per-object state and parameters, one array per field (length object_count).
struct ObjectStore {
  std::vector<Vec3> position;        ///< m; written by integrate
  std::vector<Vec3> velocity;        ///< m/s; written by integrate (prescribed for fixed objects)
  std::vector<double> mass;          ///< kg, > 0
  std::vector<double> inv_mass;      ///< 1/kg; 0 for fixed objects
  std::vector<double> radius;        ///< m, > 0
  std::vector<double> stiffness;     ///< k for contacts, N/m
  std::vector<double> bond_damping;  ///< b for contacts, N s/m
  std::vector<double> drag;          ///< d, N s/m
  std::vector<double> friction;      ///< u for contacts
  std::vector<double> tolerance;     ///< t for contacts, N
  std::vector<std::uint8_t> fixed;   ///< 1: never moves (walls, clamps, held ends)
  std::vector<Index> material;       ///< index into World::materials
  std::vector<Index> group;          ///< rigid group; objects of one group never touch, kNoGroup

  /// Number of objects.
  Index size() const { return static_cast<Index>(position.size()); }
  /// Appends one object of material `m`; returns its index.
  Index add(const Vec3& p, const Vec3& v, double mass_kg, double radius_m, const Material& m,
            Index material_index, bool is_fixed, Index group_index);
  /// Sets or clears the fixed flag of object i (a fixed object keeps zero velocity).
  void set_fixed(Index i, bool is_fixed);
  /// Reserves room for n objects.
  void reserve(std::size_t n);
};

/// Per-connection parameters, one array per field (length connection_count).
/// Invariant: a[c] < b[c]; at most one connection joins any pair.
struct ConnectionStore {
  std::vector<Index> a;                 ///< first object (the smaller index)
  std::vector<Index> b;                 ///< second object
  std::vector<double> rest_length;      ///< nominal length l, m, >= 0
  std::vector<double> stiffness;        ///< k, N/m, >= 0
  std::vector<double> damping;          ///< b, N s/m, >= 0
  std::vector<double> friction;         ///< u, >= 0
  std::vector<double> tolerance;        ///< t, N, >= 0 (tension above it breaks)
  std::vector<ConnectionKind> kind;     ///< origin, for statistics

  /// Number of connections.
  Index size() const { return static_cast<Index>(a.size()); }
  /// Appends a connection between objects i != j (stored with a < b).
  Index add(Index i, Index j, double rest, double k, double damping_b, double friction_u,
            double tolerance_t, ConnectionKind origin);
  /// Keeps only the connections whose keep[c] is non-zero, in their order.
  void compact(const std::vector<std::uint8_t>& keep);
  /// The same, given the removed connections instead, ascending: the runs
  /// between them are moved down whole (the same result, without a pass
  /// over the connections before the first removed one).
  void compact(std::span<const Index> removed);
  /// Reserves room for n connections.
  void reserve(std::size_t n);
  /// Removes every connection.
  void clear();
};

/// A spring from one object to a point in space: the mouse's pick, a pin.
/// Applied by the stepper every step, like a connection to an immovable point.
struct PointSpring {
  Index object = kNoIndex;     ///< the object pulled
  Vec3 target = Vec3::Zero();  ///< m, the point it is pulled toward (rest length 0)
  double stiffness = 0.0;      ///< N/m, >= 0
  double damping = 0.0;        ///< N s/m, >= 0, against the object's velocity
};

/// Everything that is simulated.
/// The coarse level of the implicit solve's preconditioner (coarse_space.h):
/// aggregates of objects that move as rigid bodies, and the Galerkin coarse
/// operator on their six unknowns each, lower block triangle, CSR by block
/// row with the diagonal block last in its row. Rebuilt by the stepper when
/// it no longer serves (a solve takes far more iterations than the first one
/// after the build); kept with the world so that a saved, loaded or copied
/// world preconditions, and so solves, exactly as the original.
struct CoarseLevel {
  std::vector<std::int32_t> aggregate;  ///< (objects) its aggregate, or -1 (immovable)
  std::vector<Vec3> offset;             ///< (objects) from the aggregate's centre, in units of its size
  std::vector<Index> row_offset;        ///< (aggregates + 1) block-row offsets into column and block
  std::vector<Index> column;            ///< (blocks) block column, ascending in a row, the diagonal last
  std::vector<double> block;            ///< (blocks x 36) 6x6 blocks, row-major
  std::int32_t fresh_iterations = 0;    ///< CG iterations of the first solve after the build
  std::int32_t last_iterations = 0;     ///< CG iterations of the last solve

  /// Aggregates (coarse block rows).
  Index aggregates() const { return row_offset.empty() ? 0 : static_cast<Index>(row_offset.size() - 1); }
  /// Forgets the level: the next implicit solve builds one.
  void clear() { *this = CoarseLevel{}; }
};

struct World {
  WorldSettings settings;
  std::vector<Material> materials;
  ObjectStore objects;
  ConnectionStore connections;
  std::vector<std::string> group_names;  ///< name of each rigid group, by group index
  std::vector<PointSpring> point_springs;  ///< set between steps (picking); applied every step
  /// (objects, or empty) the implicit solve's last velocity change, m/s: the
  /// next solve's first guess. Part of the state, so that a saved or copied
  /// world continues bit-identically; written by the stepper.
  std::vector<Vec3> velocity_change;
  /// The implicit solve's coarse level as last built (coarse_space.h):
  /// written by the stepper, part of the state like velocity_change.
  CoarseLevel coarse;
  double time = 0.0;                     ///< simulated time, s
  std::uint64_t step_count = 0;          ///< steps taken

  /// Index of the material named `name`, or kNoIndex.
  Index find_material(const std::string& name) const;
  /// Index of the rigid group named `name`, created when missing.
  Index group_index(const std::string& name);
};

/// Contact parameters for two objects: how a connection created by the
/// vicinity phase combines the two objects' values (docs/model.md).
struct ContactParameters {
  double rest_length, stiffness, damping, friction, tolerance;
};
/// 2xy / (x + y), 0 when both are 0: two springs (or dampers) in series, as
/// one of twice the length; equal to either value when both are equal.
inline double harmonic_mean(double x, double y) { return x + y > 0.0 ? 2.0 * x * y / (x + y) : 0.0; }
/// Combines objects i and j of `objects` into the parameters of their contact.
ContactParameters combine_contact(const ObjectStore& objects, Index i, Index j);

/// The largest stable time step for the current world times settings.dt_safety (s).
/// Bounds the highest natural frequency of every object by the sum of the
/// stiffnesses and dampings of its connections (a Gershgorin bound).
double auto_time_step(const World& world);

/// The explicit integrators' stability bound for the world as it is now,
/// before dt_safety, s (Gershgorin over the current connections and the floor).
double explicit_stability_limit(const World& world);

struct Solid;
/// The explicit bound of one movable object i, s: its connections' summed
/// stiffness and damping (at least one contact of its own material, so a
/// loose object stays stable when it first touches something), its drag,
/// the floor and one contact with each of `solids`, in a Gershgorin bound.
/// explicit_stability_limit is its minimum over the objects.
double object_stability_limit(const World& world, Index i, double connection_stiffness,
                              double connection_damping, const std::vector<Solid>& solids);

/// The time step the stepper starts with: settings.dt; or when it is 0,
/// kImplicitFrameStep for the implicit integrator and auto_time_step otherwise.
double effective_time_step(const World& world);

/// Sets the nominal length of every connection whose two objects both lie in
/// `region` (all connections when region is null) to its current length: the
/// "recasting" of the current shape. Returns the number of connections changed.
Index renormalize(World& world, const Box* region = nullptr);

/// Kinetic energy of the non-fixed objects, J.
double kinetic_energy(const World& world);
/// Elastic energy stored in the connections, J.
double elastic_energy(const World& world);
/// Total momentum of the non-fixed objects, kg m/s.
Vec3 total_momentum(const World& world);
/// Number of connected components of the connection graph over non-fixed
/// objects (fixed objects do not join components).
Index count_components(const World& world);
/// The same pieces labelled: label[i] is 0, 1, ... for the piece of free
/// object i (numbered in order of each piece's smallest object), -1 for a
/// fixed object. Returns the number of pieces.
Index label_components(const World& world, std::vector<std::int32_t>& label);
/// The same with `parent` as the scratch of its union-find: with buffers that
/// have grown to the world's size, it allocates nothing (the VTK frames).
Index label_components(const World& world, std::vector<std::int32_t>& label, std::vector<Index>& parent);

/// Pieces of the graph of the objects for which `member` holds, joined by the
/// connections (both ends members) for which `joins` holds. piece[i]: its
/// piece, numbered in the order of their smallest objects; kNoIndex for an
/// object that is not a member. Returns the number of pieces.
Index label_pieces(const World& world, const std::function<bool(Index)>& member,
                   const std::function<bool(Index)>& joins, std::vector<Index>& piece);
/// A 64-bit hash of every position, velocity and connection (for determinism checks).
std::uint64_t state_hash(const World& world);

}  // namespace sculpt
