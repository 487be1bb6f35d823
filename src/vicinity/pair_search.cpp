// The pair search shared over workers: balanced and partitioned schedules.
#include <sculpt/pair_search.h>

#include <algorithm>

namespace sculpt {

namespace {
// The balanced search is cut into this many node ranges per worker, so that
// a worker that finishes early takes another range.
constexpr int kRangesPerWorker = 8;
// The partitioned search's cross searches are cut into this many slices per part.
constexpr std::size_t kCrossSlices = 8;
}  // namespace

PairSearch::PairSearch(WorkerPool& pool)
    : m_pool(pool),
      m_trees(static_cast<std::size_t>(pool.thread_count())),
      m_worker_pairs(static_cast<std::size_t>(pool.thread_count())),
      m_part_holds(static_cast<std::size_t>(pool.thread_count()), 0) {
  for (auto& b : m_bounds) b.reserve(static_cast<std::size_t>(pool.thread_count() * kRangesPerWorker + 1));
}

std::size_t PairSearch::pair_count() const {
  std::size_t n = 0;
  for (const auto& pairs : m_worker_pairs) n += pairs.size();
  return n;
}

std::vector<SpherePair> PairSearch::sorted_pairs() const {
  std::vector<SpherePair> all;
  all.reserve(pair_count());
  for (const auto& pairs : m_worker_pairs) all.insert(all.end(), pairs.begin(), pairs.end());
  std::sort(all.begin(), all.end());
  return all;
}

void PairSearch::find(std::span<const Vec3> centers, std::span<const double> radii) {
  find(centers, radii, nullptr);
}

void PairSearch::find(std::span<const Vec3> centers, std::span<const double> radii, PairSink* sink) {
  // Room for a lattice's pairs (about 3 per sphere; 8 leaves headroom).
  const std::size_t expect = 8 * centers.size() / m_worker_pairs.size() + 1024;
  for (auto& pairs : m_worker_pairs) {
    pairs.clear();
    if (pairs.capacity() < expect) pairs.reserve(expect);
  }
  if (m_settings.margin <= 0.0 || m_settings.brute) {
    m_margin = 0.0;
    m_rebuilt = true;
    find_trees(centers, radii);
    if (sink != nullptr) {
      m_pool.run(worker_count(), [&](int w) { sink->take(w, m_worker_pairs[static_cast<std::size_t>(w)]); });
    }
    return;
  }
  // Test the candidates and, in the same pass, whether they still hold
  // (one hand-off to the workers a step); only when they do not are the
  // trees rebuilt and the new candidates tested.
  m_rebuilt = !(m_margin > 0.0 && centers.size() == m_built_centers.size() &&
                test_candidates(centers, radii, true, sink));
  if (m_rebuilt) {
    for (auto& pairs : m_worker_pairs) pairs.clear();
    build_candidates(centers, radii);
    test_candidates(centers, radii, false, sink);
  }
}

bool PairSearch::test_candidates(std::span<const Vec3> centers, std::span<const double> radii,
                                 bool check, PairSink* sink) {
  // The candidates that intersect, the list cut into one range per part; the
  // test is the tree's (sphere_tree.h), so the set is the same. With `check`,
  // each part also checks its range of spheres: within s / 2 of where it was
  // at the build, its radius the same.
  const std::size_t parts = m_part_holds.size(), count = m_candidates.size(), n = centers.size();
  const double reach2 = 0.25 * m_margin * m_margin;
  m_pool.run(static_cast<int>(parts), [&](int part, int worker) {
    bool holds = true;
    if (check) {
      const std::size_t b = n * static_cast<std::size_t>(part) / parts;
      const std::size_t e = n * (static_cast<std::size_t>(part) + 1) / parts;
      for (std::size_t i = b; i < e; ++i) {
        holds &= (centers[i] - m_built_centers[i]).squaredNorm() <= reach2;
        holds &= radii[i] == m_built_radii[i];
      }
    }
    m_part_holds[static_cast<std::size_t>(part)] = holds;
    if (!holds) return;  // the trees are rebuilt and every part tested again
    // The worker's list on this thread's stack while it grows (OwnList).
    OwnList<SpherePair> out(m_worker_pairs[static_cast<std::size_t>(worker)]);
    const std::size_t first_out = out.size();
    const std::size_t b = count * static_cast<std::size_t>(part) / parts;
    const std::size_t e = count * (static_cast<std::size_t>(part) + 1) / parts;
    for (std::size_t k = b; k < e; ++k) {
      const SpherePair pair = m_candidates[k];
      if (spheres_intersect(centers[pair.first], radii[pair.first], centers[pair.second], radii[pair.second])) {
        out.list.push_back(pair);
      }
    }
    if (sink != nullptr) sink->take(part, std::span<const SpherePair>(out.list).subspan(first_out));
  });
  for (const std::uint8_t holds : m_part_holds) {
    if (!holds) return false;
  }
  return true;
}

void PairSearch::build_candidates(std::span<const Vec3> centers, std::span<const double> radii) {
  // The trees over the grown spheres; their pairs, gathered worker by worker,
  // are the candidates (their order does not matter: each find tests them all).
  const std::size_t n = centers.size();
  double rmax = 0.0;
  for (const double r : radii) rmax = std::max(rmax, r);
  m_margin = m_settings.margin * rmax;
  m_built_centers.resize(n);
  m_built_radii.resize(n);
  m_grown_radii.resize(n);
  m_pool.parallel_for(n, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      m_built_centers[i] = centers[i];
      m_built_radii[i] = radii[i];
      m_grown_radii[i] = radii[i] + m_margin;
    }
  });
  find_trees(centers, m_grown_radii);
  // Worker by worker, each list copied by its own worker.
  const std::size_t total = pair_count();
  if (m_candidates.capacity() < total) m_candidates.reserve(total + total / 2);
  m_candidates.resize(total);
  m_pool.run(worker_count(), [&](int w) {
    std::size_t offset = 0;
    for (int v = 0; v < w; ++v) offset += m_worker_pairs[static_cast<std::size_t>(v)].size();
    std::vector<SpherePair>& pairs = m_worker_pairs[static_cast<std::size_t>(w)];
    std::copy(pairs.begin(), pairs.end(), m_candidates.begin() + static_cast<std::ptrdiff_t>(offset));
  });
  for (auto& pairs : m_worker_pairs) pairs.clear();
}

