// The step, phase by phase (docs/architecture.md):
//   1. vicinity   rebuild the sphere tree, find intersecting pairs, create a
//                 contact connection for every touching pair not yet joined
//   2. forces     per connection: spring, damping and friction force, and the
//                 fracture test; per object: gravity, drag and the sum of its
//                 connections' forces, gathered in ascending connection order
//   3. integrate  symplectic or forward Euler; then broken connections are
//                 removed (stable compaction, so the order stays canonical)
// Each parallel part writes only its own range; no sum depends on the split.
#include <sculpt/stepper.h>

#include <sculpt/names.h>
#include <sculpt/solids.h>

#include <Eigen/Geometry>
#include <Eigen/SVD>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>

namespace sculpt {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// Connections that may exist without warm-up growth: room for this many more
// than the world had when the stepper first saw it.
constexpr double kConnectionHeadroom = 0.5;
constexpr std::size_t kConnectionSlack = 4096;
// Connections per task of the force phases: fixed, so per-chunk sums (the
// elastic energy) do not depend on the thread count.
constexpr Index kConnectionChunk = 8192;

// An adjacency entry is a connection index with two flag bits (block_cg.h):
// the object is the connection's b (it receives the negated force), and the
// connection is a contact. Connection indices stay below 2^30.

// The vicinity phase's margin, a fraction of the largest radius (pair_search.h):
// its trees are rebuilt once some object has moved half of it. 0.2 keeps the
// diagonal neighbours of a lattice (1.41 spacings apart, radius 0.55
// spacing) out of the candidates; 0.1 to 0.25 measure alike on the 64 bars.
constexpr double kVicinityMargin = 0.2;

// Joins of an object to the next this many objects (by index) are kept as
// bits (m_joined_near).
constexpr Index kJoinedNear = 64;

// Fewer connections than this: the adjacency is rebuilt on one thread.
constexpr std::size_t kParallelAdjacencyMinimum = 8192;

// Free slots after each object's list when the adjacency is laid out: new
// contacts go there (and broken bonds free theirs) until some object's list
// is full, when the lists are laid out again.
constexpr Index kAdjacencySlack = 4;

}  // namespace

Stepper::Stepper(int thread_count, PairSchedule schedule)
    : m_own_pool(std::make_unique<WorkerPool>(std::max(thread_count, 1))),
      m_pool(*m_own_pool),
      m_search(m_pool),
      m_schedule(schedule) {
  size_per_worker();
}

Stepper::Stepper(WorkerPool& pool, PairSchedule schedule) : m_pool(pool), m_search(m_pool), m_schedule(schedule) {
  size_per_worker();
}

void Stepper::size_per_worker() {
  m_part_new.resize(static_cast<std::size_t>(m_pool.thread_count()));
  m_part_count.resize(static_cast<std::size_t>(m_pool.thread_count()));
  m_piece_task.resize(static_cast<std::size_t>(m_pool.thread_count()) + 1);
}

Stepper::~Stepper() = default;

void Stepper::reset() {
  m_adjacency_valid = false;  // (and the box-shaped groups: found again with the buffers)
  m_objects_seen = kNoIndex;
  m_connections_seen = kNoIndex;
  m_pieces_version = ~std::uint64_t{0};
  m_dt = 0.0;
}

double Stepper::time_step(const World& world) {
  if (world.settings.dt > 0.0) return world.settings.dt;
  if (world.settings.integrator == Integrator::kImplicitEuler) return kImplicitFrameStep;
  if (m_dt <= 0.0) m_dt = auto_time_step(world);
  return m_dt;
}

void Stepper::prepare(World& world) {
  const Index n = world.objects.size();
  if (n != m_objects_seen) {
    m_force.assign(n, Vec3::Zero());
    m_contact_force.assign(n, Vec3::Zero());
    m_adj_offset.assign(static_cast<std::size_t>(n) + 1, 0);
    m_adj_end.assign(n, 0);
    m_joined_near.assign(n, 0);
    for (auto& count : m_part_count) count.assign(n, 0);
    // Touching pairs per object stay near the 6 face neighbours of a lattice
    // (12 at the densest packing); room for 8 each, and for a new contact on
    // every object in one step, before the step has to grow them.
    if (m_new_contacts.capacity() < n) m_new_contacts.reserve(n);
    const std::size_t per_part = n / m_part_new.size() + 1024;
    for (auto& part : m_part_new) {
      if (part.capacity() < per_part) part.reserve(per_part);
    }
    m_diag.assign(n, Sym3{});
    m_rhs.assign(n, Vec3::Zero());
    m_held.assign(n, 0);
    m_piece.assign(n, kNoIndex);
    m_piece_parent.assign(n, 0);
    m_piece_member_offset.assign(static_cast<std::size_t>(n) + 1, 0);
    m_piece_member.assign(n, 0);
    m_piece_conn_offset.assign(static_cast<std::size_t>(n) + 1, 0);
    m_piece_anchored.assign(n, 0);
    m_piece_movable.assign(n, 0);
    m_pieces_version = ~std::uint64_t{0};
    const std::size_t chunks = (n + BlockCG::kChunk - 1) / BlockCG::kChunk + 1;
    m_chunk_diverged.assign(chunks, kNoIndex);
    m_chunk_value.assign(chunks, 0.0);
    m_chunk_travel.assign(chunks, 0.0);
    m_chunk_farthest.assign(chunks, kNoIndex);
    m_objects_seen = n;
    m_adjacency_valid = false;
    find_box_groups(world, m_box_groups);  // rigid groups keep their shapes while the objects stay
  }
  // Plastic flow is looked up per material.
  if (m_material_flow.size() != world.materials.size()) {
    m_material_flow.resize(world.materials.size());
    m_material_yield.resize(world.materials.size());
  }
  for (std::size_t m = 0; m < world.materials.size(); ++m) {
    m_material_flow[m] = world.materials[m].flow_rate;
    m_material_yield[m] = world.materials[m].yield_strain;
  }
  if (world.connections.size() != m_connections_seen) m_adjacency_valid = false;
  reserve_connection_buffers(world);
}

void Stepper::reserve_connection_buffers(World& world) {
  // Every per-connection buffer (and the chunk sums) with headroom for
  // contacts, so the step does not allocate once warmed up. Called again
  // after the vicinity phase appends contacts: a burst of them (a scene
  // whose spheres overlap far) may pass the headroom.
  const std::size_t want = static_cast<std::size_t>(
      static_cast<double>(world.connections.size()) * (1.0 + kConnectionHeadroom)) + kConnectionSlack;
  if (world.connections.a.capacity() < world.connections.size() + kConnectionSlack / 4) {
    world.connections.reserve(want);
  }
  const std::size_t cap = world.connections.a.capacity();
  if (m_conn_force.capacity() < cap) m_conn_force.reserve(cap);
  if (m_keep.capacity() < cap) m_keep.reserve(cap);
  if (world.settings.integrator == Integrator::kImplicitEuler && m_conn_block.capacity() < cap) {
    m_conn_block.reserve(cap);
  }
  if (world.settings.integrator == Integrator::kImplicitEuler && m_piece_conn.capacity() < cap) {
    m_piece_conn.reserve(cap);
  }
  const std::size_t conn_chunks = cap / kConnectionChunk + 2;
  if (m_chunk_broken.size() < conn_chunks) {
    m_chunk_broken.assign(conn_chunks, 0);
    m_chunk_flowed.assign(conn_chunks, 0);
    m_chunk_elastic.assign(conn_chunks, 0.0);
  }
  const std::size_t adj_cap = 2 * cap + static_cast<std::size_t>(kAdjacencySlack) * world.objects.size();
  if (m_adj.capacity() < adj_cap) {
    m_adj.reserve(adj_cap);
    m_adj_other.reserve(adj_cap);
  }
  if (m_removed.capacity() < cap) {
    m_removed.reserve(cap);
    m_removed_ends.reserve(2 * cap);
  }
}

