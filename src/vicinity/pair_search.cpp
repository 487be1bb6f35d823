// The pair search shared over workers: balanced and partitioned schedules.
#include <sculpt/pair_search.h>

#include <algorithm>

namespace sculpt {

namespace {
// The balanced search is cut into this many node ranges per worker, so that
// a worker that finishes early takes another range.
constexpr int kRangesPerWorker = 8;
}  // namespace

PairSearch::PairSearch(WorkerPool& pool)
    : m_pool(pool),
      m_trees(static_cast<std::size_t>(pool.thread_count())),
      m_worker_pairs(static_cast<std::size_t>(pool.thread_count())) {
  m_bounds.reserve(static_cast<std::size_t>(pool.thread_count() * kRangesPerWorker + 1));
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
  // Room for a lattice's pairs (about 3 per sphere; 8 leaves headroom).
  const std::size_t expect = 8 * centers.size() / m_worker_pairs.size() + 1024;
  for (auto& pairs : m_worker_pairs) {
    pairs.clear();
    if (pairs.capacity() < expect) pairs.reserve(expect);
  }
  if (m_settings.brute) {
    brute_force_pairs(centers, radii, m_worker_pairs[0]);
  } else if (m_settings.schedule == PairSchedule::kPartitioned && m_pool.thread_count() > 1) {
    find_partitioned(centers, radii);
  } else {
    find_balanced(centers, radii);
  }
}

void PairSearch::find_balanced(std::span<const Vec3> centers, std::span<const double> radii) {
  m_tree.set_params(m_settings.tree);
  m_tree.build(centers, radii);
  const int workers = m_pool.thread_count();
  if (workers == 1) {
    m_tree.find_pairs(m_worker_pairs[0]);
    return;
  }
  m_tree.split_work(static_cast<std::size_t>(workers * kRangesPerWorker), m_bounds);
  m_pool.run(workers * kRangesPerWorker, [&](int range, int worker) {
    m_tree.find_pairs(m_worker_pairs[static_cast<std::size_t>(worker)], m_bounds[range],
                      m_bounds[range + 1]);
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
  // S_i against T_i (its own pairs) and T_{i+1}..T_p.
  m_pool.run(static_cast<int>(parts), [&](int part, int worker) {
    auto& out = m_worker_pairs[static_cast<std::size_t>(worker)];
    const SphereTree& own = m_trees[static_cast<std::size_t>(part)];
    own.find_pairs(out);
    for (std::size_t j = static_cast<std::size_t>(part) + 1; j < parts; ++j) {
      own.find_pairs_with(m_trees[j], out);
    }
  });
}

}  // namespace sculpt
