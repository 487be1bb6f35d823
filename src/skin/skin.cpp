// The skin of the material through OpenVDB (skin.h). The only file that
// includes OpenVDB: its templates are heavy, so they are instantiated once,
// here, behind a plain interface.
//
// Per piece: its spheres are rasterised as a CSG union into a narrow-band
// level set (ParticlesToLevelSet) and meshed (VolumeToMesh); the mesh's
// vertices are then smoothed by Taubin's lambda|mu filter, which irons out
// the crevices between neighbouring spheres without shrinking the shape.
// Smoothing the level set instead (LevelSetFilter) measured 5 to 10 times
// slower, each pass renormalising the band.
//
// With a blend distance d > 0, the spheres are first grown by d; inside a
// CSG union the values are the depth in the deepest sphere, not the distance
// to the union's surface, so FastSweeping's sdfToSdf makes them true
// distances, and the isosurface at -d of that field is the closing of the
// spheres by a ball of radius d. The lattice needs it: its spheres (radius
// 0.55 spacing) leave a void at every cell's centre (0.87 spacing from the
// corners), which the raw union shows as thousands of bubbles and tunnels; a
// blend of 0.8 radii closes them. The closing costs most of the time
// (sdfToSdf), so the voxels are coarse (0.7 radii: the bar is 13 voxels
// across) and the smoothing does the rest. The narrow band reaches d + 2
// voxels inside, so the -d surface lies among active voxels. OpenVDB's work
// runs in a TBB arena of the thread count asked for.
#include <sculpt/skin.h>

#include <openvdb/openvdb.h>
#include <openvdb/tools/FastSweeping.h>
#include <openvdb/tools/LevelSetFilter.h>
#include <openvdb/tools/ParticlesToLevelSet.h>
#include <openvdb/tools/VolumeToMesh.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <mutex>
#include <numeric>

namespace sculpt {
namespace {

// Taubin's lambda|mu smoothing (a low-pass filter that does not shrink):
// lambda > 0 smooths, mu < -lambda expands back; pass band k = 1/lambda + 1/mu = 0.1.
constexpr double kTaubinLambda = 0.6307;
constexpr double kTaubinMu = -0.6732;

// Smooths the vertices [first, end) of `mesh` used by triangles [first_triangle, end):
// `iterations` lambda and mu steps of the umbrella operator (each vertex
// towards the mean of its neighbours). The triangles stay as they are, so a
// closed surface stays closed.
void taubin_smooth(TriangleMesh& mesh, Index first, std::size_t first_triangle, int iterations) {
  const Index n = static_cast<Index>(mesh.positions.size()) - first;
  if (n == 0 || iterations <= 0) return;
  // Neighbours of each vertex (CSR over the piece's vertices; an edge of two
  // triangles is listed twice, which weighs all neighbours alike on a closed mesh).
  std::vector<Index> offset(n + 1, 0);
  for (std::size_t t = first_triangle; t < mesh.triangles.size(); ++t) {
    for (Index v : mesh.triangles[t]) offset[v - first + 1] += 2;
  }
  std::partial_sum(offset.begin(), offset.end(), offset.begin());
  std::vector<Index> neighbour(offset.back());
  std::vector<Index> cursor(offset.begin(), offset.end() - 1);
  for (std::size_t t = first_triangle; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    for (int k = 0; k < 3; ++k) {
      const Index v = tri[k] - first;
      neighbour[cursor[v]++] = tri[(k + 1) % 3] - first;
      neighbour[cursor[v]++] = tri[(k + 2) % 3] - first;
    }
  }
  std::vector<Vec3> p(mesh.positions.begin() + first, mesh.positions.end()), next(n);
  const auto step = [&](double factor) {
    for (Index v = 0; v < n; ++v) {
      if (offset[v + 1] == offset[v]) {
        next[v] = p[v];
        continue;
      }
      Vec3 mean = Vec3::Zero();
      for (Index e = offset[v]; e < offset[v + 1]; ++e) mean += p[neighbour[e]];
      mean /= static_cast<double>(offset[v + 1] - offset[v]);
      next[v] = p[v] + factor * (mean - p[v]);
    }
    p.swap(next);
  };
  for (int i = 0; i < iterations; ++i) {
    step(kTaubinLambda);
    step(kTaubinMu);
  }
  std::copy(p.begin(), p.end(), mesh.positions.begin() + first);
}

// The particle list ParticlesToLevelSet reads (its documented interface).
struct SphereList {
  using PosType = openvdb::Vec3R;
  const World* world = nullptr;
  const Index* members = nullptr;  // objects of the piece
  std::size_t count = 0;
  double grow = 0.0;  // added to every radius, m

