// Same-run peers of the vicinity search (docs/benchmarks.md, "Issue 14"): all
// pairs of intersecting spheres of a sphere file, one thread, by
//   tree    sculpt's SphereTree: a build from scratch and find_pairs()
//   grid    a uniform grid (a benchmark baseline, not product code): cells of
//           the largest diameter, a counting sort of the spheres into them,
//           each sphere against its own cell and the 13 forward neighbours
//   bullet  Bullet's btDbvtBroadphase (Debian libbullet-dev, single
//           precision) updated in place: every AABB moved, all by the same
//           +-d (alternating, so the overlaps stay the same), then
//           calculateOverlappingPairs() and the exact sphere test on the
//           overlapping boxes (only with -DSCULPT_PEERS_BULLET). Two
//           motions: "bullet-0.2" d = 0.2 of the largest radius, beyond
//           Bullet's fat margin (0.05), so every proxy is reinserted and
//           collided; "bullet-1e-3" d = 0.001 of it, within the margin, so
//           the tree is left as it is and only the stage rotation and the
//           pair cache's cleanup run: Bullet's own margin scheme, the
//           counterpart of PairSearchSettings::margin rather than of a
//           rebuild)
// The methods are run in turn, a round each, `rounds` rounds; each prints the
// median and the minimum over all rounds of one search (wall clock and the
// thread's CPU time), and its pair count (which must agree). Built and run by tests/bench/vicinity_bench.sh.
#include <sculpt/sphere_tree.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <time.h>

#if defined(SCULPT_PEERS_BULLET)
#include <btBulletCollisionCommon.h>
#endif

using namespace sculpt;

namespace {

using Clock = std::chrono::steady_clock;

// The thread's CPU time, s: on a shared machine it leaves out the time the
// thread waited for a core, which the wall clock does not.
double cpu_seconds() {
  timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// The uniform grid: one counting sort a search.
class Grid {
 public:
  std::size_t find(const std::vector<Vec3>& c, const std::vector<double>& r) {
    const std::size_t n = c.size();
    double lo[3] = {c[0].x(), c[0].y(), c[0].z()}, hi[3] = {lo[0], lo[1], lo[2]}, rmax = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      for (int a = 0; a < 3; ++a) {
        lo[a] = std::min(lo[a], c[i](a));
        hi[a] = std::max(hi[a], c[i](a));
      }
      rmax = std::max(rmax, r[i]);
    }
    // Cells of the largest diameter: a sphere meets only the 27 cells around its own.
    const double size = std::max(2.0 * rmax, 1e-300);
    // One empty layer of cells around: the neighbours need no bounds checks.
    for (int a = 0; a < 3; ++a) dim[a] = static_cast<long>((hi[a] - lo[a]) / size) + 3;
    inv = 1.0 / size;
    for (int a = 0; a < 3; ++a) origin[a] = lo[a] - size;
    const std::size_t cells = static_cast<std::size_t>(dim[0] * dim[1] * dim[2]);
    start.assign(cells + 1, 0);
    cell.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      cell[i] = cell_of(c[i]);
      ++start[cell[i] + 1];
    }
    for (std::size_t k = 0; k < cells; ++k) start[k + 1] += start[k];
    fill.assign(start.begin(), start.end() - 1);
    order.resize(n);
    sorted.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint32_t at = fill[cell[i]]++;
      order[at] = static_cast<Index>(i);
      sorted[at] = S{c[i].x(), c[i].y(), c[i].z(), r[i]};
    }
    pairs.clear();
    const long sy = dim[0], sz = dim[0] * dim[1];
    long forward[13];
    int f = 0;
    for (long dz = 0; dz <= 1; ++dz) {
      for (long dy = -1; dy <= 1; ++dy) {
        for (long dx = -1; dx <= 1; ++dx) {
          if (dz == 0 && (dy < 0 || (dy == 0 && dx <= 0))) continue;
          forward[f++] = dx + dy * sy + dz * sz;
        }
      }
    }
    for (long k = 0; k < static_cast<long>(cells); ++k) {
      const std::uint32_t b = start[k], e = start[k + 1];
      if (b == e) continue;
      for (std::uint32_t i = b; i < e; ++i) {
        for (std::uint32_t j = i + 1; j < e; ++j) test(i, j);
      }
      for (const long d : forward) {
        const std::uint32_t nb = start[k + d], ne = start[k + d + 1];
        for (std::uint32_t i = b; i < e; ++i) {
          for (std::uint32_t j = nb; j < ne; ++j) test(i, j);
        }
      }
    }
    return pairs.size();
  }

 private:
  struct S {
    double x, y, z, r;
  };
  std::uint32_t cell_of(const Vec3& p) const {
    long k[3];
    for (int a = 0; a < 3; ++a) {
      k[a] = std::clamp(static_cast<long>((p(a) - origin[a]) * inv), 1L, dim[a] - 2);
    }
    return static_cast<std::uint32_t>(k[0] + dim[0] * (k[1] + dim[1] * k[2]));
  }
  void test(std::uint32_t i, std::uint32_t j) {
    const S& a = sorted[i];
    const S& b = sorted[j];
    const double dx = a.x - b.x, dy = a.y - b.y, dz = a.z - b.z, s = a.r + b.r;
    if (dx * dx + dy * dy + dz * dz < s * s) {
      const Index p = order[i], q = order[j];
      pairs.emplace_back(std::min(p, q), std::max(p, q));
    }
  }
  long dim[3] = {1, 1, 1};
  double origin[3] = {0, 0, 0}, inv = 1.0;
  std::vector<std::uint32_t> start, fill, cell;
  std::vector<Index> order;
  std::vector<S> sorted;
  std::vector<SpherePair> pairs;
};

