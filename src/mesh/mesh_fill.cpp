// Filling a mesh with a lattice: the generalized winding number decides which
// lattice points are inside (Jacobson et al. 2013; the far-field dipole
// approximation as in Barill et al. 2018, first order only). The lattice is
// the cells' centres of a grid centred on the mesh's bounds, so a box of
// m x m x m spacings holds m^3 objects, as a block of that size would.
#include <sculpt/mesh_fill.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <numeric>
#include <string>
#include <numbers>
#include <tuple>

namespace sculpt {
namespace {

constexpr double kFourPi = 4.0 * std::numbers::pi;
constexpr Index kLeafTriangles = 8;

std::string number_text(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

}  // namespace

WindingNumber::WindingNumber(const TriangleMesh& mesh) {
  const std::size_t n = mesh.triangles.size();
  m_a.resize(n);
  m_b.resize(n);
  m_c.resize(n);
  for (std::size_t t = 0; t < n; ++t) {
    m_a[t] = mesh.positions[mesh.triangles[t][0]];
    m_b[t] = mesh.positions[mesh.triangles[t][1]];
    m_c[t] = mesh.positions[mesh.triangles[t][2]];
  }
  m_nodes.reserve(2 * (n / kLeafTriangles + 1));
  if (n > 0) build(0, static_cast<Index>(n), 0);
}

Index WindingNumber::build(Index first, Index count, int depth) {
  const Index id = static_cast<Index>(m_nodes.size());
  m_nodes.emplace_back();
  Node node;
  node.first = node.count = 0;
  node.leaf = false;
  node.box.min = node.box.max = m_a[first];
  node.center = Vec3::Zero();
  node.normal_area = Vec3::Zero();
  double area_sum = 0.0;
  Vec3 centroid_sum = Vec3::Zero();
  for (Index t = first; t < first + count; ++t) {
    for (const Vec3* p : {&m_a[t], &m_b[t], &m_c[t]}) {
      node.box.min = node.box.min.cwiseMin(*p);
      node.box.max = node.box.max.cwiseMax(*p);
    }
    const Vec3 twice = (m_b[t] - m_a[t]).cross(m_c[t] - m_a[t]);
    const double area = 0.5 * twice.norm();
    node.normal_area += 0.5 * twice;
    area_sum += area;
    centroid_sum += area * (m_a[t] + m_b[t] + m_c[t]) / 3.0;
  }
  node.center = area_sum > 0.0 ? Vec3(centroid_sum / area_sum) : Vec3(0.5 * (node.box.min + node.box.max));
  node.radius = 0.0;
  for (int k = 0; k < 8; ++k) {
    const Vec3 corner((k & 1) ? node.box.max.x() : node.box.min.x(),
                      (k & 2) ? node.box.max.y() : node.box.min.y(),
                      (k & 4) ? node.box.max.z() : node.box.min.z());
    node.radius = std::max(node.radius, (corner - node.center).norm());
  }
  if (count <= kLeafTriangles || depth > 60) {
    node.leaf = true;
    node.first = first;
    node.count = count;
    m_nodes[id] = node;
    return id;
  }
  // Median split of the centroids along the widest axis.
  int axis = 0;
  (node.box.max - node.box.min).maxCoeff(&axis);
  std::vector<Index> order(count);
  std::iota(order.begin(), order.end(), first);
  std::vector<double> key(count);
  for (Index i = 0; i < count; ++i) {
    const Index t = first + i;
    key[i] = m_a[t][axis] + m_b[t][axis] + m_c[t][axis];
  }
  const Index half = count / 2;
  std::vector<Index> local(count);
  std::iota(local.begin(), local.end(), 0);
  std::nth_element(local.begin(), local.begin() + half, local.end(),
                   [&](Index x, Index y) { return key[x] < key[y]; });
  std::vector<Vec3> a(count), b(count), c(count);
  for (Index i = 0; i < count; ++i) {
    a[i] = m_a[first + local[i]];
    b[i] = m_b[first + local[i]];
    c[i] = m_c[first + local[i]];
  }
  std::copy(a.begin(), a.end(), m_a.begin() + first);
  std::copy(b.begin(), b.end(), m_b.begin() + first);
  std::copy(c.begin(), c.end(), m_c.begin() + first);
  node.leaf = false;
  node.count = 0;
  m_nodes[id] = node;
  const Index left = build(first, half, depth + 1);
  const Index right = build(first + half, count - half, depth + 1);
  m_nodes[id].first = left;
  m_nodes[id].count = right;  // for inner nodes: the right child's id
  return id;
}

double WindingNumber::triangle(Index t, const Vec3& p) const {
  // Solid angle of a triangle (van Oosterom and Strackee 1983).
  const Vec3 a = m_a[t] - p, b = m_b[t] - p, c = m_c[t] - p;
  const double la = a.norm(), lb = b.norm(), lc = c.norm();
  const double num = a.dot(b.cross(c));
  const double den = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
  return 2.0 * std::atan2(num, den);
}

double WindingNumber::exact(const Vec3& p) const {
  double sum = 0.0;
  for (Index t = 0; t < m_a.size(); ++t) sum += triangle(t, p);
  return sum / kFourPi;
}

double WindingNumber::at(const Vec3& p, double beta) const {
  if (m_nodes.empty()) return 0.0;
  double sum = 0.0;
  Index stack[128];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& node = m_nodes[stack[--top]];
    const Vec3 d = node.center - p;
    const double dist = d.norm();
    if (dist > beta * node.radius) {
      sum += node.normal_area.dot(d) / (dist * dist * dist);
      continue;
    }
    if (node.leaf) {
      for (Index t = node.first; t < node.first + node.count; ++t) sum += triangle(t, p);
      continue;
    }
    if (top + 2 > 128) {  // cannot happen with depth <= 61, kept as a guard
      for (Index t = 0; t < m_a.size(); ++t) sum += triangle(t, p);
      return sum / kFourPi;
    }
    stack[top++] = node.first;
    stack[top++] = node.count;
  }
  return sum / kFourPi;
}

namespace {

struct Grid {
  double spacing = 0.0;
  Vec3 origin = Vec3::Zero();
  std::array<int, 3> dims{0, 0, 0};
  std::size_t size() const { return static_cast<std::size_t>(dims[0]) * dims[1] * dims[2]; }
};

// Cell centres of a grid of `spacing` over the bounds, centred on them: along
// an axis of extent L, m = ceil(L / s) points (one more of the same parity
// margin on each side), so a box of an integer number of spacings has its
// faces midway between points (to 1e-5 of a spacing: files hold floats).
Grid make_grid(const Box& bounds, double spacing) {
  Grid g;
  g.spacing = spacing;
  // A spacing far below the size would overflow the counts: leave dims at 0
  // for check_size to refuse.
  for (int k = 0; k < 3; ++k) {
    if (!((bounds.max[k] - bounds.min[k]) / spacing < 1e6)) return g;
  }
  const Vec3 c = 0.5 * (bounds.min + bounds.max);
  for (int k = 0; k < 3; ++k) {
    const double extent = bounds.max[k] - bounds.min[k];
    const int m = std::max(1, static_cast<int>(std::ceil(extent / spacing - 1e-5)));
    g.dims[k] = m + 2;
    g.origin[k] = c[k] - 0.5 * (g.dims[k] - 1) * spacing;
  }
  return g;
}

// Winding number > 0.5 at each grid point, one z slice per task of the pool
// (each slice writes only its own points, so the flags do not depend on who
// ran which slice). Only the points whose `only` flag is set are evaluated
// when `only` is not null.
std::vector<std::uint8_t> inside_points(const WindingNumber& wn, const Grid& g, WorkerPool* pool,
                                        const ProgressFn& progress, double progress_from, double progress_to,
                                        const std::vector<std::uint8_t>* only = nullptr) {
  std::vector<std::uint8_t> inside(g.size(), 0);
  std::atomic<int> slices_done{0};
  // One z slice of lattice points: inside where the winding number is over 1/2.
  // The calling thread (worker 0) reports progress after its slices.
  const auto fill_slice = [&](int z, int worker) {
    for (int y = 0; y < g.dims[1]; ++y) {
      for (int x = 0; x < g.dims[0]; ++x) {
        const std::size_t i = (static_cast<std::size_t>(z) * g.dims[1] + y) * g.dims[0] + x;
        if (only && !(*only)[i]) continue;
        const Vec3 p = g.origin + g.spacing * Vec3(x, y, z);
        inside[i] = std::fabs(wn.at(p)) > 0.5;
      }
    }
    const int done = slices_done.fetch_add(1) + 1;
    if (progress && worker == 0) progress(progress_from + (progress_to - progress_from) * done / g.dims[2]);
  };
  if (pool != nullptr && pool->thread_count() > 1) {
    pool->run(g.dims[2], fill_slice);
  } else {
    for (int z = 0; z < g.dims[2]; ++z) fill_slice(z, 0);
  }
  return inside;
}

// The best of the 8 lattices of spacing s offset by half a spacing along any
// axes: they are the 8 parity classes of the lattice of spacing s / 2, so one
// pass over that finer lattice counts them all. `fine` and `fine_inside` are
// that lattice and its inside flags; returns the chosen class's lattice and
// flags (the one whose count is nearest `target`).
std::pair<Grid, std::vector<std::uint8_t>> best_offset(const Grid& fine, const std::vector<std::uint8_t>& fine_inside,
                                                       long long target) {
  std::array<std::size_t, 8> count{};
  for (int z = 0; z < fine.dims[2]; ++z) {
    for (int y = 0; y < fine.dims[1]; ++y) {
      for (int x = 0; x < fine.dims[0]; ++x) {
        if (fine_inside[(static_cast<std::size_t>(z) * fine.dims[1] + y) * fine.dims[0] + x]) {
          ++count[(x & 1) | (y & 1) << 1 | (z & 1) << 2];
        }
      }
    }
  }
  int best = 0;
  for (int c = 1; c < 8; ++c) {
    const auto miss = [&](int k) { return std::fabs(static_cast<double>(count[k]) - static_cast<double>(target)); };
    if (miss(c) < miss(best)) best = c;
  }
  const int off[3] = {best & 1, (best >> 1) & 1, (best >> 2) & 1};
  Grid g;
  g.spacing = 2.0 * fine.spacing;
  for (int k = 0; k < 3; ++k) {
    g.dims[k] = (fine.dims[k] - off[k] + 1) / 2;
    g.origin[k] = fine.origin[k] + off[k] * fine.spacing;
  }
  std::vector<std::uint8_t> inside(g.size(), 0);
  for (int z = 0; z < g.dims[2]; ++z) {
    for (int y = 0; y < g.dims[1]; ++y) {
      for (int x = 0; x < g.dims[0]; ++x) {
        const std::size_t f = (static_cast<std::size_t>(2 * z + off[2]) * fine.dims[1] + (2 * y + off[1])) *
                                  fine.dims[0] + (2 * x + off[0]);
        inside[(static_cast<std::size_t>(z) * g.dims[1] + y) * g.dims[0] + x] = fine_inside[f];
      }
    }
  }
  return {g, std::move(inside)};
}

// Thin parts: a leg or a sheet thinner than the spacing may hold no lattice
// point, or a broken line of them. The lattice of half the spacing finds
// them: a point of the fill's lattice is "touched" when one of the 8 finer
// points of its cell (itself and the 7 half a spacing above it along x, y, z;
// each finer point in one cell) is inside. A touched point that is not inside gets
// material when none of its 26 neighbours has any (it lies in a part the
// lattice missed), and then, in a second pass, when it joins such a point to
// the material beside it (where a leg meets the body). Points beside the
// surface of a thick part always have inside neighbours, so the volume of
// thick parts is left as it is. Every part thicker than half the spacing
// gets material, joined to what the mesh joins it to.
constexpr double kMaxThinSamples = 4e7;  // finer points evaluated at most

std::size_t add_thin_parts(const WindingNumber& wn, const Grid& g, WorkerPool* pool, std::vector<std::uint8_t>& inside) {
  Grid fine;
  fine.spacing = 0.5 * g.spacing;
  for (int k = 0; k < 3; ++k) {
    fine.dims[k] = 2 * g.dims[k] + 1;
    fine.origin[k] = g.origin[k] - fine.spacing;  // coarse (x, y, z) is fine (2x + 1, 2y + 1, 2z + 1)
  }
  const auto at = [](const Grid& grid, int x, int y, int z) {
    return (static_cast<std::size_t>(z) * grid.dims[1] + y) * grid.dims[0] + x;
  };
  // Only the cells of points that are not material need their finer points.
  std::vector<std::uint8_t> needed(fine.size(), 0);
  for (int z = 0; z < g.dims[2]; ++z)
    for (int y = 0; y < g.dims[1]; ++y)
      for (int x = 0; x < g.dims[0]; ++x) {
        if (inside[at(g, x, y, z)]) continue;
        for (int dz = 1; dz < 3; ++dz)
          for (int dy = 1; dy < 3; ++dy)
            for (int dx = 1; dx < 3; ++dx) needed[at(fine, 2 * x + dx, 2 * y + dy, 2 * z + dz)] = 1;
      }
  const std::vector<std::uint8_t> fine_inside = inside_points(wn, fine, pool, ProgressFn(), 0.0, 1.0, &needed);
  const auto valid = [&](int x, int y, int z) {
    return x >= 0 && y >= 0 && z >= 0 && x < g.dims[0] && y < g.dims[1] && z < g.dims[2];
  };
  std::vector<std::uint8_t> touched(g.size(), 0);
  for (int z = 0; z < g.dims[2]; ++z) {
    for (int y = 0; y < g.dims[1]; ++y) {
      for (int x = 0; x < g.dims[0]; ++x) {
        if (inside[at(g, x, y, z)]) continue;
        bool any = false;
        for (int dz = 1; dz < 3 && !any; ++dz)
          for (int dy = 1; dy < 3 && !any; ++dy)
            for (int dx = 1; dx < 3 && !any; ++dx) any = fine_inside[at(fine, 2 * x + dx, 2 * y + dy, 2 * z + dz)] != 0;
        touched[at(g, x, y, z)] = any;
      }
    }
  }
  // 0: not material; 1: inside (the fill); 2: added in a missed part; 3: added to join.
  std::vector<std::uint8_t> state(inside.begin(), inside.end());
  const auto neighbour_with = [&](int x, int y, int z, std::uint8_t value) {
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          if ((dx | dy | dz) == 0 || !valid(x + dx, y + dy, z + dz)) continue;
          if (state[at(g, x + dx, y + dy, z + dz)] == value) return true;
        }
    return false;
  };
  std::size_t added = 0;
  for (int pass = 0; pass < 2; ++pass) {
    for (int z = 0; z < g.dims[2]; ++z) {
      for (int y = 0; y < g.dims[1]; ++y) {
        for (int x = 0; x < g.dims[0]; ++x) {
          const std::size_t i = at(g, x, y, z);
          if (!touched[i] || state[i] != 0) continue;
          const bool add = pass == 0 ? !neighbour_with(x, y, z, 1) : neighbour_with(x, y, z, 1) && neighbour_with(x, y, z, 2);
          if (!add) continue;
          state[i] = pass == 0 ? 2 : 3;
          ++added;
        }
      }
    }
  }
  for (std::size_t i = 0; i < state.size(); ++i) inside[i] = state[i] != 0;
  return added;
}

// Lattice points the fill by count may evaluate, halving its spacing to find
// a thin mesh's inside, before it gives up: this many times the count asked.
constexpr double kRunawayFactor = 512.0;
// A fill by count that makes more than this many times the objects asked stops with a message.
constexpr double kFarPast = 4.0;

}  // namespace

