// The skin of the material (skin.h). The only file that includes OpenVDB:
// its templates are heavy, so they are instantiated once, here, behind a
// plain interface.
//
// Per piece, the closing of its spheres by a ball of radius d (the blend):
// the spheres grown by d, then shrunk back by d, which fills the voids the
// lattice leaves at every cell's centre (its spheres, 0.55 spacing, are 0.87
// spacing from it) and the crevices between neighbours. The shrunk surface is
// where the distance to the grown union's surface is d, so the level set
// inside the grown union is d - (that distance). It is computed here on dense
// blocks of voxels rather than by OpenVDB's ParticlesToLevelSet and
// FastSweeping::sdfToSdf, which measured 4 to 5 times slower for the same
// surface (docs/benchmarks.md, "The skin"):
//  1. the grown union's field, min over spheres of (distance to the centre - R),
//     within R + kReach voxels of each centre: exact outside the union (the
//     distance to it) and which sphere is the nearest;
//  2. seeds on the union's surface: the nearest point of every exterior voxel
//     within kSeedLayer of it (on its nearest sphere, exact), and on the
//     creases, where a voxel's face neighbour has another nearest sphere, the
//     point of the two spheres' circle of intersection nearest the pair when
//     no third sphere covers it; without the crease seeds the distances near
//     the creases came out too long and the bar's skin 5% too large;
//  3. every inside voxel's distance to the surface: to its nearest seed
//     (each seed scattered over the voxels within d + kBand of it).
// Only the voxels within kBand of the result's surface go into the OpenVDB
// grid (sign-filled beyond), which VolumeToMesh meshes. The grid's index
// space is shifted by a whole number of voxels so the piece starts near index
// 0: the voxels stay where they are in space, and the mesher's trees need one
// top node instead of up to eight (that alone halved the mesher's time: its
// nodes' tables are cleared on allocation).
//
// The mesh's vertices are then smoothed by Taubin's lambda|mu filter, which
// irons out what the coarse voxels (0.7 radii: the bar is 13 voxels across)
// leave of the crevices without shrinking the shape. Smoothing the level set
// instead (LevelSetFilter) measured 5 to 10 times slower. Everything here is
// serial and in a fixed order, so the skin does not depend on the thread
// count; OpenVDB's mesher runs in a TBB arena of the thread count asked for.
#include <sculpt/skin.h>

#include <openvdb/openvdb.h>
#include <openvdb/tools/SignedFloodFill.h>
#include <openvdb/tools/VolumeToMesh.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>
#include <numeric>

