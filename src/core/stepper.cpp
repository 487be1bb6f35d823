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

#include <algorithm>
#include <chrono>
#include <cmath>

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

// An adjacency entry is a connection index with two flag bits: the object is
// the connection's b (it receives the negated force), and the connection is a
// contact. Connection indices stay below 2^30.
constexpr Index kAdjSecond = Index{1} << 31;
constexpr Index kAdjContact = Index{1} << 30;
constexpr Index kAdjIndexMask = kAdjContact - 1;

// Fewer connections than this: the adjacency is rebuilt on one thread.
constexpr std::size_t kParallelAdjacencyMinimum = 8192;

}  // namespace

Stepper::Stepper(int thread_count, PairSchedule schedule)
    : m_pool(std::max(thread_count, 1)), m_search(m_pool), m_schedule(schedule) {
  m_part_new.resize(static_cast<std::size_t>(m_pool.thread_count()));
  m_part_count.resize(static_cast<std::size_t>(m_pool.thread_count()));
  m_part_diverged.resize(static_cast<std::size_t>(m_pool.thread_count()));
  m_part_broken.resize(static_cast<std::size_t>(m_pool.thread_count()));
}

Stepper::~Stepper() = default;

void Stepper::reset() {
  m_adjacency_valid = false;
  m_objects_seen = kNoIndex;
  m_connections_seen = kNoIndex;
  m_dt = 0.0;
}

double Stepper::time_step(const World& world) {
  if (world.settings.dt > 0.0) return world.settings.dt;
  if (m_dt <= 0.0) m_dt = auto_time_step(world);
  return m_dt;
}

void Stepper::prepare(World& world) {
  const Index n = world.objects.size();
  if (n != m_objects_seen) {
    m_force.assign(n, Vec3::Zero());
    m_contact_force.assign(n, Vec3::Zero());
    m_adj_offset.assign(static_cast<std::size_t>(n) + 1, 0);
    for (auto& count : m_part_count) count.assign(n, 0);
    // Touching pairs per object stay near the 6 face neighbours of a lattice
    // (12 at the densest packing); room for 8 each, and for a new contact on
    // every object in one step, before the step has to grow them.
    if (m_new_contacts.capacity() < n) m_new_contacts.reserve(n);
    const std::size_t per_part = n / m_part_new.size() + 1024;
    for (auto& part : m_part_new) {
      if (part.capacity() < per_part) part.reserve(per_part);
    }
    m_objects_seen = n;
    m_adjacency_valid = false;
  }
  if (world.connections.size() != m_connections_seen) m_adjacency_valid = false;
  // Reserve every per-connection buffer with headroom for contacts, so the
  // step does not allocate once warmed up.
  const std::size_t want = static_cast<std::size_t>(
      static_cast<double>(world.connections.size()) * (1.0 + kConnectionHeadroom)) + kConnectionSlack;
  if (world.connections.a.capacity() < world.connections.size() + kConnectionSlack / 4) {
    world.connections.reserve(want);
  }
  const std::size_t cap = world.connections.a.capacity();
  if (m_conn_force.capacity() < cap) m_conn_force.reserve(cap);
  if (m_keep.capacity() < cap) m_keep.reserve(cap);
  if (m_adj.capacity() < 2 * cap) {
    m_adj.reserve(2 * cap);
    m_adj_other.reserve(2 * cap);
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
  // Offsets, and each part's first slot per object (its counts become cursors).
  Index total = 0;
  for (Index i = 0; i < n; ++i) {
    m_adj_offset[i] = total;
    for (int p = 0; p < parts; ++p) {
      Index& slot = m_part_count[static_cast<std::size_t>(p)][i];
      const Index k = slot;
      slot = total;
      total += k;
    }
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
  m_adjacency_valid = true;
}

bool Stepper::connected(Index i, Index j) const {
  // Every entry is compared, without an early exit: the loop vectorizes and
  // has no branch to mispredict (an object has ~26 connections).
  const Index* other = m_adj_other.data() + m_adj_offset[i];
  const Index count = m_adj_offset[i + 1] - m_adj_offset[i];
  unsigned hit = 0;
  for (Index k = 0; k < count; ++k) hit |= static_cast<unsigned>(other[k] == j);
  return hit != 0;
}

void Stepper::vicinity_phase(World& world) {
  ObjectStore& obj = world.objects;
  if (!m_adjacency_valid) rebuild_adjacency(world);

  // All intersecting pairs, in one list per worker.
  PairSearchSettings search;
  search.tree = SphereTreeParams{split_rule_of(world.settings.vicinity), world.settings.leaf_size, 64};
  search.brute = world.settings.vicinity == VicinityMethod::kBrute;
  search.schedule = m_schedule;
  m_search.set_settings(search);
  m_search.find(obj.position, obj.radius);
  m_counters.pairs = m_search.pair_count();

  // New contacts: touching, not joined yet, not both immovable, not one
  // rigid group. Each list is filtered into its own output (in parallel).
  m_pool.run(m_search.worker_count(), [&](int list) {
    std::vector<SpherePair>& out = m_part_new[static_cast<std::size_t>(list)];
    out.clear();
    for (const SpherePair& pair : m_search.worker_pairs(list)) {
      const Index i = pair.first, j = pair.second;
      if (obj.inv_mass[i] == 0.0 && obj.inv_mass[j] == 0.0) continue;
      if (obj.group[i] != kNoGroup && obj.group[i] == obj.group[j]) continue;
      if (connected(i, j)) continue;
      out.push_back(pair);
    }
  });
  m_new_contacts.clear();
  for (const auto& part : m_part_new) m_new_contacts.insert(m_new_contacts.end(), part.begin(), part.end());
  if (m_new_contacts.empty()) return;

  // Appended in sorted pair order, so the connection order does not depend
  // on which worker found which pair.
  std::sort(m_new_contacts.begin(), m_new_contacts.end());
  for (const SpherePair& pair : m_new_contacts) {
    const ContactParameters p = combine_contact(obj, pair.first, pair.second);
    world.connections.add(pair.first, pair.second, p.rest_length, p.stiffness, p.damping,
                          p.friction, p.tolerance, ConnectionKind::kContact);
  }
  m_counters.created += m_new_contacts.size();
  rebuild_adjacency(world);
}

void Stepper::force_phase(const World& world) {
  const ObjectStore& obj = world.objects;
  const ConnectionStore& con = world.connections;
  const Index nc = con.size();
  m_conn_force.resize(nc);
  m_keep.resize(nc);
  const double slip2 = world.settings.slip_velocity * world.settings.slip_velocity;

  // Per connection: the force on object a (b receives its negative).
  m_pool.run(m_pool.thread_count(), [&](int part) {
    const std::size_t parts = static_cast<std::size_t>(m_pool.thread_count());
    const Index begin = static_cast<Index>(nc * static_cast<std::size_t>(part) / parts);
    const Index end = static_cast<Index>(nc * static_cast<std::size_t>(part + 1) / parts);
    std::uint32_t broken = 0;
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
      const double tension = con.stiffness[c] * (length - con.rest_length[c]);
      if (tension > con.tolerance[c]) {  // fracture: the bond lets go now
        m_keep[c] = 0;
        m_conn_force[c].setZero();
        ++broken;
        continue;
      }
      m_keep[c] = 1;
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
        // below the slip velocity so that it fades instead of chattering.
        const Vec3 w_t = w - w_n * n;
        const double scale = con.friction[c] * std::fabs(normal) / std::sqrt(w_t.squaredNorm() + slip2);
        f -= scale * w_t;
      }
      m_conn_force[c] = f;
    }
    m_part_broken[static_cast<std::size_t>(part)] = broken;
  });

  // Per object: gather in ascending connection order (fixed, thread-independent).
  const Vec3 g = world.settings.gravity;
  m_pool.parallel_for(obj.size(), [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      Vec3 f = obj.mass[i] * g - obj.drag[i] * obj.velocity[i];
      Vec3 contact = Vec3::Zero();
      for (Index k = m_adj_offset[i]; k < m_adj_offset[i + 1]; ++k) {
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
      m_force[i] = f;
      m_contact_force[i] = contact;
    }
  });
  // Point springs (picking), in list order: a handful at most.
  for (const PointSpring& s : world.point_springs) {
    if (s.object >= obj.size() || obj.inv_mass[s.object] == 0.0) continue;
    m_force[s.object] += s.stiffness * (s.target - obj.position[s.object]) - s.damping * obj.velocity[s.object];
  }
}