#if defined(SCULPT_PEERS_BULLET)
class Bullet {
 public:
  Bullet(const std::vector<Vec3>& c, const std::vector<double>& r, double jitter) : m_c(c), m_r(r) {
    m_phase = new btDbvtBroadphase();
    m_proxies.resize(c.size());
    for (std::size_t i = 0; i < c.size(); ++i) {
      btVector3 lo, hi;
      box(i, 0.0, lo, hi);
      m_proxies[i] = m_phase->createProxy(lo, hi, 0, reinterpret_cast<void*>(i), 1, 1, nullptr);
    }
    m_phase->calculateOverlappingPairs(nullptr);
    double rmax = 0.0;
    for (const double q : r) rmax = std::max(rmax, q);
    m_jitter = jitter * rmax;
  }
  ~Bullet() { delete m_phase; }
  std::size_t find() {
    m_round ^= 1;
    const double shift = m_round ? m_jitter : -m_jitter;
    for (std::size_t i = 0; i < m_c.size(); ++i) {
      btVector3 lo, hi;
      box(i, shift, lo, hi);
      m_phase->setAabb(m_proxies[i], lo, hi, nullptr);
    }
    m_phase->calculateOverlappingPairs(nullptr);
    btOverlappingPairCache* cache = m_phase->getOverlappingPairCache();
    const int count = cache->getNumOverlappingPairs();
    const btBroadphasePair* all = cache->getOverlappingPairArrayPtr();
    std::size_t found = 0;
    for (int k = 0; k < count; ++k) {
      const std::size_t i = reinterpret_cast<std::size_t>(all[k].m_pProxy0->m_clientObject);
      const std::size_t j = reinterpret_cast<std::size_t>(all[k].m_pProxy1->m_clientObject);
      found += spheres_intersect(m_c[i], m_r[i], m_c[j], m_r[j]);
    }
    return found;
  }

 private:
  void box(std::size_t i, double shift, btVector3& lo, btVector3& hi) const {
    const double r = m_r[i];
    lo = btVector3(btScalar(m_c[i].x() - r + shift), btScalar(m_c[i].y() - r + shift), btScalar(m_c[i].z() - r + shift));
    hi = btVector3(btScalar(m_c[i].x() + r + shift), btScalar(m_c[i].y() + r + shift), btScalar(m_c[i].z() + r + shift));
  }
  const std::vector<Vec3>& m_c;
  const std::vector<double>& m_r;
  btDbvtBroadphase* m_phase = nullptr;
  std::vector<btBroadphaseProxy*> m_proxies;
  double m_jitter = 0.0;
  int m_round = 0;
};
#endif

// A sphere file (x y z r a line, # comments; docs/scene-format.md).
struct Spheres {
  std::vector<Vec3> centers;
  std::vector<double> radii;
};
Spheres read_spheres(const char* path) {
  Spheres s;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    double x, y, z, r;
    if (fields >> x >> y >> z >> r) {
      s.centers.emplace_back(x, y, z);
      s.radii.push_back(r);
    }
  }
  return s;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: vicinity_peers SPHERES.txt [rounds [repeats per round]]\n");
    return 2;
  }
  const Spheres set = read_spheres(argv[1]);
  if (set.centers.empty()) {
    std::fprintf(stderr, "no spheres in %s\n", argv[1]);
    return 2;
  }
  const int rounds = argc > 2 ? std::atoi(argv[2]) : 5;
  const int repeats = argc > 3 ? std::atoi(argv[3]) : 11;
  SphereTree tree;
  std::vector<SpherePair> tree_pairs;
  tree_pairs.reserve(8 * set.centers.size());
  Grid grid;
#if defined(SCULPT_PEERS_BULLET)
  Bullet moved(set.centers, set.radii, 0.2), fine(set.centers, set.radii, 1e-3);
  const int methods = 4;
  const char* names[] = {"tree", "grid", "bullet-0.2", "bullet-1e-3"};
#else
  const int methods = 2;
  const char* names[] = {"tree", "grid"};
#endif
  std::vector<double> times[4], cpu[4];
  std::size_t counts[4] = {0, 0, 0, 0};
  for (int round = 0; round < rounds; ++round) {
    for (int m = 0; m < methods; ++m) {
      for (int k = 0; k < repeats; ++k) {
        const Clock::time_point t = Clock::now();
        const double c0 = cpu_seconds();
        if (m == 0) {
          tree_pairs.clear();
          tree.build(set.centers, set.radii);
          tree.find_pairs(tree_pairs);
          counts[0] = tree_pairs.size();
        } else if (m == 1) {
          counts[1] = grid.find(set.centers, set.radii);
        } else {
#if defined(SCULPT_PEERS_BULLET)
          counts[m] = (m == 2 ? moved : fine).find();
#endif
        }
        cpu[m].push_back(cpu_seconds() - c0);
        times[m].push_back(std::chrono::duration<double>(Clock::now() - t).count());
      }
    }
  }
  std::printf("n: %zu  rounds: %d x %d\n", set.centers.size(), rounds, repeats);
  for (int m = 0; m < methods; ++m) {
    std::printf("%-11s pairs %zu  wall median %.3f min %.3f ms  cpu median %.3f min %.3f ms\n", names[m], counts[m],
                1e3 * median(times[m]), 1e3 * *std::min_element(times[m].begin(), times[m].end()), 1e3 * median(cpu[m]),
                1e3 * *std::min_element(cpu[m].begin(), cpu[m].end()));
  }
  for (int m = 1; m < methods; ++m) {
    if (counts[m] != counts[0]) {
      std::printf("pair counts disagree\n");
      return 1;
    }
  }
  return 0;
}
