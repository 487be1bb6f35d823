// The substeps of the implicit step from relative motion (substep_bound.h).
#include <sculpt/solids.h>
#include <sculpt/substep_bound.h>
#include <sculpt/worker_pool.h>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <limits>

namespace sculpt {

namespace {

// Consecutive objects that are not in an aggregate are grouped in runs of at
// most this many, cut where the kind (movable or not, rigid group) changes or
// where two neighbours in index order lie farther apart than kRunGap times
// their radii together (a block's objects are numbered row by row).
constexpr Index kRunLength = 32;
constexpr double kRunGap = 4.0;
// Clusters fitted by one task, and pairs judged by one task.
constexpr Index kClusterChunk = 64;
constexpr Index kObjectChunk = 4096;
constexpr std::size_t kPairChunk = 2048;
// A movable cluster turns by at most this angle a substep, rad: backward
// Euler's linear position update inflates a turning piece by (w h)^2 / 2 of
// its size every substep, and keep_free_spin can give back the spin that
// costs only while that stays small (docs/model.md, "Spin on the implicit
// step"; plastic_test's spinning cube keeps 99% of the drag's share at 0.1).
constexpr double kMaxTurn = 0.1;
// Candidate pairs room is made for, per object.
constexpr std::size_t kPairsPerObject = 4;

Index chunks_of(Index n, Index chunk) { return (n + chunk - 1) / chunk; }

// Whether the sphere (p, r) moving at v relative to solid s for dt can reach
// the solid's box (the bounds it sweeps overlap the box).
bool may_reach(const Solid& s, const Vec3& p, double r, const Vec3& v, double dt) {
  for (int a = 0; a < 3; ++a) {
    const double move = dt * (v[a] - s.velocity[a]);
    if (p[a] + r + std::max(move, 0.0) < s.box.min[a] || p[a] - r + std::min(move, 0.0) > s.box.max[a]) return false;
  }
  return true;
}

}  // namespace

void SubstepBound::make_clusters(const World& world) {
  const ObjectStore& obj = world.objects;
  const Index n = obj.size();
  m_cluster_of.resize(static_cast<std::size_t>(n));
  // The coarse level's aggregates, where it belongs to this world.
  std::int32_t count = 0;
  const bool coarse = static_cast<Index>(world.coarse.aggregate.size()) == n;
  for (Index i = 0; i < n; ++i) {
    const std::int32_t a = coarse ? world.coarse.aggregate[static_cast<std::size_t>(i)] : -1;
    m_cluster_of[static_cast<std::size_t>(i)] = a;
    count = std::max(count, a + 1);
  }
  // Runs of the rest.
  Index run = 0;
  Index last = kNoIndex;
  for (Index i = 0; i < n; ++i) {
    if (m_cluster_of[static_cast<std::size_t>(i)] >= 0) continue;
    bool same = last != kNoIndex && run < kRunLength && last + 1 == i;
    if (same) {
      same = (obj.inv_mass[i] == 0.0) == (obj.inv_mass[last] == 0.0) && obj.group[i] == obj.group[last] &&
             (obj.position[i] - obj.position[last]).norm() <= kRunGap * (obj.radius[i] + obj.radius[last]);
    }
    if (!same) {
      ++count;
      run = 0;
    }
    m_cluster_of[static_cast<std::size_t>(i)] = count - 1;
    ++run;
    last = i;
  }
  // Members by cluster (a counting sort, in object order within each).
  const std::size_t clusters = static_cast<std::size_t>(count);
  m_offset.assign(clusters + 1, 0);
  for (Index i = 0; i < n; ++i) ++m_offset[static_cast<std::size_t>(m_cluster_of[static_cast<std::size_t>(i)]) + 1];
  for (std::size_t k = 0; k < clusters; ++k) m_offset[k + 1] += m_offset[k];
  m_cursor.assign(m_offset.begin(), m_offset.end() - 1);
  m_members.resize(static_cast<std::size_t>(n));
  for (Index i = 0; i < n; ++i) m_members[static_cast<std::size_t>(m_cursor[static_cast<std::size_t>(m_cluster_of[static_cast<std::size_t>(i)])]++)] = i;
  m_clusters.resize(clusters);
}

void SubstepBound::fit(const World& world, double dt, const std::vector<Solid>& solids, Index k) {
  const ObjectStore& obj = world.objects;
  Cluster& c = m_clusters[static_cast<std::size_t>(k)];
  c = Cluster{};
  bool tool = false;
  const Index begin = m_offset[static_cast<std::size_t>(k)], end = m_offset[static_cast<std::size_t>(k) + 1];
  if (begin == end) {
    c.immovable = true;  // empty: never counted
    return;
  }
  // The centre and the mean velocity (equal weights: any fit is a valid
  // reference, the deviations make up for it).
  Vec3 p_sum = Vec3::Zero(), v_sum = Vec3::Zero();
  bool immovable = true;
  double min_radius = std::numeric_limits<double>::infinity();
  for (Index e = begin; e < end; ++e) {
    const Index i = m_members[static_cast<std::size_t>(e)];
    p_sum += obj.position[i];
    v_sum += obj.velocity[i];
    immovable = immovable && obj.inv_mass[i] == 0.0;
    min_radius = std::min(min_radius, obj.radius[i]);
  }
  const double count = static_cast<double>(end - begin);
  c.centre = p_sum / count;
  c.velocity = v_sum / count;
  c.immovable = immovable;
  c.min_radius = min_radius;
  // The angular velocity of the least-squares rigid fit: I w = L.
  if (end - begin > 1) {
    Mat3 inertia = Mat3::Zero();
    Vec3 momentum = Vec3::Zero();
    for (Index e = begin; e < end; ++e) {
      const Index i = m_members[static_cast<std::size_t>(e)];
      const Vec3 r = obj.position[i] - c.centre;
      momentum += r.cross(obj.velocity[i] - c.velocity);
      inertia -= r * r.transpose();
      inertia.diagonal().array() += r.squaredNorm();
    }
    const double trace = inertia.trace();
    if (trace > 0.0) {
      inertia.diagonal().array() += 1e-9 * trace;  // collinear objects: no spin about their line
      const Vec3 spin = inertia.ldlt().solve(momentum);
      if (spin.allFinite()) c.spin = spin;
    }
  }
  // Deviations, extent; and per object, the floor and the solids.
  const Floor& floor = world.settings.floor;
  double deviation = 0.0, reach = 0.0, bound = 0.0, rate = 0.0;
  for (Index e = begin; e < end; ++e) {
    const Index i = m_members[static_cast<std::size_t>(e)];
    const Vec3& p = obj.position[i];
    const Vec3& v = obj.velocity[i];
    const double r = obj.radius[i];
    const Vec3 offset = p - c.centre;
    deviation = std::max(deviation, (v - c.velocity - c.spin.cross(offset)).norm());
    const double distance = offset.norm();
    reach = std::max(reach, distance);
    bound = std::max(bound, distance + r);
    if (obj.inv_mass[i] == 0.0) continue;
    if (floor.enabled) {
      // Towards the floor: its downward speed, if it can reach the floor.
      const double approach = std::max(0.0, -v.z());
      if (p.z() - r - floor.height <= approach * dt) rate = std::max(rate, approach / r);
    }
    for (const Solid& s : solids) {
      if (s.group == obj.group[i]) continue;
      if (may_reach(s, p, r, v, dt)) {
        rate = std::max(rate, (v - s.velocity).norm() / r);
        tool = true;
      }
    }
  }
  c.tool = tool;
  c.deviation = deviation;
  c.reach = reach;
  c.bound_radius = bound;
  c.speed = c.velocity.norm() + c.spin.norm() * reach + deviation;
  // Within the cluster, two objects approach at most at 2 dev; allowed:
  // twice the smallest radius. Immovable objects never touch each other.
  // A movable cluster turns at most kMaxTurn a substep (in units of
  // max_travel, as every other rate here).
  if (!immovable) rate = std::max(rate, c.spin.norm() * world.settings.max_travel / kMaxTurn);
  c.object_rate = rate;
  if (!immovable) c.self_rate = deviation / min_radius;
}

void SubstepBound::reserve(const World& world) {
  // Room for the most clusters there can be (one an object) and for far more
  // candidate pairs than a lattice's aggregates have (a dozen or so each),
  // made when the object count changes, so that a new coarse level (other
  // aggregates) or pieces crowding together do not allocate in a step.
  const Index n = world.objects.size();
  if (n == m_objects_seen) return;
  m_objects_seen = n;
  const std::size_t objects = static_cast<std::size_t>(n);
  const std::size_t pairs = kPairsPerObject * objects;
  m_cluster_of.reserve(objects);
  m_offset.reserve(objects + 1);
  m_members.reserve(objects);
  m_cursor.reserve(objects);
  m_clusters.reserve(objects);
  m_tree_centre.reserve(objects);
  m_tree_radius.reserve(objects);
  m_chunk_rate.reserve(static_cast<std::size_t>(chunks_of(n, kClusterChunk)) + pairs / kPairChunk + 2);
  m_chunk_object.reserve(static_cast<std::size_t>(chunks_of(n, kClusterChunk)) + 1);
  m_chunk_absolute.reserve(static_cast<std::size_t>(chunks_of(n, kObjectChunk)) + 1);
  m_chunk_tool.reserve(pairs / kPairChunk + 2);
  m_chunk_count.reserve(pairs / kPairChunk + static_cast<std::size_t>(chunks_of(n, kClusterChunk)) + 2);
  m_pairs.reserve(pairs);
  // The tree's buffers, as for one sphere an object.
  m_tree.build(world.objects.position, world.objects.radius);
}

double SubstepBound::rate(const World& world, double dt, const std::vector<Solid>& solids, WorkerPool& pool) {
  m_stats = SubstepBoundStats{};
  if (world.objects.size() == 0 || !(dt > 0.0)) return 0.0;
  reserve(world);
  // The per-object rule (no object travels more than max_travel of its own
  // radius) bounds every relative travel too, so more than it asks is never
  // needed: where the clusters' bound is looser (material squeezed, its
  // aggregates far from rigid) the step takes what that rule takes. And
  // when it asks for one substep, that is the answer (a world at rest, a
  // tool moving slowly), at the cost of one pass over the objects.
  const ObjectStore& obj = world.objects;
  const Index n = obj.size();
  const Index object_chunks = chunks_of(n, kObjectChunk);
  m_chunk_absolute.resize(static_cast<std::size_t>(object_chunks));
  pool.run(static_cast<int>(object_chunks), [&](int chunk) {
    const Index begin = static_cast<Index>(chunk) * kObjectChunk;
    const Index end = std::min(n, begin + kObjectChunk);
    double rate = 0.0;
    for (Index i = begin; i < end; ++i) rate = std::max(rate, obj.velocity[i].norm() / obj.radius[i]);
    m_chunk_absolute[static_cast<std::size_t>(chunk)] = rate;
  });
  for (Index c = 0; c < object_chunks; ++c)
    m_stats.absolute_rate = std::max(m_stats.absolute_rate, m_chunk_absolute[static_cast<std::size_t>(c)]);
  if (m_stats.absolute_rate * dt <= world.settings.max_travel) return m_stats.absolute_rate;

  make_clusters(world);
  const Index clusters = static_cast<Index>(m_clusters.size());
  m_stats.clusters = clusters;

  // Fit each cluster (one task a chunk of clusters) and gather the largest
  // per-object and within-cluster rates.
  const Index chunks = chunks_of(clusters, kClusterChunk);
  m_chunk_rate.resize(static_cast<std::size_t>(chunks));
  m_chunk_object.resize(static_cast<std::size_t>(chunks));
  if (m_chunk_count.size() < static_cast<std::size_t>(chunks)) m_chunk_count.resize(static_cast<std::size_t>(chunks));
  pool.run(static_cast<int>(chunks), [&](int chunk) {
    const Index begin = static_cast<Index>(chunk) * kClusterChunk;
    const Index end = std::min(clusters, begin + kClusterChunk);
    double self = 0.0, object = 0.0;
    Index tools = 0;
    for (Index k = begin; k < end; ++k) {
      fit(world, dt, solids, k);
      const Cluster& c = m_clusters[static_cast<std::size_t>(k)];
      self = std::max(self, c.self_rate);
      object = std::max(object, c.object_rate);
      tools += c.tool;
    }
    m_chunk_rate[static_cast<std::size_t>(chunk)] = self;
    m_chunk_object[static_cast<std::size_t>(chunk)] = object;
    m_chunk_count[static_cast<std::size_t>(chunk)] = tools;
  });
  for (Index c = 0; c < chunks; ++c) {
    m_stats.self_rate = std::max(m_stats.self_rate, m_chunk_rate[static_cast<std::size_t>(c)]);
    m_stats.object_rate = std::max(m_stats.object_rate, m_chunk_object[static_cast<std::size_t>(c)]);
    m_stats.tool = m_stats.tool || m_chunk_count[static_cast<std::size_t>(c)] > 0;
  }
  // A tool at work (material that can reach a solid's box within the step)
  // keeps the per-object rule: how clay squeezed between tools flows and
  // tears depends on the step length there, not only on what meets (the cut
  // demo severs with main's substeps and not with fewer).
  if (m_stats.tool) return m_stats.absolute_rate;
  const double self_rate = std::max(m_stats.self_rate, m_stats.object_rate);
  if (clusters < 2) return std::min(self_rate, m_stats.absolute_rate);

  // Broad phase: spheres that bound where each cluster's objects can be within
  // the step. Pairs whose inflated spheres do not meet cannot meet.
  m_tree_centre.resize(static_cast<std::size_t>(clusters));
  m_tree_radius.resize(static_cast<std::size_t>(clusters));
  for (Index k = 0; k < clusters; ++k) {
    const Cluster& c = m_clusters[static_cast<std::size_t>(k)];
    m_tree_centre[static_cast<std::size_t>(k)] = c.centre;
    m_tree_radius[static_cast<std::size_t>(k)] = c.bound_radius + c.speed * dt + 0.01 * c.min_radius;
  }
  m_tree.build(m_tree_centre, m_tree_radius);
  m_pairs.clear();
  m_tree.find_pairs(m_pairs);  // within the room reserve() made, unless clusters crowd far more than a lattice's
  m_stats.candidates = static_cast<Index>(m_pairs.size());

  // Each candidate: the bound on how fast any two of its objects approach.
  const std::size_t pair_chunks = (m_pairs.size() + kPairChunk - 1) / kPairChunk;
  m_chunk_rate.resize(std::max<std::size_t>(pair_chunks, 1));
  m_chunk_count.resize(std::max<std::size_t>(pair_chunks, 1));
  m_chunk_tool.resize(std::max<std::size_t>(pair_chunks, 1));
  pool.run(static_cast<int>(pair_chunks), [&](int chunk) {
    const std::size_t begin = static_cast<std::size_t>(chunk) * kPairChunk;
    const std::size_t end = std::min(m_pairs.size(), begin + kPairChunk);
    double rate = 0.0;
    Index counted = 0;
    bool tool = false;
    for (std::size_t q = begin; q < end; ++q) {
      const Cluster& a = m_clusters[static_cast<std::size_t>(m_pairs[q].first)];
      const Cluster& b = m_clusters[static_cast<std::size_t>(m_pairs[q].second)];
      if (a.immovable && b.immovable) continue;  // immovable objects never touch each other
      const Vec3 d = b.centre - a.centre;
      const double common = a.deviation + b.deviation;
      const double from_a = common + (a.velocity + a.spin.cross(d) - b.velocity).norm() + (a.spin - b.spin).norm() * b.reach;
      const double from_b = common + (b.velocity - b.spin.cross(d) - a.velocity).norm() + (b.spin - a.spin).norm() * a.reach;
      const double speed = std::min({from_a, from_b, a.speed + b.speed});
      const double gap = d.norm() - a.bound_radius - b.bound_radius;
      if (gap > speed * dt) continue;  // cannot meet within the step
      if ((a.immovable && a.speed > 0.0) || (b.immovable && b.speed > 0.0)) tool = true;
      ++counted;
      rate = std::max(rate, speed / (a.min_radius + b.min_radius));
    }
    m_chunk_rate[static_cast<std::size_t>(chunk)] = rate;
    m_chunk_count[static_cast<std::size_t>(chunk)] = counted;
    m_chunk_tool[static_cast<std::size_t>(chunk)] = tool;
  });
  double pair_rate = 0.0;
  for (std::size_t c = 0; c < pair_chunks; ++c) {
    pair_rate = std::max(pair_rate, m_chunk_rate[c]);
    m_stats.counted += m_chunk_count[c];
    m_stats.tool = m_stats.tool || m_chunk_tool[c] != 0;
  }
  m_stats.pair_rate = pair_rate;
  if (m_stats.tool) return m_stats.absolute_rate;  // a moving tool's spheres near material, as above
  return std::min(std::max(self_rate, pair_rate), m_stats.absolute_rate);
}

}  // namespace sculpt
