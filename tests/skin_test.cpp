// The skin of the material (skin.h), checked on the mesh itself rather than
// on the builder's own bookkeeping: the default bar's skin is one closed,
// consistently wound surface close to the outer spheres and enclosing every
// object; it follows the material as it moves; after the cut demo it is two
// closed surfaces, one per severed piece; the thread count does not change it.
#include "check.h"

#include <sculpt/key_script.h>
#include <sculpt/mesh_export.h>
#include <sculpt/mesh_import.h>
#include <sculpt/mesh_fill.h>
#include <sculpt/scene_loader.h>
#include <sculpt/skin.h>

#include "session.h"

#include <algorithm>
#include <cstdio>
#include <map>
#include <numeric>
#include <string>
#include <utility>

using namespace sculpt;

namespace {

const std::string kDemos = std::string(SCULPT_SOURCE_DIR) + "/assets/demos/";

// Edge-connected parts of a triangle mesh, and whether every edge is shared
// by exactly two triangles that run along it in opposite directions.
struct Topology {
  std::size_t parts = 0;
  std::size_t bad_edges = 0;  // used by 1 or more than 2 triangles, or twice the same way
  std::vector<std::size_t> part_of_triangle;
};

Topology topology(const TriangleMesh& mesh) {
  Topology out;
  std::map<std::pair<Index, Index>, std::vector<std::pair<std::size_t, bool>>> edges;  // (lo, hi) -> (triangle, lo->hi)
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const Index a = mesh.triangles[t][k], b = mesh.triangles[t][(k + 1) % 3];
      edges[{std::min(a, b), std::max(a, b)}].push_back({t, a < b});
    }
  }
  std::vector<std::size_t> parent(mesh.triangles.size());
  std::iota(parent.begin(), parent.end(), 0);
  const auto find = [&](std::size_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (const auto& [edge, uses] : edges) {
    if (uses.size() != 2 || uses[0].second == uses[1].second) ++out.bad_edges;
    for (std::size_t u = 1; u < uses.size(); ++u) parent[find(uses[u].first)] = find(uses[0].first);
  }
  out.part_of_triangle.resize(mesh.triangles.size());
  std::map<std::size_t, std::size_t> number;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const std::size_t r = find(t);
    if (!number.count(r)) number[r] = number.size();
    out.part_of_triangle[t] = number[r];
  }
  out.parts = number.size();
  return out;
}

// Signed distance of p from the surface of the union of the material's spheres, m.
double sphere_union_distance(const World& w, const Vec3& p) {
  double d = 1e30;
  for (Index i = 0; i < w.objects.size(); ++i) {
    if (w.objects.group[i] != kNoGroup) continue;
    d = std::min(d, (p - w.objects.position[i]).norm() - w.objects.radius[i]);
  }
  return d;
}

World play(World world, const std::string& keys) {
  SessionOptions o;
  o.window = false;
  o.ratio = 0.0;
  o.threads = 2;
  o.quiet = true;
  o.script = read_key_script(keys);
  std::vector<KeyEvent> kept;  // no P (screenshots) in tests
  for (const KeyEvent& e : o.script->events)
    if (e.key != Key::kP) kept.push_back(e);
  o.script->events = kept;
  World out;
  CHECK(run_session(std::move(world), o, &out) == 0);
  return out;
}

