// The sphere tree must find exactly the pairs the brute-force reference
// finds: every pair once, none twice, none missing, for both split rules,
// several leaf sizes, random sets of several kinds and degenerate input.
#include <sculpt/lattice.h>
#include <sculpt/sphere_tree.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <numbers>

#include "check.h"

using namespace sculpt;

namespace {

struct Set {
  std::string name;
  std::vector<Vec3> c;
  std::vector<double> r;
};

// Uniform centres in a cube sized for about `neigh` neighbours per sphere.
Set uniform_set(int n, double rmin, double rmax, double neigh, unsigned seed, bool log_radii) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  Set s{"uniform", {}, {}};
  const double rmean = 0.5 * (rmin + rmax);
  const double volume = n * (4.0 / 3.0) * std::numbers::pi * std::pow(2.0 * rmean, 3) / neigh;
  const double side = std::cbrt(volume);
  for (int i = 0; i < n; ++i) {
    s.c.emplace_back(side * u01(rng), side * u01(rng), side * u01(rng));
    s.r.push_back(log_radii ? rmin * std::exp(u01(rng) * std::log(rmax / rmin))
                            : rmin + (rmax - rmin) * u01(rng));
  }
  return s;
}

// Rotated lattice bars scattered in space (the paper's test aggregate).
Set bar_set(int bars, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  World w;
  w.materials.push_back(Material{});
  for (int b = 0; b < bars; ++b) {
    BlockDesc d;
    d.counts = {5, 5, 17};
    d.spacing = 1.0;
    d.radius = 0.55;
    d.connect = false;
    d.center = Vec3(40 * u01(rng), 40 * u01(rng), 40 * u01(rng));
    d.rotation_deg = Vec3(360 * u01(rng), 360 * u01(rng), 360 * u01(rng));
    add_block(w, d);
  }
  return Set{"bars", w.objects.position, w.objects.radius};
}

std::vector<SpherePair> sorted(std::vector<SpherePair> v) {
  std::sort(v.begin(), v.end());
  return v;
}

void check_against_brute(const Set& s) {
  std::vector<SpherePair> reference;
  brute_force_pairs(s.c, s.r, reference);
  reference = sorted(reference);
  for (SplitRule rule : {SplitRule::kHalf, SplitRule::kMedian}) {
    for (int leaf : {1, 2, 4, 16}) {
      SphereTree tree(SphereTreeParams{rule, leaf, 64});
      tree.build(s.c, s.r);
      std::vector<SpherePair> found;
      tree.find_pairs(found);
      const bool equal = sorted(found) == reference;
      CHECK(equal);
      if (!equal) {
        std::fprintf(stderr, "  set %s (n=%zu) rule %s leaf %d: tree %zu pairs, brute %zu\n",
                     s.name.c_str(), s.c.size(), rule == SplitRule::kHalf ? "half" : "median", leaf,
                     found.size(), reference.size());
      }
      for (const SpherePair& p : found) CHECK(p.first < p.second);
    }
  }
}

void test_random_sets() {
  check_against_brute(uniform_set(2000, 0.3, 0.7, 8.0, 1, false));
  check_against_brute(uniform_set(1500, 0.05, 5.0, 8.0, 2, true));  // radii over 100x
  check_against_brute(bar_set(6, 3));
}

void test_pair_counts_of_a_lattice() {
  // A 5 x 5 x 17 bar with spacing 1 and radius 0.55: only face neighbours
  // (distance 1 < 1.1) intersect; diagonals (1.414) do not.
  const Set s = bar_set(1, 7);
  SphereTree tree;
  tree.build(s.c, s.r);
  std::vector<SpherePair> found;
  tree.find_pairs(found);
  const std::size_t faces = 4 * 5 * 17 + 5 * 4 * 17 + 5 * 5 * 16;
  CHECK(found.size() == faces);
}

void test_degenerate() {
  // Zero and one sphere.
  check_against_brute(Set{"empty", {}, {}});
  check_against_brute(Set{"one", {Vec3(1, 2, 3)}, {0.5}});
  // All spheres at one point: every pair intersects.
  {
    Set s{"one point", std::vector<Vec3>(300, Vec3(0.25, -1.0, 3.0)), std::vector<double>(300, 0.5)};
    check_against_brute(s);
    SphereTree tree;
    tree.build(s.c, s.r);
    std::vector<SpherePair> found;
    tree.find_pairs(found);
    CHECK(found.size() == 300u * 299u / 2u);
    CHECK(tree.depth() <= 64);
  }
  // Equal coordinates: all on one line, all in one plane.
  {
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> u(0.0, 20.0);
    Set line{"line", {}, {}}, plane{"plane", {}, {}};
    for (int i = 0; i < 800; ++i) {
      line.c.emplace_back(1.0, 2.0, u(rng));
      line.r.push_back(0.3);
      plane.c.emplace_back(u(rng), 4.0, u(rng));
      plane.r.push_back(0.4);
    }
    check_against_brute(line);
    check_against_brute(plane);
  }
  // Radii spread over 1000x, with a few giants.
  {
    Set s = uniform_set(1200, 0.01, 10.0, 6.0, 9, true);
    s.c.emplace_back(5.0, 5.0, 5.0);
    s.r.push_back(50.0);
    check_against_brute(s);
  }
  // Zero radii and exactly touching spheres (distance == sum: not a pair).
  {
    Set s{"touching", {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(2, 0, 0), Vec3(2, 0, 0)},
          {0.5, 0.5, 0.0, 0.0}};
    check_against_brute(s);
    std::vector<SpherePair> ref;
    brute_force_pairs(s.c, s.r, ref);
    CHECK(ref.empty());  // 0-1 touch exactly; 2-3 coincide with zero radius
  }
  // A duplicate cluster inside a uniform background (the 'degenerate' kind).
  {
    Set s = uniform_set(1500, 0.3, 0.7, 8.0, 11, false);
    for (int i = 0; i < 400; ++i) {
      s.c.emplace_back(3.0, 3.0, 3.0);
      s.r.push_back(0.3 + 0.001 * i);
    }
    check_against_brute(s);
  }
}

void test_rebuild_reuses_the_tree() {
  // Building again after moving the spheres gives the new pairs.
  Set s = uniform_set(1000, 0.3, 0.7, 8.0, 13, false);
  SphereTree tree;
  tree.build(s.c, s.r);
  std::vector<SpherePair> first;
  tree.find_pairs(first);
  for (Vec3& c : s.c) c *= 0.8;  // denser: more pairs
  tree.build(s.c, s.r);
  std::vector<SpherePair> second, reference;
  tree.find_pairs(second);
  brute_force_pairs(s.c, s.r, reference);
  CHECK(sorted(second) == sorted(reference));
  CHECK(second.size() > first.size());
}

}  // namespace

int main() {
  RUN_TEST(test_random_sets);
  RUN_TEST(test_pair_counts_of_a_lattice);
  RUN_TEST(test_degenerate);
  RUN_TEST(test_rebuild_reuses_the_tree);
  return check_exit_code();
}