void Stepper::rebuild_adjacency(const World& world) {
  // Counting sort of the connection ends by object, in parallel: part p
  // counts the ends in its range of connections; an object's entries are laid
  // out part by part, so they end up in ascending connection order, exactly
  // as a serial pass would lay them.
  const ConnectionStore& con = world.connections;
  const Index n = world.objects.size();
  const std::size_t nc = con.size();
  const int parts = nc < kParallelAdjacencyMinimum ? 1 : m_pool.thread_count();
  const auto range = [&](int p) {
    return std::pair<Index, Index>(static_cast<Index>(nc * static_cast<std::size_t>(p) / static_cast<std::size_t>(parts)),
                                   static_cast<Index>(nc * static_cast<std::size_t>(p + 1) / static_cast<std::size_t>(parts)));
  };
  m_pool.run(parts, [&](int p) {
    Index* count = m_part_count[static_cast<std::size_t>(p)].data();
    std::fill(count, count + n, Index{0});
    const auto [begin, end] = range(p);
    for (Index c = begin; c < end; ++c) {
      ++count[con.a[c]];
      ++count[con.b[c]];
    }
  });
  // Offsets, and each part's first slot per object (its counts become
  // cursors); each list is followed by kAdjacencySlack free slots.
  Index total = 0;
  for (Index i = 0; i < n; ++i) {
    m_adj_offset[i] = total;
    for (int p = 0; p < parts; ++p) {
      Index& slot = m_part_count[static_cast<std::size_t>(p)][i];
      const Index k = slot;
      slot = total;
      total += k;
    }
    m_adj_end[i] = total;
    total += kAdjacencySlack;
  }
  m_adj_offset[n] = total;
  m_adj.resize(total);
  m_adj_other.resize(total);
  m_pool.run(parts, [&](int p) {
    Index* cursor = m_part_count[static_cast<std::size_t>(p)].data();
    const auto [begin, end] = range(p);
    for (Index c = begin; c < end; ++c) {
      const Index a = con.a[c], b = con.b[c];
      const Index contact = con.kind[c] == ConnectionKind::kContact ? kAdjContact : 0;
      m_adj[cursor[a]] = c | contact;
      m_adj_other[cursor[a]++] = b;
      m_adj[cursor[b]] = c | contact | kAdjSecond;
      m_adj_other[cursor[b]++] = a;
    }
  });
  // The joins of each object to the 64 objects after it, one bit each.
  m_pool.parallel_for(n, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) update_joined_near(static_cast<Index>(i));
  });
  m_adjacency_valid = true;
  ++m_adjacency_version;
  ++m_counters.adjacency_builds;
}

void Stepper::update_joined_near(Index i) {
  std::uint64_t mask = 0;
  for (Index k = m_adj_offset[i]; k < m_adj_end[i]; ++k) {
    const Index d = m_adj_other[k] - i;  // wraps for an earlier object
    if (d - 1 < kJoinedNear) mask |= std::uint64_t{1} << (d - 1);
  }
  m_joined_near[i] = mask;
}

bool Stepper::add_to_adjacency(Index c, Index a, Index b, bool contact) {
  // Connection c, the highest index so far, goes last in both lists, which
  // so stay in ascending order: what a layout from scratch would give.
  if (m_adj_end[a] == m_adj_offset[a + 1] || m_adj_end[b] == m_adj_offset[b + 1] || a == b) return false;
  const Index flags = contact ? kAdjContact : 0;
  m_adj[m_adj_end[a]] = c | flags;
  m_adj_other[m_adj_end[a]++] = b;
  m_adj[m_adj_end[b]] = c | flags | kAdjSecond;
  m_adj_other[m_adj_end[b]++] = a;
  const Index lo = std::min(a, b), d = std::max(a, b) - lo;
  if (d - 1 < kJoinedNear) m_joined_near[lo] |= std::uint64_t{1} << (d - 1);
  return true;
}

void Stepper::remove_from_adjacency() {
  // After the stable compaction that removed connections m_removed (in
  // ascending order): each list loses their entries, and every entry above
  // the first of them is renumbered, c - (removed below c). The lists keep
  // their order (compaction keeps the connections'), so they are what a
  // layout from scratch would give. Lists that end below the first removed
  // connection are left alone.
  const Index* removed = m_removed.data();
  const Index count = static_cast<Index>(m_removed.size());
  const Index first = removed[0];
  m_pool.parallel_for(m_adj_end.size(), [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      const Index b = m_adj_offset[i], e = m_adj_end[i];
      if (b == e || (m_adj[e - 1] & kAdjIndexMask) < first) continue;
      Index k = b;
      while ((m_adj[k] & kAdjIndexMask) < first) ++k;  // (the last entry is not)
      // Removed connections below the entry's. Where none lies between the
      // list's first renumbered entry and its last (most lists: a lattice
      // object's bonds are close in index), the rest of the list moves down
      // by one count.
      Index below = static_cast<Index>(std::lower_bound(removed, removed + count, m_adj[k] & kAdjIndexMask) - removed);
      const Index below_last =
          static_cast<Index>(std::upper_bound(removed, removed + count, m_adj[e - 1] & kAdjIndexMask) - removed);
      if (below == below_last) {
        for (; k < e; ++k) m_adj[k] -= below;
        continue;
      }
      Index out = k;
      for (; k < e; ++k) {
        const Index entry = m_adj[k];
        const Index c = entry & kAdjIndexMask;
        if (below < count && removed[below] <= c) {
          below = static_cast<Index>(std::upper_bound(removed + below, removed + count, c) - removed);
          if (removed[below - 1] == c) continue;  // this one is gone
        }
        m_adj[out] = entry - below;  // (the flags are above the index bits)
        m_adj_other[out++] = m_adj_other[k];
      }
      m_adj_end[i] = out;
    }
  });
  for (const Index i : m_removed_ends) update_joined_near(i);
  ++m_adjacency_version;
}

bool Stepper::adjacency_matches(const World& world) const {
  if (!m_adjacency_valid) return true;
  const ConnectionStore& con = world.connections;
  const Index n = world.objects.size();
  if (m_adj_end.size() != n) return false;
  std::vector<std::vector<std::pair<Index, Index>>> lists(n);
  for (Index c = 0; c < con.size(); ++c) {
    const Index contact = con.kind[c] == ConnectionKind::kContact ? kAdjContact : 0;
    lists[con.a[c]].emplace_back(c | contact, con.b[c]);
    lists[con.b[c]].emplace_back(c | contact | kAdjSecond, con.a[c]);
  }
  for (Index i = 0; i < n; ++i) {
    const Index b = m_adj_offset[i];
    if (m_adj_end[i] - b != lists[i].size() || m_adj_end[i] > m_adj_offset[i + 1]) return false;
    std::uint64_t mask = 0;
    for (std::size_t k = 0; k < lists[i].size(); ++k) {
      if (m_adj[b + k] != lists[i][k].first || m_adj_other[b + k] != lists[i][k].second) return false;
      const Index d = lists[i][k].second - i;
      if (d - 1 < kJoinedNear) mask |= std::uint64_t{1} << (d - 1);
    }
    if (mask != m_joined_near[i]) return false;
  }
  return true;
}

bool Stepper::connected(Index i, Index j) const {
  // Every entry is compared, without an early exit: the loop vectorizes and
  // has no branch to mispredict (an object has ~26 connections).
  const Index* other = m_adj_other.data() + m_adj_offset[i];
  const Index count = m_adj_end[i] - m_adj_offset[i];
  unsigned hit = 0;
  for (Index k = 0; k < count; ++k) hit |= static_cast<unsigned>(other[k] == j);
  return hit != 0;
}

bool Stepper::joined(Index i, Index j) const {
  // i < j. Joins to one of the next 64 objects are a bit of i's mask: one
  // load instead of i's adjacency, and the lattice bonds of a block of
  // objects are almost all that near in index.
  const Index d = j - i;
  if (d - 1 < kJoinedNear) return (m_joined_near[i] >> (d - 1)) & 1;
  return connected(i, j);
}

// The new contacts among the pairs the search finds: touching, not joined
// yet, not both immovable, not one rigid group. Each piece of the search is
// filtered on the thread that found it, into its slot's list. Most touching
// pairs of a lattice are joined: that test comes first.
class NewContactFilter final : public PairSink {
 public:
  NewContactFilter(const Stepper& stepper, const ObjectStore& obj, std::vector<std::vector<SpherePair>>& out)
      : m_stepper(stepper), m_obj(obj), m_out(out) {}
  void take(int slot, std::span<const SpherePair> pairs) override {
    OwnList<SpherePair> out(m_out[static_cast<std::size_t>(slot)]);
    out.list.clear();
    for (const SpherePair& pair : pairs) {
      const Index i = pair.first, j = pair.second;
      if (m_stepper.joined(i, j)) continue;
      if (m_obj.inv_mass[i] == 0.0 && m_obj.inv_mass[j] == 0.0) continue;
      if (m_obj.group[i] != kNoGroup && m_obj.group[i] == m_obj.group[j]) continue;
      out.list.push_back(pair);
    }
  }

 private:
  const Stepper& m_stepper;
  const ObjectStore& m_obj;
  std::vector<std::vector<SpherePair>>& m_out;
};