void test_default_bar_skin() {
  const World w = load_default_scene();
  const double spacing = 0.01;  // the bar's lattice spacing (default.toml)
  const Skin skin = build_skin(w);
  const Topology top = topology(skin.mesh);
  std::printf("default bar skin: %zu vertices, %zu triangles, %u pieces, voxel %.4g m\n", skin.mesh.positions.size(),
              skin.mesh.triangles.size(), skin.pieces(), skin.voxel);
  CHECK(skin.pieces() == 1);
  CHECK(top.parts == 1);
  CHECK(top.bad_edges == 0);
  CHECK(skin.mesh.triangles.size() > 1000);  // a surface, not a box
  // Close to the outer spheres: every vertex within half a spacing of their surface.
  double worst = 0.0;
  for (const Vec3& p : skin.mesh.positions) worst = std::max(worst, std::fabs(sphere_union_distance(w, p)));
  std::printf("  farthest vertex from the spheres' surface: %.4g m (%.2f spacings)\n", worst, worst / spacing);
  CHECK(worst < 0.5 * spacing);
  // Closed and outward: its volume is about the bar's (17 x 5 x 5 cells of 1 cm,
  // grown by the spheres' overhang), and every object of the bar is inside it.
  // The spheres' box is 17.1 x 5.1 x 5.1 cm; the skin rounds its edges and
  // lies a little below the spheres' tops between them.
  const double volume = mesh_volume(skin.mesh), box = 0.171 * 0.051 * 0.051;
  std::printf("  volume %.4g m^3 (%.3f of the spheres' box)\n", volume, volume / box);
  CHECK(volume > 0.85 * box && volume < box);
  const WindingNumber winding(skin.mesh);
  Index outside = 0, bar = 0;
  for (Index i = 0; i < w.objects.size(); ++i) {
    if (w.objects.group[i] != kNoGroup) continue;
    ++bar;
    if (winding.exact(w.objects.position[i]) < 0.5) ++outside;
  }
  CHECK(bar == 425);
  CHECK(outside == 0);
  // Smooth where the spheres are studded: on the middle of the bar's top face
  // the spheres' tops dip by 3 mm between neighbours; the skin's vertices there
  // lie within a tenth of a spacing of one height.
  double high = -1e30;
  for (const Vec3& p : skin.mesh.positions) high = std::max(high, p.z());
  double low = high;
  for (const Vec3& p : skin.mesh.positions) {
    const bool middle = p.x() > 0.04 && p.x() < 0.12 && std::fabs(p.y()) < 0.01;
    if (middle && p.z() > high - 0.5 * spacing) low = std::min(low, p.z());
  }
  std::printf("  top face: heights within %.3g m\n", high - low);
  CHECK(high - low < 0.1 * spacing);
}

void test_skin_follows_the_material() {
  // To a fraction of a voxel: the voxels stay where they are in space.
  World w = load_default_scene();
  const Skin first = build_skin(w);
  const double tol = 0.1 * first.voxel;
  const Box before = mesh_bounds(first.mesh);
  for (Index i = 0; i < w.objects.size(); ++i) {
    if (w.objects.group[i] == kNoGroup) w.objects.position[i] += Vec3(0.0, 0.0, 0.05);
  }
  const Box after = mesh_bounds(build_skin(w).mesh);
  CHECK_NEAR(after.min.z() - before.min.z(), 0.05, tol);
  CHECK_NEAR(after.max.z() - before.max.z(), 0.05, tol);
  CHECK_NEAR(after.min.x(), before.min.x(), tol);
}

void test_skin_splits_after_the_cut() {
  const World start = load_scene_file(kDemos + "cut.toml");
  const World w = play(start, kDemos + "cut.keys");
  std::vector<Index> component;
  const Index pieces = skin_components(w, component);
  std::vector<Index> size(pieces, 0);
  for (Index c : component)
    if (c != kNoIndex) ++size[c];
  std::sort(size.rbegin(), size.rend());
  std::printf("after the cut: %u pieces of material, largest %u and %u objects\n", pieces, size[0],
              pieces > 1 ? size[1] : 0);
  // Two pieces, the severed halves: what the jaws knocked loose stuck to them.
  CHECK(pieces == 2 && size[1] >= 80);
  const Skin skin = build_skin(w);
  const Topology top = topology(skin.mesh);
  std::printf("  skin: %zu triangles in %zu closed parts (%zu bad edges)\n", skin.mesh.triangles.size(), top.parts,
              top.bad_edges);
  CHECK(top.bad_edges == 0);
  CHECK(top.parts == pieces);
  CHECK(skin.pieces() == pieces);
  // The two large parts: each closed part's own volume is positive and of its piece's size.
  std::vector<TriangleMesh> part(top.parts);
  for (std::size_t t = 0; t < skin.mesh.triangles.size(); ++t) {
    TriangleMesh& m = part[top.part_of_triangle[t]];
    std::array<Index, 3> tri{};
    for (int k = 0; k < 3; ++k) {
      tri[k] = static_cast<Index>(m.positions.size());
      m.positions.push_back(skin.mesh.positions[skin.mesh.triangles[t][k]]);
    }
    m.triangles.push_back(tri);
  }
  std::vector<double> volumes;
  for (const TriangleMesh& m : part) volumes.push_back(mesh_volume(m));
  std::sort(volumes.rbegin(), volumes.rend());
  CHECK(volumes.back() > 0.0);
  // Two large closed surfaces, of the two severed pieces (each >= 80 cells of
  // 1 cm^3); the rest are crumbs of a few objects knocked off by the jaws.
  std::size_t large = 0;
  for (double v : volumes) large += v > 20e-6;
  CHECK(large == 2);
  CHECK(volumes.size() >= 2 && volumes[1] > 80 * 1e-6 * 0.8);
  std::printf("  the two large parts: %.3g and %.3g m^3\n", volumes[0], volumes.size() > 1 ? volumes[1] : 0.0);
}