namespace sculpt {
namespace {

// Half width of the level set handed to the mesher, voxels.
constexpr double kBand = 2.0;
// Exterior voxels within this of the grown union give seeds, voxels.
constexpr double kSeedLayer = 1.5;
// Largest side of a dense block's core, voxels (its window: 108^3 floats at most).
constexpr int kMaxCore = 96;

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

struct Ball {  // a sphere grown by the blend distance, in voxel units
  double x, y, z, R;
};

long long floor_ll(double v) { return static_cast<long long>(std::floor(v)); }

// The level set of one piece's skin (`count` objects from `members`): the
// closing of their union by a ball of radius `blend` (none when 0), in world
// units, active within kBand voxels of its surface and sign-filled beyond.
openvdb::FloatGrid::Ptr closing_level_set(const World& world, const Index* members, std::size_t count, double voxel,
                                          double blend) {
  const double d = blend / voxel;                 // closing radius, voxels
  const double band = kBand;
  const double E = kSeedLayer;
  const double reach = std::max(E, band);         // the raster's reach outside each ball, voxels
  const double rho = d + band;                    // a seed's reach inside, voxels
  const int halo = static_cast<int>(std::ceil(rho + E)) + 1;
  std::vector<Ball> balls(count);
  double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
  for (std::size_t n = 0; n < count; ++n) {
    const Vec3& c = world.objects.position[members[n]];
    Ball b{c.x() / voxel, c.y() / voxel, c.z() / voxel, (world.objects.radius[members[n]] + blend) / voxel};
    balls[n] = b;
    const double p[3] = {b.x, b.y, b.z};
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], p[a] - b.R);
      hi[a] = std::max(hi[a], p[a] + b.R);
    }
  }
  openvdb::FloatGrid::Ptr grid = openvdb::createLevelSet<openvdb::FloatGrid>(voxel, band);
  // The core box: every voxel whose value can be within the band.
  const double out = std::max(0.0, band - d) + 1.0;
  long long clo[3], chi[3];  // inclusive
  for (int a = 0; a < 3; ++a) {
    clo[a] = floor_ll(lo[a] - out);
    chi[a] = floor_ll(hi[a] + out) + 1;
  }
  // Index space shifted by a whole number of voxels (the voxels stay where they are in space)
  // so the piece starts near index 0: inside one of the tree's top nodes.
  const openvdb::Coord shift(static_cast<int>(clo[0]) - 8, static_cast<int>(clo[1]) - 8, static_cast<int>(clo[2]) - 8);
  grid->transform().postTranslate(openvdb::Vec3d(shift.x(), shift.y(), shift.z()) * voxel);
  // Blocks of at most kMaxCore voxels a side, each worked on in a dense window with a halo.
  int nb[3];
  long long bsize[3];
  for (int a = 0; a < 3; ++a) {
    const long long n = chi[a] - clo[a] + 1;
    nb[a] = static_cast<int>((n + kMaxCore - 1) / kMaxCore);
    bsize[a] = (n + nb[a] - 1) / nb[a];
  }
  // Balls binned by the blocks whose windows their reach overlaps.
  std::vector<std::vector<Index>> bin(static_cast<std::size_t>(nb[0]) * nb[1] * nb[2]);
  for (std::size_t n = 0; n < count; ++n) {
    const Ball& b = balls[n];
    const double p[3] = {b.x, b.y, b.z};
    int b0[3], b1[3];
    for (int a = 0; a < 3; ++a) {
      const long long l = floor_ll(p[a] - b.R - reach) - clo[a] - halo, h = floor_ll(p[a] + b.R + reach) + 1 - clo[a] + halo;
      b0[a] = static_cast<int>(std::clamp<long long>(l / bsize[a] - (l < 0 ? 1 : 0), 0, nb[a] - 1));
      b1[a] = static_cast<int>(std::clamp<long long>(h / bsize[a], 0, nb[a] - 1));
    }
    for (int i = b0[0]; i <= b1[0]; ++i)
      for (int j = b0[1]; j <= b1[1]; ++j)
        for (int k = b0[2]; k <= b1[2]; ++k) bin[(static_cast<std::size_t>(i) * nb[1] + j) * nb[2] + k].push_back(static_cast<Index>(n));
  }
  auto acc = grid->getAccessor();
  const float inf = std::numeric_limits<float>::infinity();
  std::vector<float> phi, d2;
  std::vector<Index> arg;
  for (int bi = 0; bi < nb[0]; ++bi)
    for (int bj = 0; bj < nb[1]; ++bj)
      for (int bk = 0; bk < nb[2]; ++bk) {
        const std::vector<Index>& list = bin[(static_cast<std::size_t>(bi) * nb[1] + bj) * nb[2] + bk];
        if (list.empty()) continue;
        const int bidx[3] = {bi, bj, bk};
        long long c0[3], c1[3], w0[3];  // core [c0, c1], window origin
        int wn[3];
        for (int a = 0; a < 3; ++a) {
          c0[a] = clo[a] + bidx[a] * bsize[a];
          c1[a] = std::min(chi[a], c0[a] + bsize[a] - 1);
          w0[a] = c0[a] - halo;
          wn[a] = static_cast<int>(c1[a] - c0[a] + 1 + 2 * halo);
        }
        const std::size_t total = static_cast<std::size_t>(wn[0]) * wn[1] * wn[2];
        phi.assign(total, inf);
        arg.assign(total, kNoIndex);
        const auto at = [&](int x, int y, int z) { return (static_cast<std::size_t>(x) * wn[1] + y) * wn[2] + z; };
        // 1. The union of the balls: phi = min over balls of (distance to the centre - R), within R + reach.
        for (Index n : list) {
          const Ball& b = balls[n];
          const double p[3] = {b.x - w0[0], b.y - w0[1], b.z - w0[2]};
          const double r = b.R + reach, r2 = r * r;
          int l[3], h[3];
          for (int a = 0; a < 3; ++a) {
            l[a] = static_cast<int>(std::max<long long>(0, static_cast<long long>(std::ceil(p[a] - r))));
            h[a] = static_cast<int>(std::min<long long>(wn[a] - 1, floor_ll(p[a] + r)));
          }
          for (int x = l[0]; x <= h[0]; ++x) {
            const double dx2 = (x - p[0]) * (x - p[0]);
            for (int y = l[1]; y <= h[1]; ++y) {
              const double dxy2 = dx2 + (y - p[1]) * (y - p[1]);
              if (dxy2 >= r2) continue;
              std::size_t i = at(x, y, l[2]);
              for (int z = l[2]; z <= h[2]; ++z, ++i) {
                const double s2 = dxy2 + (z - p[2]) * (z - p[2]);
                if (s2 >= r2) continue;
                const float v = static_cast<float>(std::sqrt(s2) - b.R);
                if (v < phi[i]) {
                  phi[i] = v;
                  arg[i] = n;
                }
              }
            }
          }
        }
        if (d > 0.0) {
          // 2. Seeds: the closest point on the union's surface of every voxel of the exterior layer
          //    (0 <= phi <= E), scattered as squared distances to the interior voxels of the core within rho.
          d2.assign(total, inf);
          const int cl[3] = {halo, halo, halo};
          const int ch[3] = {wn[0] - 1 - halo, wn[1] - 1 - halo, wn[2] - 1 - halo};
          const double rho2 = rho * rho;
          const auto scatter = [&](const double* q) {
            int l[3], h[3];
            for (int a = 0; a < 3; ++a) {
              l[a] = std::max(cl[a], static_cast<int>(std::ceil(q[a] - rho)));
              h[a] = std::min(ch[a], static_cast<int>(std::floor(q[a] + rho)));
            }
            for (int u = l[0]; u <= h[0]; ++u) {
              const double dx2 = (u - q[0]) * (u - q[0]);
              for (int v = l[1]; v <= h[1]; ++v) {
                const double dxy2 = dx2 + (v - q[1]) * (v - q[1]);
                if (dxy2 >= rho2) continue;
                std::size_t j = at(u, v, l[2]);
                for (int w = l[2]; w <= h[2]; ++w, ++j) {
                  if (!(phi[j] < 0.0f)) continue;
                  const float s2 = static_cast<float>(dxy2 + (w - q[2]) * (w - q[2]));
                  if (s2 < d2[j]) d2[j] = s2;
                }
              }
            }
          };
          // The block's balls by cells of the window, to ask whether a point is inside one.
          double rmax = 0.0;
          for (Index n : list) rmax = std::max(rmax, balls[n].R);
          const int cs = std::max(4, static_cast<int>(std::ceil(rmax)));
          int cn[3];
          for (int a = 0; a < 3; ++a) cn[a] = (wn[a] + cs - 1) / cs;
          std::vector<std::vector<Index>> cell(static_cast<std::size_t>(cn[0]) * cn[1] * cn[2]);
          for (Index n : list) {
            const Ball& bb = balls[n];
            const double pc[3] = {bb.x - w0[0], bb.y - w0[1], bb.z - w0[2]};
            int l[3], h[3];
            for (int a = 0; a < 3; ++a) {
              l[a] = std::clamp(static_cast<int>(std::floor((pc[a] - bb.R) / cs)), 0, cn[a] - 1);
              h[a] = std::clamp(static_cast<int>(std::floor((pc[a] + bb.R) / cs)), 0, cn[a] - 1);
            }
            for (int u = l[0]; u <= h[0]; ++u)
              for (int v = l[1]; v <= h[1]; ++v)
                for (int w = l[2]; w <= h[2]; ++w) cell[(static_cast<std::size_t>(u) * cn[1] + v) * cn[2] + w].push_back(n);
          }
          const auto covered = [&](const double* q, Index k, Index j) {  // q in window coordinates
            int c[3];
            for (int a = 0; a < 3; ++a) {
              c[a] = static_cast<int>(std::floor(q[a] / cs));
              if (c[a] < 0 || c[a] >= cn[a]) return false;
            }
            for (Index n : cell[(static_cast<std::size_t>(c[0]) * cn[1] + c[1]) * cn[2] + c[2]]) {
              if (n == k || n == j) continue;
              const Ball& bb = balls[n];
              const double dx = q[0] + w0[0] - bb.x, dy = q[1] + w0[1] - bb.y, dz = q[2] + w0[2] - bb.z;
              if (dx * dx + dy * dy + dz * dz < bb.R * bb.R) return true;
            }
            return false;
          };
          for (int x = 0; x < wn[0]; ++x)
            for (int y = 0; y < wn[1]; ++y) {
              std::size_t i = at(x, y, 0);
              for (int z = 0; z < wn[2]; ++z, ++i) {
                const float e = phi[i];
                if (!(e >= 0.0f && e <= E)) continue;
                const Ball& b = balls[arg[i]];
                const double vx = x + w0[0] - b.x, vy = y + w0[1] - b.y, vz = z + w0[2] - b.z;
                const double f = b.R / (e + b.R);
                const double q[3] = {b.x + f * vx - w0[0], b.y + f * vy - w0[1], b.z + f * vz - w0[2]};
                scatter(q);
                // Where the face neighbour's nearest ball is another, the crease between the two:
                // the point of their circle of intersection nearest this voxel, when no third ball covers it.
                const int nx[3] = {x + 1, y, z}, ny[3] = {x, y + 1, z}, nz[3] = {x, y, z + 1};
                for (const int* nb : {nx, ny, nz}) {
                  if (nb[0] >= wn[0] || nb[1] >= wn[1] || nb[2] >= wn[2]) continue;
                  const std::size_t o = at(nb[0], nb[1], nb[2]);
                  if (!(phi[o] >= 0.0f && phi[o] <= E) || arg[o] == arg[i]) continue;
                  const Ball& c = balls[arg[o]];
                  const double ux = c.x - b.x, uy = c.y - b.y, uz = c.z - b.z;
                  const double D = std::sqrt(ux * ux + uy * uy + uz * uz);
                  if (!(D > std::fabs(b.R - c.R)) || D >= b.R + c.R) continue;
                  const double along = (D * D + b.R * b.R - c.R * c.R) / (2.0 * D), rc2 = b.R * b.R - along * along;
                  if (rc2 <= 0.0) continue;
                  const double ex = ux / D, ey = uy / D, ez = uz / D;
                  const double mx = b.x + along * ex, my = b.y + along * ey, mz = b.z + along * ez;
                  // Midpoint of the two voxels, projected on the circle.
                  double wx = x + 0.5 * (nb[0] - x) + w0[0] - mx, wy = y + 0.5 * (nb[1] - y) + w0[1] - my,
                         wz = z + 0.5 * (nb[2] - z) + w0[2] - mz;
                  const double t = wx * ex + wy * ey + wz * ez;
                  wx -= t * ex, wy -= t * ey, wz -= t * ez;
                  const double wl = std::sqrt(wx * wx + wy * wy + wz * wz);
                  if (wl < 1e-9) continue;
                  const double g = std::sqrt(rc2) / wl;
                  const double p[3] = {mx + g * wx - w0[0], my + g * wy - w0[1], mz + g * wz - w0[2]};
                  if (covered(p, arg[i], arg[o])) continue;
                  scatter(p);
                }
              }
            }
        }
        // 3. The core's values: d - (distance to the union's surface) inside it, d + phi outside; the band's voxels set active.
        for (int x = halo; x < wn[0] - halo; ++x)
          for (int y = halo; y < wn[1] - halo; ++y) {
            std::size_t i = at(x, y, halo);
            for (int z = halo; z < wn[2] - halo; ++z, ++i) {
              double m;
              if (d <= 0.0) m = phi[i];
              else if (phi[i] >= 0.0f) m = d + phi[i];
              else m = d - std::sqrt(static_cast<double>(d2[i]));
              if (std::fabs(m) < band) acc.setValueOn(openvdb::Coord(static_cast<int>(x + w0[0]), static_cast<int>(y + w0[1]), static_cast<int>(z + w0[2])) - shift, static_cast<float>(m * voxel));
            }
          }
      }
  openvdb::tools::signedFloodFill(grid->tree());
  return grid;
}

// Appends the skin of one piece (`count` objects from `members`) to `mesh`.
void append_piece(const World& world, const Index* members, std::size_t count, double voxel, double blend,
                  int smooth, TriangleMesh& mesh) {
  const openvdb::FloatGrid::Ptr grid = closing_level_set(world, members, count, voxel, blend);
  if (grid->activeVoxelCount() == 0) return;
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
                   std::max(0, options.smooth), skin.mesh);
      if (skin.mesh.triangles.size() == before) continue;  // too small to reach a voxel centre
      skin.piece_triangles.push_back(static_cast<Index>(skin.mesh.triangles.size()));
      skin.piece_material.push_back(world.objects.material[members[offset[p]]]);
    }
  });
  return skin;
}

}  // namespace sculpt
