// The parallel pair search finds exactly the pairs of the brute-force
// reference, for both schedules, both split rules and 1 to 4 threads; the
// cross-tree search finds exactly the pairs between two sets; a search with
// a margin finds, find after find, the same pairs as a rebuild.
#include <sculpt/lattice.h>
#include <sculpt/pair_search.h>

#include <algorithm>
#include <random>

#include "check.h"

using namespace sculpt;

namespace {

struct Set {
  std::vector<Vec3> c;
  std::vector<double> r;
};

// Scattered rotated bars (the paper's aggregate) plus a uniform cloud.
Set mixed_set(unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  World w;
  w.materials.push_back(Material{});
  for (int b = 0; b < 5; ++b) {
    BlockDesc d;
    d.counts = {5, 5, 17};
    d.spacing = 1.0;
    d.radius = 0.55;
    d.connect = false;
    d.center = Vec3(30 * u01(rng), 30 * u01(rng), 30 * u01(rng));
    d.rotation_deg = Vec3(360 * u01(rng), 360 * u01(rng), 360 * u01(rng));
    add_block(w, d);
  }
  Set s{w.objects.position, w.objects.radius};
  for (int i = 0; i < 1500; ++i) {
    s.c.emplace_back(30 * u01(rng), 30 * u01(rng), 30 * u01(rng));
    s.r.push_back(0.2 + 0.8 * u01(rng));
  }
  return s;
}

std::vector<SpherePair> brute(const Set& s) {
  std::vector<SpherePair> p;
  brute_force_pairs(s.c, s.r, p);
  std::sort(p.begin(), p.end());
  return p;
}

void test_schedules_equal_brute() {
  const Set s = mixed_set(3);
  const std::vector<SpherePair> reference = brute(s);
  CHECK(reference.size() > 3000);
  for (int threads : {1, 2, 3, 4}) {
    WorkerPool pool(threads);
    PairSearch search(pool);
    for (PairSchedule schedule : {PairSchedule::kBalanced, PairSchedule::kPartitioned}) {
      for (SplitRule rule : {SplitRule::kHalf, SplitRule::kMedian}) {
        for (int leaf : {1, 4}) {
          PairSearchSettings settings;
          settings.tree = SphereTreeParams{rule, leaf, 64};
          settings.schedule = schedule;
          search.set_settings(settings);
          search.find(s.c, s.r);
          const bool equal = search.sorted_pairs() == reference;
          CHECK(equal);
          CHECK(search.pair_count() == reference.size());
          if (!equal) {
            std::fprintf(stderr, "  threads %d schedule %d rule %d leaf %d: %zu pairs, brute %zu\n",
                         threads, int(schedule), int(rule), leaf, search.pair_count(),
                         reference.size());
          }
        }
      }
    }
    // Repeated searches reuse the buffers and still agree.
    search.find(s.c, s.r);
    CHECK(search.sorted_pairs() == reference);
  }
}

void test_cross_tree() {
  // Pairs between two disjoint sets, ids offset as by the partitioned search.
  const Set s = mixed_set(8);
  const std::size_t half = s.c.size() / 2;
  SphereTree a, b;
  a.build(std::span(s.c).first(half), std::span(s.r).first(half), 0);
  b.build(std::span(s.c).subspan(half), std::span(s.r).subspan(half), static_cast<Index>(half));
  std::vector<SpherePair> found;
  a.find_pairs_with(b, found);
  std::sort(found.begin(), found.end());
  std::vector<SpherePair> expected;
  for (const SpherePair& p : brute(s)) {
    if (p.first < half && p.second >= half) expected.push_back(p);
  }
  CHECK(!expected.empty());
  CHECK(found == expected);
  // Slices of a's spheres (in tree order) partition the search: aligned to
  // the groups of 64 or not, and past the end.
  for (const std::size_t step : {std::size_t{64}, std::size_t{100}, a.sphere_count()}) {
    std::vector<SpherePair> sliced;
    for (std::size_t first = 0; first < a.sphere_count(); first += step) a.find_pairs_with(b, sliced, first, first + step);
    a.find_pairs_with(b, sliced, a.sphere_count(), a.sphere_count() + 64);
    std::sort(sliced.begin(), sliced.end());
    CHECK(sliced == expected);
  }
}

void test_node_ranges_partition_the_search() {
  // Any cut of the node list into ranges finds every pair once.
  const Set s = mixed_set(5);
  SphereTree tree;
  tree.build(s.c, s.r);
  std::vector<std::size_t> bounds;
  for (std::size_t parts : {1u, 2u, 7u, 40u}) {
    tree.split_work(parts, bounds);
    CHECK(bounds.size() == parts + 1);
    CHECK(bounds.front() == 0 && bounds.back() == tree.node_count());
    CHECK(std::is_sorted(bounds.begin(), bounds.end()));
    std::vector<SpherePair> found;
    for (std::size_t p = 0; p < parts; ++p) tree.find_pairs(found, bounds[p], bounds[p + 1]);
    std::sort(found.begin(), found.end());
    CHECK(found == brute(s));
  }
}

void test_empty_and_tiny() {
  // Tiny sets, with the balanced search split even for them (split_minimum
  // 0): empty sides and a spanning set of all spheres must work.
  for (int threads : {1, 3}) {
    WorkerPool pool(threads);
    PairSearch search(pool);
    for (PairSchedule schedule : {PairSchedule::kBalanced, PairSchedule::kPartitioned}) {
      PairSearchSettings settings;
      settings.schedule = schedule;
      settings.split_minimum = 0;
      search.set_settings(settings);
      search.find({}, {});
      CHECK(search.pair_count() == 0);
      const std::vector<Vec3> c{Vec3(0, 0, 0), Vec3(0.5, 0, 0)};
      const std::vector<double> r{0.3, 0.3};
      search.find(c, r);
      CHECK(search.pair_count() == 1);
      const std::vector<Vec3> same(50, Vec3(1, 1, 1));
      const std::vector<double> rs(50, 0.1);
      search.find(same, rs);
      CHECK(search.pair_count() == 50u * 49u / 2u);
      const Set s = mixed_set(21);
      search.find(std::span(s.c).first(300), std::span(s.r).first(300));
      std::vector<SpherePair> ref;
      brute_force_pairs(std::span(s.c).first(300), std::span(s.r).first(300), ref);
      std::sort(ref.begin(), ref.end());
      CHECK(search.sorted_pairs() == ref);
    }
  }
}

void test_margin_equals_rebuild() {
  // Spheres drifting toward and away from each other: with a margin, every
  // find gives exactly the brute-force pairs of that moment, whether it
  // reused the candidates or rebuilt them (and both happen).
  Set s = mixed_set(5);
  std::mt19937_64 rng(11);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<Vec3> velocity;
  for (std::size_t i = 0; i < s.c.size(); ++i) velocity.emplace_back(normal(rng), normal(rng), normal(rng));
  // The spheres move the same way for every thread count: the brute-force
  // pairs of each moment are found once (the brute force is the test's cost).
  const auto move = [&](Set& moving, int find) {
    for (std::size_t i = 0; i < moving.c.size(); ++i) moving.c[i] += 0.01 * velocity[i];
    if (find == 30) moving.r[7] *= 1.5;  // a grown sphere: the candidates no longer hold
  };
  std::vector<std::vector<SpherePair>> reference;
  {
    Set moving = s;
    for (int find = 0; find < 60; ++find) {
      move(moving, find);
      reference.push_back(brute(moving));
    }
  }
  for (int threads : {1, 2, 3}) {
    WorkerPool pool(threads);
    PairSearch search(pool);
    PairSearchSettings settings;
    settings.margin = 0.2;
    search.set_settings(settings);
    Set moving = s;
    int reused = 0, rebuilt = 0;
    bool all_equal = true;
    for (int find = 0; find < 60; ++find) {
      move(moving, find);
      search.find(moving.c, moving.r);
      (search.rebuilt() ? rebuilt : reused) += 1;
      if (find == 30) CHECK(search.rebuilt());
      all_equal &= search.sorted_pairs() == reference[static_cast<std::size_t>(find)];
    }
    CHECK(all_equal);
    CHECK(reused > 20);
    CHECK(rebuilt > 2);
  }
}

}  // namespace

int main() {
  RUN_TEST(test_schedules_equal_brute);
  RUN_TEST(test_cross_tree);
  RUN_TEST(test_node_ranges_partition_the_search);
  RUN_TEST(test_empty_and_tiny);
  RUN_TEST(test_margin_equals_rebuild);
  return check_exit_code();
}