void Stepper::vicinity_phase(World& world) {
  ObjectStore& obj = world.objects;
  if (!m_adjacency_valid) rebuild_adjacency(world);

  // All intersecting pairs, in one list per worker, and the new contacts
  // among them, filtered as they are found.
  PairSearchSettings search;
  search.tree = SphereTreeParams{split_rule_of(world.settings.vicinity), world.settings.leaf_size, 64};
  search.brute = world.settings.vicinity == VicinityMethod::kBrute;
  search.schedule = m_schedule;
  search.margin = kVicinityMargin;
  m_search.set_settings(search);
  NewContactFilter filter(*this, obj, m_part_new);
  m_search.find(obj.position, obj.radius, &filter);
  m_counters.pairs = m_search.pair_count();
  if (m_search.rebuilt()) ++m_counters.tree_builds;

  m_new_contacts.clear();
  for (const auto& part : m_part_new) m_new_contacts.insert(m_new_contacts.end(), part.begin(), part.end());
  if (m_new_contacts.empty()) return;

  // Appended in sorted pair order, so the connection order does not depend
  // on which worker found which pair.
  // Each goes last into its two objects' lists while they have room.
  std::sort(m_new_contacts.begin(), m_new_contacts.end());
  bool edited = true;
  for (const SpherePair& pair : m_new_contacts) {
    const ContactParameters p = combine_contact(obj, pair.first, pair.second);
    const Index c = world.connections.add(pair.first, pair.second, p.rest_length, p.stiffness, p.damping,
                                          p.friction, p.tolerance, ConnectionKind::kContact);
    edited = edited && add_to_adjacency(c, pair.first, pair.second, true);
  }
  m_counters.created += m_new_contacts.size();
  reserve_connection_buffers(world);
  if (edited) {
    ++m_adjacency_version;
  } else {
    rebuild_adjacency(world);  // some list was full: all laid out again, with fresh slack
  }
}

namespace {

Index chunk_count(Index n, Index chunk) { return (n + chunk - 1) / chunk; }

// The plastic flow of one connection (docs/model.md, "Plastic flow"): past
// the yield strain y, the rest length moves toward the length at which the
// strain would be exactly y, a fraction min(1, rate h) of the way per step.
// Returns true when the rest length changed.
inline bool flow(double& rest, double length, double yield, double rate, double h) {
  const double stretch = length - rest;
  if (!(std::fabs(stretch) > yield * rest)) return false;  // |strain| > yield, without a division
  const double target = length / (stretch > 0.0 ? 1.0 + yield : 1.0 - yield);
  rest += std::min(1.0, rate * h) * (target - rest);
  return true;
}

// A sphere against a surface (the floor, a solid's face) along the surface's
// outward normal n: it pushes with N = k d - b v_n (never pulls) where d is
// how far the sphere reaches into it and v_n the sphere's speed along n
// relative to the surface, and rubs with Coulomb friction on that push.
// Its force along n, and (implicit) its stiffness and damping along n.
struct SurfaceContact {
  double force = 0.0;             // N along n
  double normal_stiffness = 0.0;  // N/m along n while in contact
  double normal_damping = 0.0;    // N s/m along n while pushing
  double slide = 0.0;             // the friction's viscous coefficient, N s/m, against the slip
};

// `h` > 0 (the implicit step) makes the contact speculative: it is taken as
// active when the sphere is in the surface now or would be after a step at
// its present speed, and its force is then the linear law k d - b v_n even
// where that is still negative, so that the linearized step lands the object
// on the surface. (Switched on only once in contact, an object would fall
// through a whole step into the plane, be thrown out by the next, and so on.)
inline SurfaceContact surface_contact(double depth, double v_n, double slip_speed2, double k, double b, double u,
                                      double slip_velocity2, double h) {
  SurfaceContact c;
  const double reach = std::max(depth, depth - h * v_n);
  if (!(reach > 0.0)) return c;
  const double push = k * depth - b * v_n;
  c.normal_stiffness = k;
  if (h > 0.0) {
    c.normal_damping = b;
    c.force = push;
  }
  if (!(push > 0.0)) return c;
  c.normal_damping = b;
  c.force = push;
  if (u > 0.0) c.slide = u * push / std::sqrt(slip_speed2 + slip_velocity2);
  return c;
}

// The floor's contact with one object: its normal is +z.
struct FloorContact {
  SurfaceContact law;
  Vec3 slip = Vec3::Zero();  // the sliding velocity (x, y, 0) while it rubs
};

inline FloorContact floor_contact(const Floor& floor, const Vec3& p, const Vec3& v, double radius,
                                  double slip_velocity2, double h = 0.0) {
  FloorContact c;
  const Vec3 slip(v.x(), v.y(), 0.0);
  c.law = surface_contact(floor.height - (p.z() - radius), v.z(), slip.squaredNorm(), floor.stiffness, floor.damping,
                          floor.friction, slip_velocity2, h);
  if (c.law.slide > 0.0) c.slip = slip;
  return c;
}

// The least damping of a solid's face, as a fraction of an object's critical
// damping against it.
constexpr double kSolidDampingRatio = 0.5;

// One solid's contact with one object (solids.h): its normal n, the
// object's velocity relative to the solid, and the law along n.
struct SolidTouch {
  Index group = kNoGroup;  // the solid's
  SurfaceContact law;
  Vec3 normal = Vec3::Zero();
  Vec3 relative = Vec3::Zero();  // the object's velocity minus the solid's
  Vec3 slip = Vec3::Zero();      // relative velocity across n while it rubs
  bool touching = false;
};

inline SolidTouch solid_touch(const Solid& s, const ObjectStore& obj, Index i, const Vec3& v, double slip_velocity2,
                              double h) {
  SolidTouch t;
  t.group = s.group;
  t.relative = v - s.velocity;
  const Vec3& p = obj.position[i];
  const double depth = box_penetration(s.box, p, obj.radius[i], t.normal);
  const double v_n = t.relative.dot(t.normal);
  const Vec3 slip = t.relative - v_n * t.normal;
  SolidContactParameters k = combine_solid_contact(obj, i, s);
  // Clay does not bounce off a tool's face: its damping is at least half the
  // critical damping of the object on the face's stiffness.
  k.damping = std::max(k.damping, kSolidDampingRatio * 2.0 * std::sqrt(k.stiffness * obj.mass[i]));
  t.law = surface_contact(depth, v_n, slip.squaredNorm(), k.stiffness, k.damping, k.friction, slip_velocity2, h);
  t.touching = t.law.normal_stiffness > 0.0;
  if (t.law.slide > 0.0) t.slip = slip;
  return t;
}

// The solids that touch movable object i (at most kMaxTouches, in solid
// order). An object pinched between two solids (their normals more than
// 120 degrees apart: two jaws closing on it) is left to the contacts of their
// spheres: pressed between two flat faces, it could only be crushed, and it
// would spring out of the gap with what the crushing stored.
constexpr int kMaxTouches = 4;

// Whether the sphere of object i, moving at v for h, can reach solid s: the
// bounds it sweeps overlap the box. Most objects are far from every solid;
// this keeps their cost to a few comparisons.
inline bool may_touch(const Solid& s, const ObjectStore& obj, Index i, const Vec3& v, double h) {
  if (s.group == obj.group[i]) return false;
  const Vec3& p = obj.position[i];
  const double r = obj.radius[i];
  for (int a = 0; a < 3; ++a) {
    const double move = h * (v[a] - s.velocity[a]);
    if (p[a] + r + std::max(move, 0.0) < s.box.min[a] || p[a] - r + std::min(move, 0.0) > s.box.max[a]) return false;
  }
  return true;
}

inline bool may_touch_any(const std::vector<Solid>& solids, const ObjectStore& obj, Index i, const Vec3& v,
                          double h) {
  for (const Solid& s : solids)
    if (may_touch(s, obj, i, v, h)) return true;
  return false;
}

inline int solid_touches(const std::vector<Solid>& solids, const ObjectStore& obj, Index i, const Vec3& v,
                         double slip_velocity2, double h, SolidTouch (&out)[kMaxTouches]) {
  int n = 0;
  for (const Solid& s : solids) {
    if (!may_touch(s, obj, i, v, h)) continue;
    const SolidTouch t = solid_touch(s, obj, i, v, slip_velocity2, h);
    if (t.touching && n < kMaxTouches) out[n++] = t;
  }
  bool pinched[kMaxTouches] = {};
  for (int a = 0; a < n; ++a)
    for (int b = a + 1; b < n; ++b)
      if (out[a].normal.dot(out[b].normal) < -0.5) pinched[a] = pinched[b] = true;
  int kept = 0;
  for (int a = 0; a < n; ++a)
    if (!pinched[a]) out[kept++] = out[a];
  return kept;
}

// One chunk's integration (integrate_phase): the object's new velocity and
// position, and the chunk's sums, in ascending object order.
struct ChunkIntegration {
  Index first_bad = kNoIndex;  // first object whose new state is not finite
  double kinetic = 0.0;        // kinetic energy of the free objects
  double travel = 0.0;         // largest step of a free object, radii (explicit)
  Index farthest = kNoIndex;   // the object that took it
};

[[gnu::always_inline]] inline void integrate_object(ObjectStore& obj, Index i, double h, bool implicit, bool symplectic, const Vec3& force,
                             const Vec3& velocity_change, ChunkIntegration& sums) {
  // Fixed and kinematic objects (inverse mass 0) move with their
  // prescribed velocity, which is zero for fixed ones.
  Vec3 v = obj.velocity[i];
  Vec3 p = obj.position[i];
  if (implicit) {
    if (obj.inv_mass[i] != 0.0) v += velocity_change;
    p += h * v;
  } else {
    const Vec3 a = force * obj.inv_mass[i];
    if (symplectic) {
      v += h * a;
      p += h * v;
    } else {
      p += h * v;
      v += h * a;
    }
  }
  if (!(v.allFinite() && p.allFinite())) {
    if (sums.first_bad == kNoIndex) sums.first_bad = i;
    return;  // keep the old, finite state
  }
  if (!implicit && obj.inv_mass[i] != 0.0) {
    // The step in radii, t = |dp| / r, matters only where it exceeds the
    // largest so far. A step whose square is below (travel r)^2 by far more
    // than the rounding of either side cannot: the square root and the
    // division (the pass's slowest instructions) are skipped for it, and the
    // largest t and its object come out exactly as if every t were computed.
    const double d2 = (p - obj.position[i]).squaredNorm();
    const double reach = sums.travel * obj.radius[i];
    if (!(d2 <= reach * reach * (1.0 - 1e-10))) {
      const double t = std::sqrt(d2) / obj.radius[i];
      if (t > sums.travel) {
        sums.travel = t;
        sums.farthest = i;
      }
    }
  }
  obj.velocity[i] = v;
  obj.position[i] = p;
  if (obj.inv_mass[i] != 0.0) sums.kinetic += 0.5 * obj.mass[i] * v.squaredNorm();
}

}  // namespace