MeshFill fill_mesh(World& world, const TriangleMesh& input, const MeshFillOptions& options) {
  if (input.triangles.empty()) throw MeshError("the mesh has no triangles (a point cloud or lines only)");
  // Inward-wound or mixed-winding parts are turned outward first: the winding
  // number is then +1 inside them, and the volume that sets the spacing positive.
  TriangleMesh mesh = input;
  orient_outward(mesh);
  const Box bounds = mesh_bounds(mesh);
  const Vec3 extent = bounds.max - bounds.min;
  const double largest = extent.maxCoeff();
  const double volume = std::fabs(mesh_volume(mesh));
  if (!(largest > 0.0) || extent.minCoeff() <= 1e-9 * largest || volume <= 1e-9 * largest * largest * largest) {
    throw MeshError("the mesh encloses no volume (it is flat: extent " + number_text(extent.x()) + " x " +
                    number_text(extent.y()) + " x " + number_text(extent.z()) +
                    " m, volume " + number_text(volume) + " m^3)");
  }
  const WindingNumber wn(mesh);

  double spacing = options.spacing;
  const bool by_count = !(spacing > 0.0);
  if (by_count) spacing = std::cbrt(volume / static_cast<double>(std::max(1LL, options.target_objects)));
  const auto check_size = [&](const Grid& g) {
    if (g.dims[0] == 0) {
      throw MeshError("spacing " + number_text(spacing) + " m is far too small for a mesh of " +
                      number_text(largest) + " m (over a million points along an axis); choose a larger spacing");
    }
    if (static_cast<double>(g.size()) > 8.0 * static_cast<double>(options.max_objects) + 1e6) {
      throw MeshError("spacing " + number_text(spacing) + " m gives a lattice of " +
                      std::to_string(g.dims[0]) + " x " + std::to_string(g.dims[1]) + " x " +
                      std::to_string(g.dims[2]) + " points, more than " +
                      std::to_string(options.max_objects) + " objects allow; choose a larger spacing");
    }
  };
  WorkerPool* const pool = options.pool;
  const long long target = std::max(1LL, options.target_objects);
  Grid grid;
  std::vector<std::uint8_t> inside;
  std::size_t count = 0;
  if (!by_count) {
    grid = make_grid(bounds, spacing);
    check_size(grid);
    inside = inside_points(wn, grid, pool, options.progress, 0.0, 1.0);
    count = static_cast<std::size_t>(std::count(inside.begin(), inside.end(), 1));
  } else {
    // By count: the spacing corrected by the cube root of the count it missed
    // by, then, if still off, the 8 half-spacing offsets of the lattice (a
    // cube of 12.6 spacings holds 12 or 13 points a side by where the lattice
    // sits: 2028 of 2000 asked, where the centred lattice gives 2197). The
    // nearest count wins. A thin mesh may
    // have no point inside at the spacing its volume suggests: the spacing
    // halves until some are, but never past kRunawayFactor times the points asked.
    const bool offsets = 8.0 * static_cast<double>(target) <= 4e6;
    const auto evaluate = [&](double s, bool with_offsets, double from, double to) {
      Grid g = make_grid(bounds, s);
      if (with_offsets) {
        // The centred lattice and the ones shifted by half a spacing: the
        // parity classes of a lattice of half the spacing, one point wider.
        const Grid coarse = g;
        g.spacing = 0.5 * s;
        for (int k = 0; k < 3; ++k) {
          g.dims[k] = coarse.dims[0] > 0 ? 2 * coarse.dims[k] + 1 : 0;
          g.origin[k] = coarse.origin[k] - g.spacing;
        }
      }
      check_size(g);
      std::vector<std::uint8_t> in = inside_points(wn, g, pool, options.progress, from, to);
      if (with_offsets) std::tie(g, in) = best_offset(g, in, target);
      return std::make_pair(g, std::move(in));
    };
    std::tie(grid, inside) = evaluate(spacing, false, 0.0, 0.25);
    count = static_cast<std::size_t>(std::count(inside.begin(), inside.end(), 1));
    while (count == 0) {
      spacing *= 0.5;
      const Grid next = make_grid(bounds, spacing);
      if (static_cast<double>(next.size()) > kRunawayFactor * static_cast<double>(target)) {
        throw MeshError("no lattice point lies inside the mesh even at spacing " + number_text(2.0 * spacing) +
                        " m, and the next halving would evaluate " + std::to_string(next.size()) + " points for " +
                        std::to_string(target) + " objects asked: its parts are thinner than that; "
                        "ask for more objects or give a spacing");
      }
      std::tie(grid, inside) = evaluate(spacing, false, 0.0, 0.25);
      count = static_cast<std::size_t>(std::count(inside.begin(), inside.end(), 1));
    }
    // How far a lattice is from what was asked: its count from the target,
    // and the volume it fills (count x spacing^3) from the mesh's.
    const auto miss_of = [&](std::size_t n, double s) {
      return std::max(std::fabs(static_cast<double>(n) / static_cast<double>(target) - 1.0),
                      std::fabs(static_cast<double>(n) * s * s * s / volume - 1.0));
    };
    double best_miss = miss_of(count, grid.spacing);
    const auto try_lattice = [&](double s, bool with_offsets, double from) {
      auto [g, in] = evaluate(s, with_offsets, from, from + 0.25);
      const std::size_t n = static_cast<std::size_t>(std::count(in.begin(), in.end(), 1));
      if (n == 0 || miss_of(n, g.spacing) >= best_miss) return false;  // keep the nearer lattice (one with points)
      best_miss = miss_of(n, g.spacing);
      grid = g;
      inside = std::move(in);
      count = n;
      return true;
    };
    const auto corrected = [&] { return grid.spacing * std::cbrt(static_cast<double>(count) / static_cast<double>(target)); };
    // Plain corrections first; then, when the count is still off, the
    // half-spacing offsets (8 times the work) at the best spacing and its correction.
    if (best_miss > 0.01) try_lattice(corrected(), false, 0.25);
    if (best_miss > 0.01 && offsets) {
      const double s0 = std::cbrt(volume / static_cast<double>(target)), s1 = corrected();
      try_lattice(s0, true, 0.5);
      if (best_miss > 0.01) try_lattice(s1, true, 0.75);
    }
    // A mesh thinner than the spacing the count allows (a sheet, a shell)
    // may hold a layer of points far more numerous than asked.
    if (static_cast<double>(count) > kFarPast * static_cast<double>(target)) {
      throw MeshError("the mesh holds " + std::to_string(count) + " lattice points at spacing " +
                      number_text(grid.spacing) + " m, far more than the " + std::to_string(target) +
                      " objects asked: its parts are thinner than the spacing that count allows; "
                      "ask for more objects or give a spacing");
    }
  }
  if (by_count) spacing = grid.spacing;
  if (options.thin_features && count > 0 && 8.0 * static_cast<double>(grid.size()) <= kMaxThinSamples) {
    count += add_thin_parts(wn, grid, pool, inside);
  }
  if (options.progress) options.progress(1.0);
  if (count == 0) {
    throw MeshError("no lattice point at spacing " + number_text(spacing) +
                    " m lies inside the mesh; choose a smaller spacing or more objects");
  }
  if (count > static_cast<std::size_t>(options.max_objects)) {
    throw MeshError("the fill would make " + std::to_string(count) + " objects, more than " +
                    std::to_string(options.max_objects) + "; choose a larger spacing or fewer objects");
  }

  MeshFill fill;
  fill.spacing = spacing;
  fill.origin = grid.origin;
  fill.dims = grid.dims;
  fill.object.assign(grid.size(), kNoIndex);
  fill.first = world.objects.size();
  const Material& material = world.materials[options.material];
  const double mass = material.density * spacing * spacing * spacing;
  const double radius = options.radius_factor * spacing;
  world.objects.reserve(world.objects.size() + count);
  for (int z = 0; z < grid.dims[2]; ++z) {
    for (int y = 0; y < grid.dims[1]; ++y) {
      for (int x = 0; x < grid.dims[0]; ++x) {
        const std::size_t g = (static_cast<std::size_t>(z) * grid.dims[1] + y) * grid.dims[0] + x;
        if (!inside[g]) continue;
        const Vec3 p = grid.origin + spacing * Vec3(x, y, z);
        bool is_fixed = false;
        for (const Box& box : options.fixed_boxes) is_fixed = is_fixed || box.contains(p);
        fill.object[g] = world.objects.add(p, options.velocity, mass, radius, material, options.material,
                                           is_fixed, options.group);
      }
    }
  }
  fill.count = world.objects.size() - fill.first;

  // The 13 forward neighbours of each point, as add_block makes them.
  world.connections.reserve(world.connections.size() + 13 * count);
  for (int z = 0; z < grid.dims[2]; ++z) {
    for (int y = 0; y < grid.dims[1]; ++y) {
      for (int x = 0; x < grid.dims[0]; ++x) {
        const Index i = fill.at(x, y, z);
        if (i == kNoIndex) continue;
        for (int dz = -1; dz <= 1; ++dz) {
          for (int dy = -1; dy <= 1; ++dy) {
            for (int dx = -1; dx <= 1; ++dx) {
              const bool forward = dz > 0 || (dz == 0 && (dy > 0 || (dy == 0 && dx > 0)));
              if (!forward) continue;
              const Index j = fill.at(x + dx, y + dy, z + dz);
              if (j == kNoIndex) continue;
              const double rest = spacing * std::sqrt(double(dx * dx + dy * dy + dz * dz));
              world.connections.add(i, j, rest, material.stiffness, material.bond_damping,
                                    0.0 /* friction: contacts only (docs/model.md) */, material.tolerance, ConnectionKind::kLattice);
            }
          }
        }
      }
    }
  }
  return fill;
}

}  // namespace sculpt