bool Stepper::integrate_phase(World& world, double dt) {
  ObjectStore& obj = world.objects;
  const bool symplectic = world.settings.integrator == Integrator::kSymplecticEuler;
  const std::size_t parts = static_cast<std::size_t>(m_pool.thread_count());
  const std::size_t n = obj.size();
  m_pool.run(m_pool.thread_count(), [&](int part) {
    const std::size_t begin = n * static_cast<std::size_t>(part) / parts;
    const std::size_t end = n * static_cast<std::size_t>(part + 1) / parts;
    Index first_bad = kNoIndex;
    for (std::size_t i = begin; i < end; ++i) {
      // Fixed and kinematic objects (inverse mass 0) move with their
      // prescribed velocity, which is zero for fixed ones.
      const Vec3 a = m_force[i] * obj.inv_mass[i];
      Vec3 v = obj.velocity[i];
      Vec3 p = obj.position[i];
      if (symplectic) {
        v += dt * a;
        p += dt * v;
      } else {
        p += dt * v;
        v += dt * a;
      }
      if (!(v.allFinite() && p.allFinite())) {
        if (first_bad == kNoIndex) first_bad = static_cast<Index>(i);
        continue;  // keep the old, finite state
      }
      obj.velocity[i] = v;
      obj.position[i] = p;
    }
    m_part_diverged[static_cast<std::size_t>(part)] = first_bad;
  });
  m_diverged_object = kNoIndex;
  for (Index bad : m_part_diverged) {
    if (bad != kNoIndex) {
      m_diverged_object = bad;
      break;
    }
  }
  return m_diverged_object == kNoIndex;
}

void Stepper::remove_broken(World& world) {
  std::uint64_t broken = 0;
  for (std::uint32_t b : m_part_broken) broken += b;
  if (broken == 0) return;
  world.connections.compact(m_keep);
  m_counters.broken += broken;
  m_adjacency_valid = false;
}

StepStatus Stepper::step(World& world) {
  const Clock::time_point start = Clock::now();
  prepare(world);
  const double dt = time_step(world);
  m_last_dt = dt;

  Clock::time_point t = Clock::now();
  vicinity_phase(world);
  m_profile.vicinity += seconds_since(t);

  t = Clock::now();
  force_phase(world);
  m_profile.forces += seconds_since(t);

  t = Clock::now();
  const bool finite = integrate_phase(world, dt);
  remove_broken(world);
  m_profile.integrate += seconds_since(t);

  m_connections_seen = world.connections.size();
  world.time += dt;
  ++world.step_count;
  ++m_counters.steps;
  m_profile.total += seconds_since(start);
  return finite ? StepStatus::kOk : StepStatus::kDiverged;
}

}  // namespace sculpt