void PairSearch::find_trees(std::span<const Vec3> centers, std::span<const double> radii) {
  if (m_settings.brute) {
    brute_force_pairs(centers, radii, m_worker_pairs[0]);
  } else if (m_settings.schedule == PairSchedule::kPartitioned && m_pool.thread_count() > 1) {
    find_partitioned(centers, radii);
  } else {
    find_balanced(centers, radii);
  }
}

void PairSearch::find_balanced(std::span<const Vec3> centers, std::span<const double> radii) {
  const int workers = m_pool.thread_count();
  const std::size_t n = centers.size();
  if (workers == 1 || n < std::max<std::size_t>(m_settings.split_minimum, 1)) {
    m_tree.set_params(m_settings.tree);
    m_tree.build(centers, radii);
    m_tree.find_pairs(m_worker_pairs[0]);
    return;
  }

  // The root split: the widest axis of the centres' box, at its midpoint
  // (half) or at the median centre (median), with the tree's rounding slack.
  double lo[3] = {centers[0].x(), centers[0].y(), centers[0].z()}, hi[3] = {lo[0], lo[1], lo[2]};
  double rmax = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], centers[i](a));
      hi[a] = std::max(hi[a], centers[i](a));
    }
    rmax = std::max(rmax, radii[i]);
  }
  int axis = 0;
  double scale = 0.0;
  for (int a = 0; a < 3; ++a) {
    if (hi[a] - lo[a] > hi[axis] - lo[axis]) axis = a;
    scale = std::max({scale, std::abs(lo[a]), std::abs(hi[a])});
  }
  const double slack = SphereTree::kRelativeSlack * (scale + rmax);
  double split = 0.5 * (lo[axis] + hi[axis]);
  if (m_settings.tree.split == SplitRule::kMedian) {
    m_coords.resize(n);
    for (std::size_t i = 0; i < n; ++i) m_coords[i] = centers[i](axis);
    std::nth_element(m_coords.begin(), m_coords.begin() + static_cast<std::ptrdiff_t>(n / 2), m_coords.end());
    split = m_coords[n / 2];
  }
  for (auto& ids : m_side_ids) {
    if (ids.capacity() < n) ids.reserve(n);
    ids.clear();
  }
  for (std::size_t i = 0; i < n; ++i) {
    const double c = centers[i](axis), r = radii[i];
    const int side = c + r <= split - slack ? 0 : (c - r >= split + slack ? 1 : 2);
    m_side_ids[side].push_back(static_cast<Index>(i));
  }

  // The three trees, in parallel.
  m_pool.run(3, [&](int side) {
    SphereTree& tree = m_side[side];
    tree.set_params(m_settings.tree);
    tree.build(centers, radii, m_side_ids[side]);
    if (side < 2) tree.split_work(static_cast<std::size_t>(workers * kRangesPerWorker), m_bounds[side]);
  });

  // The search pieces: node ranges of the left and right trees, then the
  // spanning set's own pairs and its pairs with each side.
  const int ranges = workers * kRangesPerWorker;
  m_pool.run(2 * ranges + 3, [&](int piece, int worker) {
    OwnList<SpherePair> out(m_worker_pairs[static_cast<std::size_t>(worker)]);
    if (piece < 2 * ranges) {
      const int side = piece / ranges, range = piece % ranges;
      m_side[side].find_pairs(out.list, m_bounds[side][range], m_bounds[side][range + 1]);
    } else if (piece == 2 * ranges) {
      m_side[2].find_pairs(out.list);
    } else {
      m_side[2].find_pairs_with(m_side[piece - 2 * ranges - 1], out.list);
    }
  });
}