void Stepper::force_phase(World& world, double h) {
  ObjectStore& obj = world.objects;
  ConnectionStore& con = world.connections;
  const Index nc = con.size();
  m_conn_force.resize(nc);
  m_keep.resize(nc);
  const double slip2 = world.settings.slip_velocity * world.settings.slip_velocity;
  const Index chunks = chunk_count(nc, kConnectionChunk);

  // Per connection: the force on object a (b receives its negative).
  m_pool.run(static_cast<int>(chunks), [&](int chunk) {
    const Index begin = static_cast<Index>(chunk) * kConnectionChunk;
    const Index end = std::min(nc, begin + kConnectionChunk);
    std::uint32_t broken = 0, flowed = 0;
    double elastic = 0.0;
    for (Index c = begin; c < end; ++c) {
      const Index a = con.a[c], b = con.b[c];
      if (obj.inv_mass[a] == 0.0 && obj.inv_mass[b] == 0.0) {
        // Between two immovable objects (a wall, a held manipulator) a
        // connection is inert: its force could move nothing, and rounding in
        // its length must not break it.
        m_keep[c] = 1;
        m_conn_force[c].setZero();
        continue;
      }
      const Vec3 x = obj.position[a] - obj.position[b];
      const double length = x.norm();
      const double stretch = length - con.rest_length[c];
      const double tension = con.stiffness[c] * stretch;
      if (tension > con.tolerance[c]) {  // fracture: the bond lets go now
        m_keep[c] = 0;
        m_conn_force[c].setZero();
        ++broken;
        continue;
      }
      m_keep[c] = 1;
      elastic += 0.5 * tension * stretch;
      if (!(length > 1e-12)) {  // coincident centres: no direction to push along
        m_conn_force[c].setZero();
        continue;
      }
      const Vec3 n = x * (1.0 / length);
      const Vec3 w = obj.velocity[a] - obj.velocity[b];
      const double w_n = w.dot(n);
      const double normal = -tension - con.damping[c] * w_n;  // spring + damping, along n
      Vec3 f = normal * n;
      if (con.friction[c] > 0.0) {
        // Coulomb friction against the tangential slip, its direction smoothed
        // below the slip velocity. Its viscous coefficient is capped so that
        // one step at most cancels the slip of the pair even when every
        // connection of both objects pulls the same way (a Gershgorin bound):
        // a resting contact then comes to rest instead of chattering.
        const Vec3 w_t = w - w_n * n;
        const double degree_a = static_cast<double>(m_adj_end[a] - m_adj_offset[a]);
        const double degree_b = static_cast<double>(m_adj_end[b] - m_adj_offset[b]);
        const double cap = 1.0 / (h * (obj.inv_mass[a] * degree_a + obj.inv_mass[b] * degree_b));
        const double scale = std::min(con.friction[c] * std::fabs(normal) / std::sqrt(w_t.squaredNorm() + slip2), cap);
        f -= scale * w_t;
      }
      m_conn_force[c] = f;
      const Index m = obj.material[a];
      if (m_material_flow[m] > 0.0 && m == obj.material[b] &&
          flow(con.rest_length[c], length, m_material_yield[m], m_material_flow[m], h)) {
        ++flowed;
      }
    }
    m_chunk_broken[static_cast<std::size_t>(chunk)] = broken;
    m_chunk_flowed[static_cast<std::size_t>(chunk)] = flowed;
    m_chunk_elastic[static_cast<std::size_t>(chunk)] = elastic;
  });

  // Per object: gather in ascending connection order (fixed, thread-independent),
  // in the integration's chunks of objects. With no point spring (added
  // after the gather) and no solid (whose reactions read the velocities
  // before the update), nothing else needs the forces or the old state: each
  // object is integrated as soon as its force is known (integrate_phase's
  // arithmetic, in its chunks), saving integrate_phase a pass over the
  // objects and the pool a hand-off, and the integration scales with the
  // gather.
  const Vec3 g = world.settings.gravity;
  const Floor& floor = world.settings.floor;
  // On one thread the two passes measure a little faster than the fused one
  // (docs/benchmarks.md, "Issue 14, two threads"); the results are the same.
  const bool fuse = m_pool.thread_count() > 1 && world.point_springs.empty() && m_solids.empty();
  const bool symplectic = world.settings.integrator == Integrator::kSymplecticEuler;
  const Index n = obj.size();
  const Index object_chunks = chunk_count(n, BlockCG::kChunk);
  m_pool.run(static_cast<int>(object_chunks), [&](int chunk) {
    const Index begin = static_cast<Index>(chunk) * BlockCG::kChunk;
    const Index end = std::min(n, begin + BlockCG::kChunk);
    ChunkIntegration sums;
    for (Index i = begin; i < end; ++i) {
      Vec3 f = obj.mass[i] * g - obj.drag[i] * obj.velocity[i];
      Vec3 contact = Vec3::Zero();
      for (Index k = m_adj_offset[i]; k < m_adj_end[i]; ++k) {
        const Index entry = m_adj[k];
        const Vec3& fc = m_conn_force[entry & kAdjIndexMask];
        if (entry & kAdjSecond) {
          f -= fc;
          if (entry & kAdjContact) contact -= fc;
        } else {
          f += fc;
          if (entry & kAdjContact) contact += fc;
        }
      }
      if (floor.enabled) {
        FloorContact fl = floor_contact(floor, obj.position[i], obj.velocity[i], obj.radius[i], slip2);
        if (fl.law.slide > 0.0 && obj.inv_mass[i] > 0.0) {
          // The same cap as for connections: one step stops the slide at most.
          fl.law.slide = std::min(fl.law.slide, obj.mass[i] / h);
        }
        f += Vec3(0.0, 0.0, fl.law.force) - fl.law.slide * fl.slip;
      }
      if (!m_solids.empty() && obj.inv_mass[i] != 0.0 && may_touch_any(m_solids, obj, i, obj.velocity[i], 0.0)) {
        SolidTouch touches[kMaxTouches];
        const int count = solid_touches(m_solids, obj, i, obj.velocity[i], slip2, 0.0, touches);
        for (int k = 0; k < count; ++k) {
          SolidTouch& t = touches[k];
          t.law.slide = std::min(t.law.slide, obj.mass[i] / h);
          f += t.law.force * t.normal - t.law.slide * t.slip;
        }
      }
      m_contact_force[i] = contact;
      if (fuse) {
        integrate_object(obj, i, h, false, symplectic, f, Vec3::Zero(), sums);  // explicit: no velocity change
      } else {
        m_force[i] = f;
      }
    }
    if (fuse) {
      m_chunk_diverged[static_cast<std::size_t>(chunk)] = sums.first_bad;
      m_chunk_value[static_cast<std::size_t>(chunk)] = sums.kinetic;
      m_chunk_travel[static_cast<std::size_t>(chunk)] = sums.travel;
      m_chunk_farthest[static_cast<std::size_t>(chunk)] = sums.farthest;
    }
  });
  m_integrated = fuse;
  // Point springs (picking), in list order: a handful at most.
  for (const PointSpring& s : world.point_springs) {
    if (s.object >= obj.size() || obj.inv_mass[s.object] == 0.0) continue;
    m_force[s.object] += s.stiffness * (s.target - obj.position[s.object]) - s.damping * obj.velocity[s.object];
  }
}