  std::size_t size() const { return count; }
  void getPos(std::size_t n, openvdb::Vec3R& p) const {
    const Vec3& c = world->objects.position[members[n]];
    p = openvdb::Vec3R(c.x(), c.y(), c.z());
  }
  void getPosRad(std::size_t n, openvdb::Vec3R& p, openvdb::Real& r) const {
    getPos(n, p);
    r = world->objects.radius[members[n]] + grow;
  }
};

void initialize_openvdb() {
  static std::once_flag once;
  std::call_once(once, [] { openvdb::initialize(); });
}

double median_radius(const World& world, const std::vector<Index>& members) {
  std::vector<double> r(members.size());
  for (std::size_t k = 0; k < members.size(); ++k) r[k] = world.objects.radius[members[k]];
  const auto mid = r.begin() + static_cast<std::ptrdiff_t>(r.size() / 2);
  std::nth_element(r.begin(), mid, r.end());
  return *mid;
}

// Appends the skin of one piece (`count` objects from `members`) to `mesh`.
void append_piece(const World& world, const Index* members, std::size_t count, double voxel, double blend,
                  int smooth, bool threaded, TriangleMesh& mesh) {
  const double half_width = std::ceil(blend / voxel) + 2.0;  // voxels each side of the grown surface
  openvdb::FloatGrid::Ptr grid = openvdb::createLevelSet<openvdb::FloatGrid>(voxel, half_width);
  {
    openvdb::tools::ParticlesToLevelSet<openvdb::FloatGrid> raster(*grid);
    raster.setGrainSize(threaded ? 1 : 0);
    raster.setRmin(0.0);    // no sphere is too small to count
    raster.setRmax(1e30);   // nor too large
    SphereList list{&world, members, count, blend};
    raster.rasterizeSpheres(list);
    raster.finalize(true);
  }
  if (grid->activeVoxelCount() == 0) return;
  if (blend > 0.0) {
    // True distances to the grown union, then its -blend surface made the zero one.
    grid = openvdb::tools::sdfToSdf(*grid, 0.0f, 1);
    const float shift = static_cast<float>(blend);
    for (auto it = grid->beginValueOn(); it; ++it) it.setValue(*it + shift);
  }
  std::vector<openvdb::Vec3s> points;
  std::vector<openvdb::Vec4I> quads;
  openvdb::tools::volumeToMesh(*grid, points, quads, 0.0);
  const Index base = static_cast<Index>(mesh.positions.size());
  const std::size_t first_triangle = mesh.triangles.size();
  mesh.positions.reserve(mesh.positions.size() + points.size());
  for (const openvdb::Vec3s& p : points) mesh.positions.emplace_back(p.x(), p.y(), p.z());
  // Each quad becomes two triangles, split along its shorter diagonal.
  mesh.triangles.reserve(mesh.triangles.size() + 2 * quads.size());
  for (const openvdb::Vec4I& q : quads) {
    const Index a = base + q[0], b = base + q[1], c = base + q[2], d = base + q[3];
    const double ac = (mesh.positions[a] - mesh.positions[c]).squaredNorm();
    const double bd = (mesh.positions[b] - mesh.positions[d]).squaredNorm();
    if (ac <= bd) {
      mesh.triangles.push_back({a, b, c});
      mesh.triangles.push_back({a, c, d});
    } else {
      mesh.triangles.push_back({a, b, d});
      mesh.triangles.push_back({b, c, d});
    }
  }
  // Counter-clockwise seen from outside: a closed piece then has a positive volume.
  double volume6 = 0.0;
  for (std::size_t t = first_triangle; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    volume6 += mesh.positions[tri[0]].dot(mesh.positions[tri[1]].cross(mesh.positions[tri[2]]));
  }
  if (volume6 < 0.0) {
    for (std::size_t t = first_triangle; t < mesh.triangles.size(); ++t) std::swap(mesh.triangles[t][1], mesh.triangles[t][2]);
  }
  taubin_smooth(mesh, base, first_triangle, smooth);
}

}  // namespace

Index skin_components(const World& world, std::vector<Index>& component) {
  // Pieces of the objects outside rigid groups, joined by their bonds
  // (lattice and explicit connections) and by the contacts that stick (a
  // tolerance above 0: the material holds together there, as two pieces
  // pressed together do); a contact that cannot pull only touches.
  const ObjectStore& obj = world.objects;
  const ConnectionStore& con = world.connections;
  return label_pieces(
      world, [&](Index i) { return obj.group[i] == kNoGroup; },
      [&](Index c) { return con.kind[c] != ConnectionKind::kContact || con.tolerance[c] > 0.0; }, component);
}

Skin build_skin(const World& world, const SkinOptions& options) {
  initialize_openvdb();
  Skin skin;
  std::vector<Index> component;
  const Index pieces = skin_components(world, component);
  skin.piece_triangles.push_back(0);
  if (pieces == 0) return skin;

  // Members of each piece, in object order (a counting sort by component).
  std::vector<Index> offset(pieces + 1, 0);
  for (Index c : component) {
    if (c != kNoIndex) ++offset[c + 1];
  }
  std::partial_sum(offset.begin(), offset.end(), offset.begin());
  std::vector<Index> members(offset.back());
  std::vector<Index> cursor(offset.begin(), offset.end() - 1);
  for (Index i = 0; i < world.objects.size(); ++i) {
    if (component[i] != kNoIndex) members[cursor[component[i]]++] = i;
  }

  const double radius = median_radius(world, members);
  skin.voxel = std::clamp(options.voxel, 0.05, 1.0) * radius;
  const double blend = std::max(0.0, options.blend) * radius;
  const int threads = std::max(1, options.threads);
  tbb::task_arena arena(threads);
  arena.execute([&] {
    for (Index p = 0; p < pieces; ++p) {
      const std::size_t before = skin.mesh.triangles.size();
      append_piece(world, members.data() + offset[p], offset[p + 1] - offset[p], skin.voxel, blend,
                   std::max(0, options.smooth), threads > 1, skin.mesh);
      if (skin.mesh.triangles.size() == before) continue;  // too small to reach a voxel centre
      skin.piece_triangles.push_back(static_cast<Index>(skin.mesh.triangles.size()));
      skin.piece_material.push_back(world.objects.material[members[offset[p]]]);
    }
  });
  return skin;
}

}  // namespace sculpt