void PairSearch::find_partitioned(std::span<const Vec3> centers, std::span<const double> radii) {
  const std::size_t parts = m_trees.size();
  const std::size_t n = centers.size();
  const auto first = [&](std::size_t part) { return n * part / parts; };
  // T_i over S_i, in parallel.
  m_pool.run(static_cast<int>(parts), [&](int part) {
    const std::size_t b = first(static_cast<std::size_t>(part));
    const std::size_t e = first(static_cast<std::size_t>(part) + 1);
    SphereTree& tree = m_trees[static_cast<std::size_t>(part)];
    tree.set_params(m_settings.tree);
    tree.build(centers.subspan(b, e - b), radii.subspan(b, e - b), static_cast<Index>(b));
  });
  // S_i against T_i (its own pairs) and T_{i+1}..T_p. The cross searches
  // (S_i against a later tree) are cut into p x kCrossSlices slices, each
  // the same share of every S_i's spheres in tree order, and part w's task
  // block is its own pairs and then slices w K .. w K + K - 1: on an idle
  // machine each thread takes its own block, and the pool hands the
  // slices of a thread that is behind to one that is done (with whole
  // cross searches, task 1 searched p trees and task p one).
  const std::size_t slices = parts * kCrossSlices;
  m_pool.run(static_cast<int>(parts * (kCrossSlices + 1)), [&](int task, int worker) {
    OwnList<SpherePair> out(m_worker_pairs[static_cast<std::size_t>(worker)]);
    const std::size_t part = static_cast<std::size_t>(task) / (kCrossSlices + 1);
    const std::size_t r = static_cast<std::size_t>(task) % (kCrossSlices + 1);
    if (r == 0) {
      m_trees[part].find_pairs(out.list);
      return;
    }
    const std::size_t slice = part * kCrossSlices + (r - 1);
    for (std::size_t i = 0; i + 1 < parts; ++i) {
      const SphereTree& tree = m_trees[i];
      const std::size_t groups = (tree.sphere_count() + 63) / 64;
      const std::size_t first = 64 * (groups * slice / slices), last = 64 * (groups * (slice + 1) / slices);
      for (std::size_t j = i + 1; j < parts; ++j) tree.find_pairs_with(m_trees[j], out.list, first, last);
    }
  });
}

}  // namespace sculpt