void Stepper::implicit_force_phase(World& world, double h) {
  // Backward Euler linearized at the start of the substep (docs/model.md):
  //   (M - h df/dv - h^2 df/dx) dv = h (f + h (df/dx) v)
  // Per connection, -df_a/dx_a = K_c = k (n n^T + g (I - n n^T)) with
  // g = max(0, 1 - l/L): the geometric part is dropped under compression so
  // that K_c stays positive semi-definite; -df_a/dv_a = D_c = b n n^T plus the
  // friction's derivative. Its slot gets g_c = f_c - h K_c w, its block
  // C_c = h^2 K_c + h D_c, which is s I + t n n^T (ConnectionBlock).
  const ObjectStore& obj = world.objects;
  ConnectionStore& con = world.connections;
  const Index nc = con.size();
  m_conn_force.resize(nc);
  m_keep.resize(nc);
  if (m_conn_block.capacity() < con.a.capacity()) m_conn_block.reserve(con.a.capacity());
  m_conn_block.resize(nc);
  const double slip2 = world.settings.slip_velocity * world.settings.slip_velocity;
  const double h2 = h * h;
  const Index chunks = chunk_count(nc, kConnectionChunk);

  if (world.velocity_change.size() != obj.size()) world.velocity_change.assign(obj.size(), Vec3::Zero());
  m_pool.run(static_cast<int>(chunks), [&](int chunk) {
    const Index begin = static_cast<Index>(chunk) * kConnectionChunk;
    const Index end = std::min(nc, begin + kConnectionChunk);
    std::uint32_t broken = 0, flowed = 0;
    for (Index c = begin; c < end; ++c) {
      // Computed into locals and stored once (zero for an inert, broken or
      // degenerate connection).
      ConnectionBlock block;
      Vec3 force = Vec3::Zero();
      std::uint8_t keep = 1;
      [&] {
        const Index a = con.a[c], b = con.b[c];
        if (obj.inv_mass[a] == 0.0 && obj.inv_mass[b] == 0.0) return;  // inert, as in force_phase
        const Vec3 x = obj.position[a] - obj.position[b];
        const double length = x.norm();
        const double rest = con.rest_length[c];
        const double k = con.stiffness[c];
        const double tension = k * (length - rest);
        if (tension > con.tolerance[c]) {
          keep = 0;
          ++broken;
          return;
        }
        if (!(length > 1e-12)) return;
        const Vec3 n = x * (1.0 / length);
        const Vec3 w = obj.velocity[a] - obj.velocity[b];
        const double w_n = w.dot(n);
        const double damping = con.damping[c];
        const double normal = -tension - damping * w_n;
        Vec3 f = normal * n;
        // Stiffness k g I + k (1 - g) n n^T, and damping b n n^T.
        const double geometric = std::max(0.0, 1.0 - rest / length);
        block.n = n;
        block.s = h2 * k * geometric;
        block.t = h2 * k * (1.0 - geometric) + h * damping;
        const Vec3 k_w = k * geometric * w + k * (1.0 - geometric) * w_n * n;
        if (con.friction[c] > 0.0) {
          // f = -c w_t with c = u |N| / sqrt(|w_t|^2 + s^2), integrated as a
          // viscous force whose coefficient c is frozen at the start of the
          // substep: its block is h c P, P = I - n n^T. The slip then shrinks by
          // 1 / (1 + h c / m) or so and never reverses, so a resting contact
          // stops instead of chattering, and the force stays within u |N|.
          // (The exact derivative, c (P - w_t w_t^T / (|w_t|^2 + s^2)), has
          // almost no stiffness along a fast slip: a large step then overshoots
          // the stop and the slip flips sign every step.)
          const Vec3 w_t = w - w_n * n;
          const double viscous = con.friction[c] * std::fabs(normal) / std::sqrt(w_t.squaredNorm() + slip2);
          f -= viscous * w_t;
          block.s += h * viscous;
          block.t -= h * viscous;
        }
        force = f - h * k_w;
        const Index m = obj.material[a];
        if (m_material_flow[m] > 0.0 && m == obj.material[b] &&
            flow(con.rest_length[c], length, m_material_yield[m], m_material_flow[m], h)) {
          ++flowed;
        }
      }();
      m_conn_block[c] = block;
      m_conn_force[c] = force;
      m_keep[c] = keep;
    }
    m_chunk_broken[static_cast<std::size_t>(chunk)] = broken;
    m_chunk_flowed[static_cast<std::size_t>(chunk)] = flowed;
  });

  // Per object: the right-hand side and the diagonal block.
  const Vec3 g = world.settings.gravity;
  const Floor& floor = world.settings.floor;
  const Vec3 ez = Vec3::UnitZ();
  m_pool.parallel_for(obj.size(), [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      const Vec3& v = obj.velocity[i];
      Vec3 f = obj.mass[i] * g - obj.drag[i] * v;
      Sym3 d;
      d.add_identity(obj.mass[i] + h * obj.drag[i]);
      for (Index k = m_adj_offset[i]; k < m_adj_end[i]; ++k) {
        const Index entry = m_adj[k];
        const Vec3& fc = m_conn_force[entry & kAdjIndexMask];
        if (entry & kAdjSecond) {
          f -= fc;
        } else {
          f += fc;
        }
      }
      m_held[i] = 0;
      if (floor.enabled) {
        const FloorContact fl = floor_contact(floor, obj.position[i], v, obj.radius[i], slip2, h);
        if (fl.law.normal_stiffness > 0.0) m_held[i] = 1;
        f += Vec3(0.0, 0.0, fl.law.force) - h * fl.law.normal_stiffness * v.z() * ez;
        d.add_outer(h2 * fl.law.normal_stiffness + h * fl.law.normal_damping, ez);
        if (fl.law.slide > 0.0) {  // frozen viscous friction, as for connections
          f -= fl.law.slide * fl.slip;
          d.add_identity(h * fl.law.slide);
          d.add_outer(-h * fl.law.slide, ez);
        }
      }
      if (obj.inv_mass[i] != 0.0 && may_touch_any(m_solids, obj, static_cast<Index>(i), v, h)) {
        SolidTouch touches[kMaxTouches];
        m_held[i] = 1;
        const int n = solid_touches(m_solids, obj, static_cast<Index>(i), v, slip2, h, touches);
        for (int k = 0; k < n; ++k) {
          const SolidTouch& t = touches[k];
          // As the floor, with the solid's own motion: the depth changes by
          // -h (v - u).n over the substep.
          f += t.law.force * t.normal - h * t.law.normal_stiffness * t.relative.dot(t.normal) * t.normal;
          d.add_outer(h2 * t.law.normal_stiffness + h * t.law.normal_damping, t.normal);
          if (t.law.slide > 0.0) {
            f -= t.law.slide * t.slip;
            d.add_identity(h * t.law.slide);
            d.add_outer(-h * t.law.slide, t.normal);
          }
        }
      }
      m_rhs[i] = h * f;
      m_diag[i] = d;
    }
  });
  for (const PointSpring& s : world.point_springs) {
    if (s.object >= obj.size() || obj.inv_mass[s.object] == 0.0) continue;
    const Vec3& v = obj.velocity[s.object];
    const Vec3 f = s.stiffness * (s.target - obj.position[s.object]) - s.damping * v;
    m_rhs[s.object] += h * (f - h * s.stiffness * v);
    m_diag[s.object].add_identity(h2 * s.stiffness + h * s.damping);
    m_held[s.object] = 1;
  }
}