void test_coarse_skin_matches_a_fine_one() {
  // The default voxels (0.7 radii) against voxels of 0.25 radii (the bar 124
  // voxels long: two blocks of the level set, so their seam is crossed):
  // the same closing, so about the same volume, one closed part, and no
  // vertex farther than half a spacing from the spheres' surface.
  const World w = load_default_scene();
  SkinOptions fine;
  fine.voxel = 0.25;
  const Skin a = build_skin(w), b = build_skin(w, fine);
  const Topology top = topology(b.mesh);
  CHECK(top.parts == 1);
  CHECK(top.bad_edges == 0);
  double worst = 0.0;
  for (const Vec3& p : b.mesh.positions) worst = std::max(worst, std::fabs(sphere_union_distance(w, p)));
  CHECK(worst < 0.5 * 0.01);
  const double va = mesh_volume(a.mesh), vb = mesh_volume(b.mesh);
  std::printf("skin volume: %.4g m^3 at voxel %.3g m, %.4g m^3 at voxel %.3g m (%.2f%%)\n", va, a.voxel, vb, b.voxel,
              100.0 * (va / vb - 1.0));
  CHECK(std::fabs(va / vb - 1.0) < 0.02);
}

void test_thread_count_does_not_change_the_skin() {
  const World w = load_default_scene();
  SkinOptions one, two;
  one.threads = 1;
  two.threads = 2;
  const Skin a = build_skin(w, one), b = build_skin(w, two);
  CHECK(a.mesh.positions == b.mesh.positions);
  CHECK(a.mesh.triangles == b.mesh.triangles);
}

void test_exported_skins_read_back() {
  // Every export format, read back through assimp (welded by position): the
  // same vertices and triangles, so the skin has no duplicate or loose vertex.
  const Skin skin = build_skin(load_default_scene());
  for (const char* path : {"skin_out.obj", "skin_out.stl", "skin_out.ply", "skin_out.glb", "skin_out.gltf"}) {
    export_mesh(skin.mesh, path);
    const TriangleMesh back = import_mesh(path);
    std::printf("%s: %zu vertices, %zu triangles (skin: %zu, %zu)\n", path, back.positions.size(), back.triangles.size(),
                skin.mesh.positions.size(), skin.mesh.triangles.size());
    CHECK(back.positions.size() == skin.mesh.positions.size());
    CHECK(back.triangles.size() == skin.mesh.triangles.size());
  }
}

void test_empty_world_has_no_skin() {
  World w;
  const Skin skin = build_skin(w);
  CHECK(skin.pieces() == 0);
  CHECK(skin.mesh.triangles.empty());
}

}  // namespace

int main() {
  RUN_TEST(test_default_bar_skin);
  RUN_TEST(test_skin_follows_the_material);
  RUN_TEST(test_skin_splits_after_the_cut);
  RUN_TEST(test_coarse_skin_matches_a_fine_one);
  RUN_TEST(test_thread_count_does_not_change_the_skin);
  RUN_TEST(test_exported_skins_read_back);
  RUN_TEST(test_empty_world_has_no_skin);
  return check_exit_code();
}
