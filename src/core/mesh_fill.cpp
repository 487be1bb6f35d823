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
#include <thread>
#include <numbers>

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

// Winding number > 0.5 at each grid point, computed over z slices by a few threads.
std::vector<std::uint8_t> inside_points(const WindingNumber& wn, const Grid& g, const ProgressFn& progress,
                                        double progress_from, double progress_to) {
  std::vector<std::uint8_t> inside(g.size(), 0);
  std::atomic<int> next_slice{0};
  std::atomic<int> slices_done{0};
  // One z slice of lattice points: inside where the winding number is over 1/2.
  const auto fill_slice = [&](int z) {
    for (int y = 0; y < g.dims[1]; ++y) {
      for (int x = 0; x < g.dims[0]; ++x) {
        const Vec3 p = g.origin + g.spacing * Vec3(x, y, z);
        inside[(static_cast<std::size_t>(z) * g.dims[1] + y) * g.dims[0] + x] = wn.at(p) > 0.5;
      }
    }
    slices_done.fetch_add(1);
  };
  const auto work = [&]() {
    for (int z; (z = next_slice.fetch_add(1)) < g.dims[2];) fill_slice(z);
  };
  const unsigned hw = std::max(1u, std::min(8u, std::thread::hardware_concurrency()));
  std::vector<std::thread> threads;
  for (unsigned t = 1; t < hw; ++t) threads.emplace_back(work);
  // The calling thread works too, reporting progress between its slices.
  for (int z; (z = next_slice.fetch_add(1)) < g.dims[2];) {
    fill_slice(z);
    if (progress) {
      progress(progress_from + (progress_to - progress_from) * slices_done.load() / g.dims[2]);
    }
  }
  for (std::thread& t : threads) t.join();
  return inside;
}

}  // namespace

MeshFill fill_mesh(World& world, const TriangleMesh& mesh, const MeshFillOptions& options) {
  if (mesh.triangles.empty()) throw MeshError("the mesh has no triangles (a point cloud or lines only)");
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
  Grid grid = make_grid(bounds, spacing);
  check_size(grid);
  std::vector<std::uint8_t> inside = inside_points(wn, grid, options.progress, 0.0, by_count ? 0.5 : 1.0);
  std::size_t count = static_cast<std::size_t>(std::count(inside.begin(), inside.end(), 1));
  // A thin mesh (a ring, a shell) may have no lattice point inside at the
  // spacing its volume suggests: halve it until some are.
  for (int tries = 0; by_count && count == 0 && tries < 12; ++tries) {
    spacing *= 0.5;
    grid = make_grid(bounds, spacing);
    check_size(grid);
    inside = inside_points(wn, grid, options.progress, 0.0, 0.5);
    count = static_cast<std::size_t>(std::count(inside.begin(), inside.end(), 1));
  }
  if (by_count && count > 0) {
    // One correction: the volume of an open or self-intersecting mesh is
    // only an estimate of what the winding number calls inside.
    const double ratio = static_cast<double>(count) / static_cast<double>(options.target_objects);
    if (std::fabs(ratio - 1.0) > 0.03) {
      const double corrected = spacing * std::cbrt(ratio);
      const Grid g = make_grid(bounds, corrected);
      check_size(g);
      std::vector<std::uint8_t> in = inside_points(wn, g, options.progress, 0.5, 1.0);
      const std::size_t n = static_cast<std::size_t>(std::count(in.begin(), in.end(), 1));
      if (n > 0) {  // else keep the first lattice: a few objects rather than none
        spacing = corrected;
        grid = g;
        inside = std::move(in);
        count = n;
      }
    }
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