void Stepper::label_pieces(const World& world) {
  // The pieces: a union-find over the connections kept, each piece's root
  // its smallest object; pieces are numbered in the order of their roots.
  // Each piece's objects (in object order) and its connections (in
  // connection order) are listed together, so that keep_free_spin sums them
  // piece by piece in the same order as one pass over all objects would.
  const ObjectStore& obj = world.objects;
  const ConnectionStore& con = world.connections;
  const Index n = obj.size();
  const Index nc = con.size();
  std::vector<Index>& parent = m_piece_parent;
  for (Index i = 0; i < n; ++i) {
    parent[i] = i;
    m_piece_movable[i] = obj.inv_mass[i] != 0.0;
  }
  const auto find = [&parent](Index x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (Index c = 0; c < nc; ++c) {
    if (!m_keep[c]) continue;
    const Index a = con.a[c], b = con.b[c];
    if (!m_piece_movable[a] || !m_piece_movable[b]) continue;
    const Index ra = find(a), rb = find(b);
    if (ra != rb) parent[std::max(ra, rb)] = std::min(ra, rb);
  }
  // Numbers (a root comes before the rest of its piece), and member counts.
  Index pieces = 0;
  for (Index i = 0; i < n; ++i) {
    if (!m_piece_movable[i]) {
      m_piece[i] = kNoIndex;
      continue;
    }
    const Index r = find(i);
    if (r == i) {
      m_piece_anchored[pieces] = 0;
      m_piece_member_offset[pieces + 1] = 0;
      m_piece_conn_offset[pieces + 1] = 0;
      m_piece[i] = pieces++;
    } else {
      m_piece[i] = m_piece[r];
    }
    ++m_piece_member_offset[m_piece[i] + 1];
  }
  m_piece_count = pieces;
  Index kept = 0;
  for (Index c = 0; c < nc; ++c) {
    if (!m_keep[c]) continue;
    const Index a = con.a[c], b = con.b[c];
    if (m_piece_movable[a] && m_piece_movable[b]) {
      ++m_piece_conn_offset[m_piece[a] + 1];
      ++kept;
    } else if (m_piece_movable[a] || m_piece_movable[b]) {  // a connection to an immovable object holds its piece
      m_piece_anchored[m_piece[m_piece_movable[a] ? a : b]] = 1;
    }
  }
  m_piece_member_offset[0] = 0;
  m_piece_conn_offset[0] = 0;
  for (Index p = 0; p < pieces; ++p) {
    m_piece_member_offset[p + 1] += m_piece_member_offset[p];
    m_piece_conn_offset[p + 1] += m_piece_conn_offset[p];
  }
  // Filled through cursors (the union-find's array, no longer needed).
  std::vector<Index>& cursor = m_piece_parent;
  for (Index p = 0; p < pieces; ++p) cursor[p] = m_piece_member_offset[p];
  for (Index i = 0; i < n; ++i) {
    if (m_piece[i] != kNoIndex) m_piece_member[cursor[m_piece[i]]++] = i;
  }
  m_piece_conn.resize(kept);  // within the capacity reserved for the connections
  for (Index p = 0; p < pieces; ++p) cursor[p] = m_piece_conn_offset[p];
  for (Index c = 0; c < nc; ++c) {
    if (!m_keep[c]) continue;
    const Index a = con.a[c], b = con.b[c];
    if (m_piece_movable[a] && m_piece_movable[b]) m_piece_conn[cursor[m_piece[a]]++] = c;
  }
}

namespace {

// One free piece's sums through the implicit substep (keep_free_spin).
struct PieceSpin {
  double mass = 0.0;
  double spent = 0.0;            // energy the solve took from it (kinetic + elastic, start - end), J
  Vec3 center = Vec3::Zero();    // sum of m x, then the centre of mass at the start
  Vec3 momentum = Vec3::Zero();  // with the solve's velocities
  Vec3 before = Vec3::Zero();    // angular momentum about the centre at the start of the substep
  Vec3 after = Vec3::Zero();     // the same with the solve's velocities
  Vec3 drag = Vec3::Zero();      // torque of the drag on the solve's velocities
  Vec3 spin_end = Vec3::Zero();  // sum of m r' x v, r' the offsets at the end
  Mat3 coupling = Mat3::Zero();  // how a turn changes the angular momentum (with drag)
  Sym3 inertia_end;              // about the centre at the end: I'
  Sym3 stretch;                  // Q: a turn's elastic energy is at most w . Q w + quartic |w|^4
  double quartic = 0.0;
};

}  // namespace

void Stepper::spin_piece(World& world, double h, Index piece) const {
  const ObjectStore& obj = world.objects;
  const ConnectionStore& con = world.connections;
  const Index* member = m_piece_member.data() + m_piece_member_offset[piece];
  const Index count = m_piece_member_offset[piece + 1] - m_piece_member_offset[piece];
  // Free: touches nothing outside itself, and of two objects or more.
  if (count < 2 || m_piece_anchored[piece]) return;
  for (Index k = 0; k < count; ++k) {
    if (m_held[member[k]]) return;
  }
  PieceSpin s;
  for (Index k = 0; k < count; ++k) {
    const Index i = member[k];
    s.mass += obj.mass[i];
    s.center += obj.mass[i] * obj.position[i];
  }
  s.center /= s.mass;
  std::vector<Vec3>& dv = world.velocity_change;
  // Each object's offset from its piece's centre: r at the start of the
  // substep, r' = r + h (v - V) at its end (V the piece's velocity).
  for (Index k = 0; k < count; ++k) {
    const Index i = member[k];
    s.momentum += obj.mass[i] * (obj.velocity[i] + dv[i]);
  }
  // The energy the solve took from the piece (kinetic and elastic at the
  // start of the substep, less the same at its end), and the bound Q on how
  // much a turn w of the end positions by h w stretches its connections: a
  // connection of length L under tension T turned by the angle t gains about
  // T L t^2 / 2 (at rest length, nothing to second order).
  for (Index k = m_piece_conn_offset[piece]; k < m_piece_conn_offset[piece + 1]; ++k) {
    const Index c = m_piece_conn[k];
    const Index a = con.a[c], b = con.b[c];
    const double kc = con.stiffness[c], rest = con.rest_length[c];
    const Vec3 x = obj.position[a] - obj.position[b];
    const Vec3 x_end = x + h * (obj.velocity[a] + dv[a] - obj.velocity[b] - dv[b]);
    const double length = x_end.norm();
    const double before = x.norm() - rest, after = length - rest;
    s.spent += 0.5 * kc * (before * before - after * after);
    if (after > 0.0 && length > 1e-12) {
      const double t = 0.5 * h * h * kc * after / length;  // (h^2 / 2) T / L
      s.stretch.add_identity(t * length * length);
      s.stretch.add_outer(-t, x_end);
    }
    s.quartic += 0.125 * h * h * h * h * kc * length * length;  // k d^2 / 2 with d <= h^2 |w|^2 L / 2
  }
  for (Index k = 0; k < count; ++k) {
    const Index i = member[k];
    const Vec3 v = obj.velocity[i] + dv[i];
    const Vec3 r = obj.position[i] - s.center;
    const Vec3 r_end = r + h * (v - s.momentum / s.mass);
    s.before += obj.mass[i] * r.cross(obj.velocity[i]);
    s.after += obj.mass[i] * r.cross(v);
    s.drag += obj.drag[i] * r.cross(v);
    s.spin_end += obj.mass[i] * r_end.cross(v);
    s.spent += 0.5 * obj.mass[i] * (obj.velocity[i].squaredNorm() - v.squaredNorm());
    // The turn w adds w x r' to the velocity (about the end positions, so it
    // turns the connections as they are at the end: no first-order
    // stretch); the angular momentum at the end, sum m r x v, gains
    // (m (r . r') I - m r' r^T) w, and the drag's torque h d times the same.
    const double weight = obj.mass[i] + h * obj.drag[i];
    s.coupling += weight * (r.dot(r_end) * Eigen::Matrix3d::Identity() - r_end * r.transpose());
    s.inertia_end.add_identity(obj.mass[i] * r_end.squaredNorm());
    s.inertia_end.add_outer(-obj.mass[i], r_end);
  }
  // The turn w with (coupling) w = the momentum lost; the matrix is singular
  // for a piece on a line (no momentum about that line either): its
  // pseudo-inverse.
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(s.coupling, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Vec3 lost = svd.matrixU().transpose() * (s.before - h * s.drag - s.after);
  const Eigen::Vector3d& sigma = svd.singularValues();
  Vec3 turn = Vec3::Zero();
  for (int k = 0; k < 3; ++k) {
    if (sigma[k] > 1e-9 * sigma[0]) turn[k] = lost[k] / sigma[k];
  }
  turn = svd.matrixV() * turn;
  // At scale u the turn adds u (w . L') + u^2 (w . I' w) / 2 of kinetic
  // energy and at most u^2 (w . Q w) of elastic: no more than the solve took
  // (a vibrating, slowly turning piece would otherwise gain a little each
  // substep, and the step must never add energy).
  const double linear = turn.dot(s.spin_end);
  // (The quartic term k d^2 / 2 of a connection at its rest length is
  // bounded at u = 1 and counted as quadratic: u^4 <= u^2.)
  const double turn2 = turn.squaredNorm();
  const double quadratic =
      turn.dot(s.inertia_end * turn) + 2.0 * turn.dot(s.stretch * turn) + 2.0 * s.quartic * turn2 * turn2;
  const double budget = std::max(0.0, s.spent);
  double scale = 1.0;
  if (linear + 0.5 * quadratic > budget && quadratic > 0.0) {
    scale = (-linear + std::sqrt(std::max(0.0, linear * linear + 2.0 * quadratic * budget))) / quadratic;
    scale = std::clamp(scale, 0.0, 1.0);
  }
  turn *= scale;
  const Vec3 velocity = s.momentum / s.mass;
  for (Index k = 0; k < count; ++k) {
    const Index i = member[k];
    const Vec3 v = obj.velocity[i] + dv[i];
    const Vec3 r_end = obj.position[i] - s.center + h * (v - velocity);
    dv[i] += turn.cross(r_end);
  }
}

void Stepper::keep_free_spin(World& world, double h) {
  // Backward Euler brakes the spin of a free piece by itself: each substep
  // takes the bonds' tension along their directions at its start, which for
  // a turning body has a part against the turn (docs/model.md, "Spin on the
  // implicit step"). A piece that touches nothing outside itself feels only
  // its own connections, gravity and drag, so its angular momentum about its
  // centre of mass changes only by the drag's torque: the solve's velocities
  // get the rigid turn that restores it, as far as the energy the solve took
  // from the piece allows (so the step still never adds energy). Linear
  // momentum is unchanged (the turn is about the centre of mass), and so is
  // every connection's stretching rate.
  //
  // The pieces are labelled again only when the connections changed (the
  // adjacency was rebuilt), some broke this substep or an object became
  // movable or immovable. Each piece's sums run on one worker in object and
  // connection order (spin_piece), pieces shared out among the workers: the
  // results are the same for any thread count.
  const ObjectStore& obj = world.objects;
  const Index n = obj.size();
  const Index conn_chunks = chunk_count(world.connections.size(), kConnectionChunk);
  bool broken = false;
  for (Index c = 0; c < conn_chunks && !broken; ++c) broken = m_chunk_broken[c] != 0;
  bool relabel = broken || m_pieces_version != m_adjacency_version;
  for (Index i = 0; i < n && !relabel; ++i) relabel = m_piece_movable[i] != (obj.inv_mass[i] != 0.0);
  if (relabel) {
    label_pieces(world);
    m_pieces_version = broken ? ~std::uint64_t{0} : m_adjacency_version;
  }
  if (m_piece_count == 0) return;
  // Tasks of about equal work (objects plus connections), each a range of pieces.
  const int tasks = m_pool.thread_count();
  const auto work = [&](Index p) { return m_piece_member_offset[p] + m_piece_conn_offset[p]; };
  const double total = static_cast<double>(work(m_piece_count));
  m_piece_task[0] = 0;
  Index p = 0;
  for (int t = 1; t < tasks; ++t) {
    const double goal = total * t / tasks;
    while (p < m_piece_count && static_cast<double>(work(p)) < goal) ++p;
    m_piece_task[static_cast<std::size_t>(t)] = p;
  }
  m_piece_task[static_cast<std::size_t>(tasks)] = m_piece_count;
  m_pool.run(tasks, [&](int t) {
    for (Index q = m_piece_task[static_cast<std::size_t>(t)]; q < m_piece_task[static_cast<std::size_t>(t) + 1]; ++q) {
      spin_piece(world, h, q);
    }
  });
}

void Stepper::implicit_contact_forces(const World& world, double h) {
  // The contact force each object felt over the substep, at its end: the
  // linearized connection force g_c - C_c (dv_a - dv_b) / h.
  const ObjectStore& obj = world.objects;
  const double inv_h = 1.0 / h;
  m_pool.parallel_for(obj.size(), [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      Vec3 contact = Vec3::Zero();
      for (Index k = m_adj_offset[i]; k < m_adj_end[i]; ++k) {
        const Index entry = m_adj[k];
        if (!(entry & kAdjContact)) continue;
        const Index c = entry & kAdjIndexMask;
        const Vec3 dw = world.velocity_change[i] - world.velocity_change[m_adj_other[k]];  // (dv of this end) - (dv of the other)
        // For this object as a: g - C (dv_a - dv_b)/h; as b: -(g - C (dv_a - dv_b)/h).
        if (entry & kAdjSecond) {
          contact -= m_conn_force[c] + m_conn_block[c] * dw * inv_h;
        } else {
          contact += m_conn_force[c] - m_conn_block[c] * dw * inv_h;
        }
      }
      m_contact_force[i] = contact;
      m_force[i] = obj.mass[i] * world.velocity_change[i] * inv_h;  // the mean force of the substep
    }
  });
}

void Stepper::solid_reactions(const World& world, double h, bool implicit) {
  // What the material pushes each solid with over the substep: the negated
  // sum of the solid's contact forces on the objects, in object order (one
  // thread, so the sum does not depend on the thread count). For the
  // implicit step, at the substep's end: g - C dv / h, as for connections.
  m_solid_force.assign(m_solids.size(), Vec3::Zero());
  if (m_solids.empty()) return;
  const ObjectStore& obj = world.objects;
  const double slip2 = world.settings.slip_velocity * world.settings.slip_velocity;
  for (Index i = 0; i < obj.size(); ++i) {
    if (obj.inv_mass[i] == 0.0 || !may_touch_any(m_solids, obj, i, obj.velocity[i], implicit ? h : 0.0)) continue;
    SolidTouch touches[kMaxTouches];
    const int n = solid_touches(m_solids, obj, i, obj.velocity[i], slip2, implicit ? h : 0.0, touches);
    for (int j = 0; j < n; ++j) {
      SolidTouch& t = touches[j];
      std::size_t k = 0;
      while (m_solids[k].group != t.group) ++k;
      Vec3 f;
      if (implicit) {
        const Vec3& dv = world.velocity_change[i];
        const double k_n = t.law.normal_stiffness, dv_n = dv.dot(t.normal);
        f = t.law.force * t.normal - h * k_n * t.relative.dot(t.normal) * t.normal - t.law.slide * t.slip -
            (h * k_n + t.law.normal_damping) * dv_n * t.normal - t.law.slide * (dv - dv_n * t.normal);
      } else {
        t.law.slide = std::min(t.law.slide, obj.mass[i] / h);
        f = t.law.force * t.normal - t.law.slide * t.slip;
      }
      m_solid_force[k] -= f;
    }
  }
}

Vec3 Stepper::solid_force(Index group) const {
  for (std::size_t k = 0; k < m_solids.size(); ++k) {
    if (m_solids[k].group == group) return k < m_solid_force.size() ? m_solid_force[k] : Vec3::Zero();
  }
  return Vec3::Zero();
}

bool Stepper::integrate_phase(World& world, double h, bool implicit) {
  ObjectStore& obj = world.objects;
  const bool symplectic = world.settings.integrator == Integrator::kSymplecticEuler;
  const Index n = obj.size();
  const Index chunks = chunk_count(n, BlockCG::kChunk);
  // The explicit force phase may have done the pass already (force_phase).
  const bool done = !implicit && m_integrated;
  m_integrated = false;
  if (!done) {
    m_pool.run(static_cast<int>(chunks), [&](int chunk) {
      const Index begin = static_cast<Index>(chunk) * BlockCG::kChunk;
      const Index end = std::min(n, begin + BlockCG::kChunk);
      ChunkIntegration sums;
      for (Index i = begin; i < end; ++i) {
        integrate_object(obj, i, h, implicit, symplectic, m_force[i],
                         implicit ? world.velocity_change[i] : m_force[i], sums);
      }
      m_chunk_diverged[static_cast<std::size_t>(chunk)] = sums.first_bad;
      m_chunk_value[static_cast<std::size_t>(chunk)] = sums.kinetic;
      m_chunk_travel[static_cast<std::size_t>(chunk)] = sums.travel;
      m_chunk_farthest[static_cast<std::size_t>(chunk)] = sums.farthest;
    });
  }
  m_diverged_object = kNoIndex;
  for (Index c = 0; c < chunks; ++c) {
    if (m_chunk_diverged[c] != kNoIndex) {
      m_diverged_object = m_chunk_diverged[c];
      m_diverged_reason = "a position or velocity is no longer finite";
      return false;
    }
  }
  if (!implicit) {
    // A free object that jumped by more than two radii in one step: the step
    // is far too long for this motion (contacts can no longer be found), the
    // first sign of a step above the stability bound.
    double travel = 0.0;
    for (Index c = 0; c < chunks; ++c) {
      if (m_chunk_travel[c] > travel) {
        travel = m_chunk_travel[c];
        m_diverged_object = m_chunk_farthest[c];
      }
    }
    if (travel > 2.0) {
      char line[160];
      std::snprintf(line, sizeof line, "an object moved %.3g radii in one step", travel);
      m_diverged_reason = line;
      return false;
    }
    m_diverged_object = kNoIndex;
    // Sums in chunk order: the same whatever the thread count.
    double energy = 0.0;
    for (Index c = 0; c < chunks; ++c) energy += m_chunk_value[c];
    const Index conn_chunks = chunk_count(static_cast<Index>(m_keep.size()), kConnectionChunk);
    for (Index c = 0; c < conn_chunks; ++c) energy += m_chunk_elastic[c];
    if (energy_runs_away(energy)) {
      m_diverged_reason = "the energy grows without bound (x1.5 or more in each of the last 8 steps)";
      return false;
    }
  }
  return true;
}

bool Stepper::energy_runs_away(double energy) {
  // An explicit step above the stability limit makes the energy grow
  // geometrically, by (w h)^2 or so a step; physical motion grows it
  // polynomially, with ratios that fall toward 1 (a fall from rest, a new
  // contact pressed further). Eight steps in a row of 1.5x or more is the
  // first; values overflow long after.
  constexpr double kGrowth = 1.5;
  constexpr int kSteps = 8;
  const bool grew = m_last_energy > 0.0 && energy > kGrowth * m_last_energy;
  m_growth_steps = grew ? m_growth_steps + 1 : 0;
  m_last_energy = energy;
  return m_growth_steps >= kSteps;
}

void Stepper::remove_broken(World& world) {
  std::uint64_t broken = 0, flowed = 0;
  const Index chunks = chunk_count(static_cast<Index>(m_keep.size()), kConnectionChunk);
  for (Index c = 0; c < chunks; ++c) {
    broken += m_chunk_broken[c];
    flowed += m_chunk_flowed[c];
  }
  m_counters.flowed += flowed;
  if (broken == 0) return;
  // The broken connections and their objects, from the chunks that broke
  // some, before the compaction renumbers the rest.
  const ConnectionStore& con = world.connections;
  m_removed.clear();
  m_removed_ends.clear();
  for (Index chunk = 0; chunk < chunks; ++chunk) {
    if (m_chunk_broken[chunk] == 0) continue;
    const Index begin = chunk * kConnectionChunk;
    const Index end = std::min(static_cast<Index>(m_keep.size()), begin + kConnectionChunk);
    for (Index c = begin; c < end; ++c) {
      if (m_keep[c]) continue;
      m_removed.push_back(c);
      m_removed_ends.push_back(con.a[c]);
      m_removed_ends.push_back(con.b[c]);
    }
  }
  world.connections.compact(std::span<const Index>(m_removed));
  m_counters.broken += broken;
  if (m_adjacency_valid) remove_from_adjacency();
}

double Stepper::object_step_bound(const World& world, Index i) const {
  // The symplectic bound of auto_time_step for one object, from its
  // connections as they are now (docs/model.md, "Automatic time step").
  const ConnectionStore& con = world.connections;
  if (world.objects.inv_mass[i] == 0.0) return std::numeric_limits<double>::infinity();
  double k = 0.0, b = 0.0;
  for (Index e = m_adj_offset[i]; e < m_adj_end[i]; ++e) {
    const Index c = m_adj[e] & kAdjIndexMask;
    k += con.stiffness[c];
    b += con.damping[c];
  }
  return object_stability_limit(world, i, k, b, m_solids);
}

void Stepper::lower_step_for_new_contacts(const World& world) {
  // The auto step was computed for the connections of the first step; new
  // contacts stiffen their objects (a light sphere pinched between two stiff
  // ones gets two), so each object a new contact touches is bounded again.
  if (world.settings.dt > 0.0 || m_dt <= 0.0) return;
  double limit = m_dt / world.settings.dt_safety;
  for (const SpherePair& pair : m_new_contacts) {
    limit = std::min(limit, object_step_bound(world, pair.first));
    limit = std::min(limit, object_step_bound(world, pair.second));
  }
  // Only a real drop counts: a bound that rounds to the same step leaves it,
  // so that worlds equal up to rounding (or a unit change) keep equal steps.
  const double lowered = world.settings.dt_safety * limit;
  if (lowered < m_dt * (1.0 - 1e-9)) m_dt = lowered;
}

int Stepper::substep_count(const World& world, double dt) {
  // Bound each substep's relative travel of whatever can meet within the step
  // (pairs not joined, an object and the floor or a solid) to
  // settings.max_travel of their radii, so that a new contact is seen with
  // bounded overlap and a fast tool or a falling piece cannot pass through a
  // layer of objects between two vicinity phases (substep_bound.h).
  find_solids(world, m_box_groups, m_solids, m_solid_scratch);
  const double rate = m_substep_bound.rate(world, dt, m_solids, m_pool);
  constexpr int kMaxSubsteps = 64;
  const double needed = std::ceil(rate * dt / world.settings.max_travel);
  const int travel = needed > 1.0 ? static_cast<int>(std::min(needed, double{kMaxSubsteps})) : 1;
  return std::min(kMaxSubsteps, std::max(world.settings.substeps, 1) * travel);
}

bool Stepper::substep(World& world, double& h, bool implicit) {
  prepare(world);
  Clock::time_point t = Clock::now();
  vicinity_phase(world);
  if (!implicit) {
    // The explicit step is taken after the contacts it must stay stable with.
    if (!m_new_contacts.empty()) lower_step_for_new_contacts(world);
    h = time_step(world);
  }
  m_profile.vicinity += seconds_since(t);

  t = Clock::now();
  find_solids(world, m_box_groups, m_solids, m_solid_scratch);
  if (implicit) {
    implicit_force_phase(world, h);
    m_profile.forces += seconds_since(t);
    t = Clock::now();
    BlockSystem system;
    system.object_count = world.objects.size();
    system.connection_count = world.connections.size();
    system.a = world.connections.a.data();
    system.b = world.connections.b.data();
    system.connection_block = m_conn_block.data();
    system.diagonal = m_diag.data();
    system.inv_mass = world.objects.inv_mass.data();
    system.adj_offset = m_adj_offset.data();
    system.adj_end = m_adj_end.data();
    system.adj = m_adj.data();
    system.rhs = m_rhs.data();
    system.position = world.objects.position.data();
    system.position = world.objects.position.data();
    m_last_solve = m_cg.solve(m_pool, system, world.velocity_change, world.settings.solver_tolerance,
                              world.settings.solver_iterations, &world.coarse);
    m_counters.cg_iterations += static_cast<std::uint64_t>(m_last_solve.iterations);
    if (!m_last_solve.converged) ++m_counters.unconverged;
    if (m_last_solve.coarse_built) ++m_counters.coarse_builds;
    keep_free_spin(world, h);
    implicit_contact_forces(world, h);
    solid_reactions(world, h, true);
    m_profile.solve += seconds_since(t);
  } else {
    force_phase(world, h);
    solid_reactions(world, h, false);
    m_profile.forces += seconds_since(t);
  }

  t = Clock::now();
  const bool ok = integrate_phase(world, h, implicit);
  remove_broken(world);
  m_profile.integrate += seconds_since(t);
  m_connections_seen = world.connections.size();
  ++m_counters.substeps;
  return ok;
}

StepStatus Stepper::step(World& world) {
  const Clock::time_point start = Clock::now();
  prepare(world);
  const bool implicit = world.settings.integrator == Integrator::kImplicitEuler;
  double dt = time_step(world);
  m_diverged_reason.clear();
  const int substeps = implicit ? substep_count(world, dt) : 1;
  double h = dt / substeps;
  bool ok = true;
  for (int s = 0; s < substeps && ok; ++s) ok = substep(world, h, implicit);
  if (!implicit) dt = h;  // lowered by new contacts, perhaps
  m_last_dt = dt;
  world.time += dt;
  ++world.step_count;
  ++m_counters.steps;
  m_profile.total += seconds_since(start);
  return ok ? StepStatus::kOk : StepStatus::kDiverged;
}

std::string step_report(const StepProfile& p, const StepCounters& c, bool implicit) {
  if (c.steps == 0) return {};
  const double steps = static_cast<double>(c.steps);
  char line[320];
  std::snprintf(line, sizeof line, "phase ms/step: vicinity %.4f  forces %.4f  solve %.4f  integrate %.4f  total %.4f\n",
                1e3 * p.vicinity / steps, 1e3 * p.forces / steps, 1e3 * p.solve / steps, 1e3 * p.integrate / steps,
                1e3 * p.total / steps);
  std::string out = line;
  std::snprintf(line, sizeof line, "vicinity: trees built in %llu of %llu phases; adjacency laid out %llu times\n",
                static_cast<unsigned long long>(c.tree_builds), static_cast<unsigned long long>(c.substeps),
                static_cast<unsigned long long>(c.adjacency_builds));
  out += line;
  if (implicit) {
    std::snprintf(line, sizeof line,
                  "substeps: %llu (%.3g a step)  CG iterations: %.3g a substep  capped: %llu substeps  coarse builds: %llu\n",
                  static_cast<unsigned long long>(c.substeps), static_cast<double>(c.substeps) / steps,
                  c.substeps ? static_cast<double>(c.cg_iterations) / static_cast<double>(c.substeps) : 0.0,
                  static_cast<unsigned long long>(c.unconverged), static_cast<unsigned long long>(c.coarse_builds));
    out += line;
  }
  return out;
}

}  // namespace sculpt
