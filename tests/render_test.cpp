// Rendering: PNG files, the camera, scene building and the OSMesa renderer,
// checked on the pixels. The default scene is drawn, written as a PNG, read
// back with libpng, and the pixels where the camera projects the bar, the
// wall and the manipulators are checked; moving an object moves its pixels; a
// broken bar shows a gap. Also the command line: `sculpt render` and
// `sculpt run --frames`.
//
// Skipped (exit 77) only when no OSMesa context can be made at all.
#include <sculpt/camera.h>
#include <sculpt/draw_scene.h>
#include <sculpt/draw_surface.h>
#include <sculpt/png_file.h>
#include <sculpt/renderer.h>
#include <sculpt/scene_loader.h>
#include <sculpt/state_file.h>

#include <sys/wait.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "check.h"
#include "run_command.h"

namespace {

using namespace sculpt;

constexpr int kWidth = 800;
constexpr int kHeight = 450;

Renderer* g_renderer = nullptr;

// --- colours -----------------------------------------------------------------

int brightness(const Rgba8& p) { return (p[0] + p[1] + p[2]) / 3; }

// The clay of the default scene (0.85, 0.55, 0.35): red well above blue.
bool is_clay(const Rgba8& p) { return p[0] > 45 && p[0] * 10 > p[2] * 13 && p[0] > p[1]; }

// The steel (0.55, 0.6, 0.68): blue at least red, brighter than the background.
bool is_steel(const Rgba8& p) { return p[2] >= p[0] && brightness(p) > 70 && !is_clay(p); }

// --- helpers -----------------------------------------------------------------

struct Frame {
  World world;
  SceneBuilder builder;
  DrawScene scene;
  Camera camera;
  Image image;
};

// Renders `f.world` with f.camera (fitted and the ground placed at the first call).
void render(Frame& f, bool first, const SceneOptions& options = SceneOptions{}) {
  f.builder.build(f.world, options, nullptr, f.scene, /*keep_ground=*/!first);
  if (first) f.camera = fit_camera(f.scene.bounds, static_cast<double>(kWidth) / kHeight);
  f.image = g_renderer->render(f.scene, f.camera);
}

Frame default_frame() {
  Frame f;
  f.world = load_default_scene();
  render(f, true);
  return f;
}

// The pixel where world point p lands, or false when it is off the image.
bool pixel_at(const Frame& f, const Vec3& p, Rgba8& out) {
  const auto q = f.camera.project(p, f.image.width, f.image.height);
  if (!q) return false;
  const int x = static_cast<int>(std::floor(q->x)), y = static_cast<int>(std::floor(q->y));
  if (!f.image.contains(x, y)) return false;
  out = f.image.at(x, y);
  return true;
}

std::vector<Index> objects_of_group(const World& w, const std::string& name) {
  std::vector<Index> out;
  Index g = kNoIndex;
  for (Index i = 0; i < w.group_names.size(); ++i) {
    if (w.group_names[i] == name) g = i;
  }
  for (Index i = 0; i < w.objects.size(); ++i) {
    if (g != kNoIndex && w.objects.group[i] == g) out.push_back(i);
  }
  return out;
}

std::vector<Index> bar_objects(const World& w, bool fixed) {
  const Index clay = w.find_material("clay");
  std::vector<Index> out;
  for (Index i = 0; i < w.objects.size(); ++i) {
    if (w.objects.material[i] == clay && (w.objects.fixed[i] != 0) == fixed) out.push_back(i);
  }
  return out;
}

// Fraction of the objects whose projected centre pixel satisfies `test`.
template <class Test>
double fraction_at_objects(const Frame& f, const std::vector<Index>& ids, Test test) {
  int hits = 0, seen = 0;
  for (Index i : ids) {
    Rgba8 p;
    if (!pixel_at(f, f.world.objects.position[i], p)) continue;
    ++seen;
    hits += test(p) ? 1 : 0;
  }
  return seen == 0 ? 0.0 : static_cast<double>(hits) / seen;
}

// --- PNG ---------------------------------------------------------------------

void test_png_round_trip() {
  Image img;
  img.resize(37, 21);
  for (std::size_t i = 0; i < img.rgba.size(); ++i) img.rgba[i] = static_cast<std::uint8_t>(i * 7 + i / 13);
  for (int level : {0, 1, 6, 9}) {
    write_png("render_round_trip.png", img, level);
    const Image back = read_png("render_round_trip.png");
    CHECK(back.width == 37 && back.height == 21);
    CHECK(back.rgba == img.rgba);
  }
  bool threw = false;
  try {
    read_png("render_test_no_such_file.png");
  } catch (const InputError& e) {
    threw = std::string(e.what()).find("render_test_no_such_file.png") != std::string::npos;
  }
  CHECK(threw);
  std::ofstream("render_not_a_png.png") << "this is not a PNG file";
  threw = false;
  try {
    read_png("render_not_a_png.png");
  } catch (const InputError&) {
    threw = true;
  }
  CHECK(threw);
  threw = false;
  try {
    write_png("/proc/no/such/dir/x.png", img);
  } catch (const IoError& e) {
    threw = std::string(e.what()).find("/proc/no/such/dir/x.png") != std::string::npos;
  }
  CHECK(threw);
}

// --- camera ------------------------------------------------------------------

void test_camera() {
  Camera cam;
  cam.target = Vec3(1.0, 2.0, 3.0);
  cam.distance = 4.0;
  const auto c = cam.project(cam.target, 640, 480);
  CHECK(c.has_value());
  CHECK_NEAR(c->x, 320.0, 1e-9);
  CHECK_NEAR(c->y, 240.0, 1e-9);
  CHECK_NEAR((cam.eye() - cam.target).norm(), 4.0, 1e-12);
  // z is up: a point above the target is higher in the image (smaller row).
  CHECK(cam.project(cam.target + Vec3(0, 0, 0.1), 640, 480)->y < 240.0);
  CHECK(cam.project(cam.target + 0.1 * cam.right(), 640, 480)->x > 320.0);
  CHECK(!cam.project(cam.eye() - cam.forward(), 640, 480).has_value());  // behind the eye

  const Vec3 eye0 = cam.eye();
  cam.orbit(0.3, 0.1);
  CHECK((cam.eye() - eye0).norm() > 0.1);
  CHECK_NEAR((cam.eye() - cam.target).norm(), 4.0, 1e-12);
  cam.orbit(0.0, 10.0);  // elevation stays below the pole
  CHECK(cam.elevation < 1.56 && cam.up().z() > 0.0);
  cam.zoom(2.0);
  CHECK_NEAR(cam.distance, 2.0, 1e-12);
  const Vec3 t0 = cam.target;
  cam.pan(0.25, 0.0);
  CHECK((cam.target - t0).dot(cam.right()) > 0.0);
  CHECK_NEAR((cam.target - t0).norm(), 0.25 * 2.0 * 2.0 * std::tan(0.5 * cam.fov_y), 1e-9);

  // A fitted view holds every corner of the box, and fills it along one side.
  const Box box{Vec3(-0.3, -0.1, 0.0), Vec3(0.5, 0.2, 0.4)};
  const Camera fit = fit_camera(box, 16.0 / 9.0);
  double x_lo = 1e9, x_hi = -1e9, y_lo = 1e9, y_hi = -1e9;
  for (int i = 0; i < 8; ++i) {
    const Vec3 p(i & 1 ? box.max.x() : box.min.x(), i & 2 ? box.max.y() : box.min.y(),
                 i & 4 ? box.max.z() : box.min.z());
    const auto q = fit.project(p, 1600, 900);
    CHECK(q.has_value());
    x_lo = std::min(x_lo, q->x);
    x_hi = std::max(x_hi, q->x);
    y_lo = std::min(y_lo, q->y);
    y_hi = std::max(y_hi, q->y);
  }
  CHECK(x_lo >= -1.0 && x_hi <= 1601.0 && y_lo >= -1.0 && y_hi <= 901.0);
  CHECK(x_hi - x_lo > 0.6 * 1600 || y_hi - y_lo > 0.6 * 900);
  // From above, on the +y side and the +x end, z up.
  CHECK(fit.eye().z() > box.max.z() && fit.eye().y() > box.max.y() && fit.eye().x() > box.max.x());
}

// --- scene building ----------------------------------------------------------

void test_scene_building() {
  const World w = load_default_scene();
  SceneBuilder builder;
  DrawScene scene;
  builder.build(w, SceneOptions{}, nullptr, scene);
  // The bar is 17 x 5 x 5: its 15 x 3 x 3 interior is hidden.
  CHECK(scene.culled == 135);
  CHECK(scene.spheres.size() == 425 - 135);
  // The wall and the three manipulators are boxes, axis-aligned, around their spheres.
  CHECK(scene.boxes.size() == 4);
  for (const DrawBox& b : scene.boxes) {
    CHECK((b.axes - Eigen::Matrix3f::Identity()).norm() < 1e-5f);
    CHECK(b.group < w.group_names.size());
  }
  for (const DrawBox& b : scene.boxes) {
    if (w.group_names[b.group] == "manipulator-1") {
      CHECK_NEAR(b.center.x(), 0.13, 1e-6);
      CHECK_NEAR(b.center.z(), 0.15, 1e-6);
      CHECK_NEAR(b.half_extent.x(), 0.01 + 0.0055, 1e-6);
    }
    if (w.group_names[b.group] == "wall") CHECK_NEAR(b.half_extent.x(), 0.0055, 1e-6);
  }
  // Fixed objects are marked.
  int fixed_marked = 0;
  for (const DrawSphere& s : scene.spheres) fixed_marked += (s.color[3] & kSphereFixed) ? 1 : 0;
  CHECK(fixed_marked == 25);
  CHECK(scene.ground.z < scene.bounds.min.z());
  CHECK(scene.text.size() >= 2);
  CHECK(scene.lines.empty());

  // Connections as lines: every connection not inside a box; spheres shrink, none hidden.
  SceneOptions lines;
  lines.connections = true;
  builder.build(w, lines, nullptr, scene);
  CHECK(scene.culled == 0);
  std::size_t outside_boxes = 0;
  for (Index c = 0; c < w.connections.size(); ++c) {
    outside_boxes += w.objects.group[w.connections.a[c]] == kNoGroup ||
                     w.objects.group[w.connections.b[c]] == kNoGroup;
  }
  CHECK(outside_boxes > 2000);
  CHECK(scene.lines.size() == 2 * outside_boxes);
  CHECK(scene.spheres[0].radius < 0.5f * 0.0055f);

  // A rotated lattice block: its interior is still found hidden.
  const World rotated = load_scene_text(R"(
[[material]]
name = "m"
[[block]]
material = "m"
counts = [5, 5, 7]
spacing = 0.01
radius = 0.0055
center = [0.0, 0.0, 0.0]
rotation = [31.0, 47.0, 12.0]
)", "rotated.toml");
  builder.build(rotated, SceneOptions{}, nullptr, scene);
  CHECK(scene.culled == 3 * 3 * 5);

  // A rotated rigid group: its box turns with it (not the larger axis-aligned box).
  const World turned = load_scene_text(R"(
[[material]]
name = "m"
[[block]]
material = "m"
counts = [3, 3, 3]
spacing = 0.01
radius = 0.0055
center = [0.1, 0.2, 0.3]
rotation = [20.0, 0.0, 35.0]
fixed = true
group = "g"
)", "turned.toml");
  builder.build(turned, SceneOptions{}, nullptr, scene);
  CHECK(scene.boxes.size() == 1 && scene.spheres.empty());
  if (scene.boxes.size() == 1) {
    const DrawBox& b = scene.boxes[0];
    CHECK((b.axes.transpose() * b.axes - Eigen::Matrix3f::Identity()).norm() < 1e-5f);
    CHECK(b.axes.determinant() > 0.99f);
    for (int k = 0; k < 3; ++k) CHECK_NEAR(b.half_extent[k], 0.0155, 1e-5);
    CHECK((b.center - Eigen::Vector3f(0.1f, 0.2f, 0.3f)).norm() < 1e-5f);
    CHECK((b.axes - Eigen::Matrix3f::Identity()).norm() > 0.3f);
    for (Index i = 0; i < turned.objects.size(); ++i) {
      const Eigen::Vector3f local = b.axes.transpose() * (turned.objects.position[i].cast<float>() - b.center);
      CHECK((local.cwiseAbs() - b.half_extent).maxCoeff() < -0.0055f + 1e-5f);
    }
  }

  // Colour by strain: a stretched bar turns red, a compressed one blue.
  World stretched = w;
  const Index clay = stretched.find_material("clay");
  for (Index i = 0; i < stretched.objects.size(); ++i) {
    if (stretched.objects.material[i] == clay) stretched.objects.position[i].x() *= 1.04;
  }
  SceneOptions strain;
  strain.color_mode = ColorMode::kStrain;
  builder.build(stretched, strain, nullptr, scene);
  int red = 0;
  for (const DrawSphere& s : scene.spheres) red += s.color[0] > 150 && s.color[2] < 100 ? 1 : 0;
  CHECK(red > 200);
  SceneOptions load;
  load.color_mode = ColorMode::kLoad;
  builder.build(stretched, load, nullptr, scene);  // 4% of 1 cm at 5000 N/m is 2 N: half of tolerance 4 N
  int yellowish = 0;
  for (const DrawSphere& s : scene.spheres) yellowish += s.color[0] > 150 && s.color[1] > 100 ? 1 : 0;
  CHECK(yellowish > 200);
}

// --- the renderer --------------------------------------------------------------

void test_default_scene_pixels() {
  Frame f = default_frame();
  CHECK(f.image.width == kWidth && f.image.height == kHeight);
  write_png("render_default.png", f.image);
  const Image back = read_png("render_default.png");
  CHECK(back.width == kWidth && back.height == kHeight);
  CHECK(back.rgba == f.image.rgba);

  // Not blank: many colours, much of the frame differs from the background.
  std::set<std::uint32_t> colours;
  const Rgba8 bg = back.at(kWidth - 1, 0);  // top right: background
  int differing = 0;
  for (int y = 0; y < kHeight; ++y) {
    for (int x = 0; x < kWidth; ++x) {
      const Rgba8 p = back.at(x, y);
      colours.insert(p[0] | p[1] << 8 | p[2] << 16);
      differing += std::abs(p[0] - bg[0]) + std::abs(p[1] - bg[1]) + std::abs(p[2] - bg[2]) > 30;
    }
  }
  CHECK(colours.size() > 500);
  CHECK(differing > kWidth * kHeight / 5);

  // The bar's pixels lie where the camera projects its objects.
  const std::vector<Index> bar = bar_objects(f.world, false);
  const double clay_at_bar = fraction_at_objects(f, bar, is_clay);
  std::printf("  bar objects on clay pixels: %.3f\n", clay_at_bar);
  CHECK(clay_at_bar > 0.8);
  // The rest are behind manipulator-2, which stands in front of the bar's middle.
  const double clay_or_steel =
      fraction_at_objects(f, bar, [](const Rgba8& p) { return is_clay(p) || is_steel(p); });
  CHECK(clay_or_steel > 0.97);
  // Fixed objects are marked: the bar drawn as if all of it were fixed is darker.
  {
    Frame pinned;
    pinned.world = f.world;
    pinned.camera = f.camera;
    pinned.scene.ground = f.scene.ground;
    for (Index i : bar) pinned.world.objects.set_fixed(i, true);
    render(pinned, false);
    double free_light = 0, fixed_light = 0;
    int n = 0;
    for (Index i : bar) {
      Rgba8 a, b;
      if (!pixel_at(f, f.world.objects.position[i], a)) continue;
      pixel_at(pinned, f.world.objects.position[i], b);
      free_light += brightness(a);
      fixed_light += brightness(b);
      ++n;
    }
    CHECK(n > 100);
    CHECK(fixed_light < 0.75 * free_light);
  }

  // The wall and each manipulator: steel pixels at their objects' centres, and
  // those pixels change when the group is taken out of the scene.
  for (const char* name : {"wall", "manipulator-1", "manipulator-2", "manipulator-3"}) {
    const std::vector<Index> ids = objects_of_group(f.world, name);
    CHECK(!ids.empty());
    const double steel = fraction_at_objects(f, ids, is_steel);
    std::printf("  %s objects on steel pixels: %.3f\n", name, steel);
    CHECK(steel > 0.4);
    Frame without;
    without.world = f.world;
    without.camera = f.camera;
    without.scene.ground = f.scene.ground;
    for (Index i : ids) without.world.objects.position[i].z() -= 100.0;
    render(without, false);
    int changed = 0, seen = 0;
    for (Index i : ids) {
      Rgba8 a, b;
      if (!pixel_at(f, f.world.objects.position[i], a)) continue;
      pixel_at(without, f.world.objects.position[i], b);
      ++seen;
      changed += std::abs(a[0] - b[0]) + std::abs(a[1] - b[1]) + std::abs(a[2] - b[2]) > 30;
    }
    std::printf("  %s: %d of %d centre pixels change without it\n", name, changed, seen);
    CHECK(seen > 0 && changed > seen / 2);
  }
}

void test_moved_object_moves_its_pixels() {
  Frame f = default_frame();
  const Image before = f.image;
  // The top front corner of the free end, moved 4 cm further out along +x.
  Index corner = kNoIndex;
  const Index clay = f.world.find_material("clay");
  for (Index i = 0; i < f.world.objects.size(); ++i) {
    if (f.world.objects.material[i] != clay) continue;
    const Vec3& p = f.world.objects.position[i];
    if (corner == kNoIndex || p.x() > f.world.objects.position[corner].x() + 1e-9 ||
        (std::abs(p.x() - f.world.objects.position[corner].x()) < 1e-9 &&
         p.z() - p.y() > f.world.objects.position[corner].z() - f.world.objects.position[corner].y())) {
      corner = i;
    }
  }
  CHECK(corner != kNoIndex);
  const Vec3 to = f.world.objects.position[corner] + Vec3(0.04, 0.0, 0.0);
  Rgba8 p;
  CHECK(pixel_at(f, to, p));
  CHECK(!is_clay(p));  // empty space before
  f.world.objects.position[corner] = to;
  render(f, false);
  CHECK(pixel_at(f, to, p));
  CHECK(is_clay(p));  // the object is there now
  int changed = 0;
  for (std::size_t i = 0; i < before.rgba.size(); ++i) changed += before.rgba[i] != f.image.rgba[i];
  CHECK(changed > 100);
}

void test_broken_bar_shows_a_gap() {
  Frame f = default_frame();
  World& w = f.world;
  const Index clay = w.find_material("clay");
  // Break the bar between its columns at x = 0.10 and 0.11 (the connections
  // across are removed), and move the free part 6 cm further out.
  const double split = 0.105, shift = 0.06;
  const auto in_far_part = [&](Index i) {
    return w.objects.material[i] == clay && w.objects.position[i].x() > split;
  };
  // Around the bar's axis, halfway between the two faces of the break to be.
  const double gap_mid = 0.5 * ((0.10 + 0.0055) + (0.11 + shift - 0.0055));
  const auto clay_in_gap = [&](int& samples) {
    int clay_pixels = 0;
    samples = 0;
    for (double y = -0.01; y <= 0.0101; y += 0.005) {
      for (double z = 0.09; z <= 0.1101; z += 0.005) {
        Rgba8 p;
        if (!pixel_at(f, Vec3(gap_mid, y, z), p)) continue;
        ++samples;
        clay_pixels += is_clay(p) ? 1 : 0;
      }
    }
    return clay_pixels;
  };
  int samples = 0;
  const int clay_before = clay_in_gap(samples);
  CHECK(samples == 25);
  CHECK(clay_before >= 20);  // the whole bar is there

  std::vector<std::uint8_t> keep(w.connections.size(), 1);
  for (Index c = 0; c < w.connections.size(); ++c) {
    keep[c] = in_far_part(w.connections.a[c]) == in_far_part(w.connections.b[c]);
  }
  w.connections.compact(keep);
  std::vector<Index> far;
  for (Index i = 0; i < w.objects.size(); ++i) {
    if (in_far_part(i)) far.push_back(i);
  }
  for (Index i : far) w.objects.position[i].x() += shift;
  render(f, false);
  write_png("render_broken.png", f.image);

  const int clay_after = clay_in_gap(samples);
  std::printf("  clay pixels in the gap: %d of %d before the break, %d after\n", clay_before,
              samples, clay_after);
  CHECK(clay_after == 0);
  // Both parts are still drawn where they are.
  std::vector<Index> near_free;
  for (Index i : bar_objects(w, false)) {
    if (!in_far_part(i)) near_free.push_back(i);
  }
  CHECK(fraction_at_objects(f, near_free, is_clay) > 0.8);
  CHECK(fraction_at_objects(f, far, is_clay) > 0.8);
  // The faces at the break are no longer inside: fewer hidden objects.
  CHECK(f.scene.culled < 135);
}

void test_mesh_is_drawn() {
  Frame f = default_frame();
  // A green triangle in front of the bar, facing the camera.
  DrawMesh mesh;
  const Vec3 c = f.camera.target - 0.3 * f.camera.distance * f.camera.forward();
  const Vec3 r = 0.05 * f.camera.distance * f.camera.right(), u = 0.05 * f.camera.distance * f.camera.up();
  for (const Vec3& p : {Vec3(c - r - u), Vec3(c + r - u), Vec3(c + u)}) {
    mesh.positions.push_back(p.cast<float>());
    mesh.normals.push_back((-f.camera.forward()).cast<float>());
  }
  mesh.indices = {0, 1, 2};
  mesh.color = Eigen::Vector3f(0.1f, 0.8f, 0.1f);
  f.scene.meshes.push_back(mesh);
  f.image = g_renderer->render(f.scene, f.camera);
  Rgba8 p;
  CHECK(pixel_at(f, c, p));
  CHECK(p[1] > p[0] + 60 && p[1] > p[2] + 60);
}

void test_resize_and_overlay() {
  Frame f = default_frame();
  // The overlay is in the top left: bright text on a dark panel.
  int bright = 0;
  for (int y = 0; y < 40; ++y) {
    for (int x = 0; x < 200; ++x) bright += brightness(f.image.at(x, y)) > 200;
  }
  CHECK(bright > 100);
  SceneOptions bare;
  bare.overlay = false;
  render(f, false, bare);
  int bright_without = 0;
  for (int y = 0; y < 40; ++y) {
    for (int x = 0; x < 200; ++x) bright_without += brightness(f.image.at(x, y)) > 200;
  }
  CHECK(bright_without < bright / 10);
  g_renderer->resize(320, 200);
  f.image = g_renderer->render(f.scene, f.camera);
  CHECK(f.image.width == 320 && f.image.height == 200 && f.image.rgba.size() == 320u * 200u * 4u);
  g_renderer->resize(kWidth, kHeight);
  bool threw = false;
  try {
    g_renderer->resize(0, 10);
  } catch (const RenderError&) {
    threw = true;
  }
  CHECK(threw);
}

// A placed label (a force arrow's value) that would fall on the text panel
// is drawn below it instead, readable, not under the panel's dark glaze and
// among its lines.
void test_label_off_the_panel() {
  Frame f = default_frame();
  DrawScene scene = f.scene;
  CHECK(!scene.text.empty());
  scene.labels.clear();
  const Image with_panel = g_renderer->render(scene, f.camera);
  DrawScene bare = scene;
  bare.text.clear();
  const Image without_panel = g_renderer->render(bare, f.camera);
  // The panel's bottom: the last row whose first column the panel darkens.
  int panel_bottom = -1;
  for (int y = 0; y < kHeight; ++y) {
    if (brightness(with_panel.at(1, y)) + 3 < brightness(without_panel.at(1, y))) panel_bottom = y;
  }
  CHECK(panel_bottom > 10);
  scene.labels.push_back(DrawLabel{Eigen::Vector2f(8.0f, 8.0f), "1.25 N", {255, 0, 0, 255}});
  const Image labelled = g_renderer->render(scene, f.camera);
  const auto red = [](const Rgba8& p) { return p[0] > 200 && p[1] < 60 && p[2] < 60; };
  int red_on_panel = 0, red_below = 0;
  for (int y = 0; y < kHeight; ++y) {
    for (int x = 0; x < kWidth; ++x) {
      if (!red(labelled.at(x, y)) || red(with_panel.at(x, y))) continue;
      if (y <= panel_bottom) {
        ++red_on_panel;
      } else {
        ++red_below;
      }
    }
  }
  std::printf("  a label placed on the panel (bottom row %d): %d of its pixels on it, %d below\n", panel_bottom,
              red_on_panel, red_below);
  CHECK(red_on_panel == 0);
  CHECK(red_below > 20);
}

// A movable label (a force's value) that would fall on the colour legend
// goes clear of it, and two at the same place do not cover each other; a
// fixed label is drawn where it is asked (so the check can fail). The
// legend's text line is left out when the caller draws the bar instead.
void test_label_off_the_legend() {
  Frame f = default_frame();
  DrawScene scene = f.scene;
  scene.labels.clear();
  scene.label_clear.clear();
  append_color_legend(scene, SceneOptions{ColorMode::kStrain}, kWidth, kHeight);
  CHECK(scene.label_clear.size() == 1);
  if (scene.label_clear.empty()) return;
  const PixelRect legend = scene.label_clear.front();
  const Image bare = g_renderer->render(scene, f.camera);
  const Eigen::Vector2f at = legend.min + Eigen::Vector2f(4.0f, 4.0f);
  const auto red = [](const Rgba8& p) { return p[0] > 200 && p[1] < 60 && p[2] < 60; };
  const auto green = [](const Rgba8& p) { return p[1] > 200 && p[0] < 60 && p[2] < 60; };
  struct Count {
    int inside = 0, outside = 0;
    int y0 = 1 << 30, y1 = -1;
  };
  const auto count = [&](const Image& img, const auto& is_ink) {
    Count c;
    for (int y = 0; y < kHeight; ++y) {
      for (int x = 0; x < kWidth; ++x) {
        if (!is_ink(img.at(x, y)) || is_ink(bare.at(x, y))) continue;
        const bool in = x >= legend.min.x() && x < legend.max.x() && y >= legend.min.y() && y < legend.max.y();
        ++(in ? c.inside : c.outside);
        c.y0 = std::min(c.y0, y);
        c.y1 = std::max(c.y1, y);
      }
    }
    return c;
  };
  DrawScene fixed = scene;
  fixed.labels.push_back(DrawLabel{at, "1.25 N", {255, 0, 0, 255}, false});
  const Count f_count = count(g_renderer->render(fixed, f.camera), red);
  DrawScene moved = scene;
  moved.labels.push_back(DrawLabel{at, "1.25 N", {255, 0, 0, 255}, true});
  moved.labels.push_back(DrawLabel{at, "3.50 N", {0, 255, 0, 255}, true});
  const Image moved_image = g_renderer->render(moved, f.camera);
  const Count r_count = count(moved_image, red), g_count = count(moved_image, green);
  std::printf("  labels on the legend: fixed %d pixels on it; movable %d and %d on it, %d and %d off it, rows %d-%d and %d-%d\n",
              f_count.inside, r_count.inside, g_count.inside, r_count.outside, g_count.outside, r_count.y0, r_count.y1,
              g_count.y0, g_count.y1);
  CHECK(f_count.inside > 20);
  CHECK(r_count.inside == 0 && g_count.inside == 0);
  CHECK(r_count.outside > 20 && g_count.outside > 20);
  CHECK(r_count.y1 < g_count.y0 || g_count.y1 < r_count.y0);  // one above the other, not on it

  SceneBuilder builder;
  DrawScene with_line, without_line;
  SceneOptions options;
  options.color_mode = ColorMode::kStrain;
  builder.build(f.world, options, nullptr, with_line);
  options.legend_line = false;
  builder.build(f.world, options, nullptr, without_line);
  CHECK(with_line.text.size() == without_line.text.size() + 1);
  CHECK(!with_line.text.empty() && with_line.text.back().rfind("colour: strain", 0) == 0);
}

// A movable label asked for beyond the image (a long force arrow leaves it)
// is drawn inside, at its edge; a fixed one there is not drawn at all.
void test_label_inside_the_image() {
  Frame f = default_frame();
  DrawScene scene = f.scene;
  scene.labels.clear();
  const Image bare = g_renderer->render(scene, f.camera);
  const auto red = [](const Rgba8& p) { return p[0] > 200 && p[1] < 60 && p[2] < 60; };
  int counts[2] = {0, 0};
  for (const bool movable : {false, true}) {
    DrawScene labelled = scene;
    labelled.labels.push_back(DrawLabel{Eigen::Vector2f(kWidth + 40.0f, kHeight + 25.0f), "42.12 N", {255, 0, 0, 255}, movable});
    const Image img = g_renderer->render(labelled, f.camera);
    for (int y = 0; y < kHeight; ++y)
      for (int x = 0; x < kWidth; ++x) counts[movable] += red(img.at(x, y)) && !red(bare.at(x, y));
  }
  std::printf("  a label asked for beyond the image: fixed %d pixels drawn, movable %d\n", counts[0], counts[1]);
  CHECK(counts[0] == 0);
  CHECK(counts[1] > 20);
}

void test_parse_image_size() {
  int w = 0, h = 0;
  CHECK(parse_image_size("1280x720", w, h).empty() && w == 1280 && h == 720);
  CHECK(parse_image_size("1x8192", w, h).empty() && w == 1 && h == 8192);
  for (const char* bad : {"0x10", "10x0", "-5x10", "9000x100", "100x8193", "abc", "100x", "x100",
                          "100x100x3", "1e3x5", " 10x10", "99999999999x1"}) {
    CHECK(!parse_image_size(bad, w, h).empty());
  }
}

// --- the command line --------------------------------------------------------

// A session's frames (--script with --frames) draw the material as a plain
// run's frames do: the skin by default, the spheres with --draw spheres. The
// session and the plain run reach the same state at the same step, so below
// the overlay (whose text differs: the real time) their frames are the same
// picture.
void test_session_frames_draw_as_a_run() {
  std::ofstream("frames_half.keys") << "0.5 end\n";
  std::system("rm -rf frames_sess frames_plain frames_sph");
  const std::string common = " --every 30 --size 480x270 --quiet --threads 1";
  CommandResult r = run_sculpt("run --script frames_half.keys --frames frames_sess" + common);
  CHECK(r.status == 0);
  r = run_sculpt("run --duration 0.5 --frames frames_plain" + common);
  CHECK(r.status == 0);
  r = run_sculpt("run --script frames_half.keys --frames frames_sph --draw spheres" + common);
  CHECK(r.status == 0);
  const char* name = "/frame_000001.png";
  if (!std::filesystem::exists(std::string("frames_sess") + name) ||
      !std::filesystem::exists(std::string("frames_plain") + name) ||
      !std::filesystem::exists(std::string("frames_sph") + name)) {
    CHECK(false);
    return;
  }
  const Image sess = read_png(std::string("frames_sess") + name), plain = read_png(std::string("frames_plain") + name),
              sph = read_png(std::string("frames_sph") + name);
  CHECK(sess.width == plain.width && sess.height == plain.height && sph.width == sess.width);
  int differ_plain = 0, differ_spheres = 0, pixels = 0;
  for (int y = 70; y < sess.height; ++y)  // below the overlay's text
    for (int x = 0; x < sess.width; ++x) {
      ++pixels;
      differ_plain += sess.at(x, y) != plain.at(x, y);
      differ_spheres += sess.at(x, y) != sph.at(x, y);
    }
  std::printf("  session frame at 0.5 s: %d of %d pixels differ from the plain run's, %d from --draw spheres\n",
              differ_plain, pixels, differ_spheres);
  CHECK(differ_plain * 100 < pixels);
  CHECK(differ_spheres * 20 > pixels);
}

void test_cli_render() {
  std::filesystem::remove("cli_render.png");
  CommandResult r = run_sculpt("render --out cli_render.png --size 320x180 --repeat 3");
  CHECK(r.status == 0);
  CHECK(contains(r.out, "frame ms (median of 3)"));
  const Image img = read_png("cli_render.png");
  CHECK(img.width == 320 && img.height == 180);
  r = run_sculpt(std::string("render ") + SCULPT_SOURCE_DIR +
          "/assets/scenes/default.toml --out cli_render_strain.png --size 200x100 --color-by strain "
          "--connections --azimuth 30 --elevation 20 --zoom 1.5");
  CHECK(r.status == 0);
  CHECK(read_png("cli_render_strain.png").width == 200);
  for (const char* bad : {"0x100", "-3x100", "9000x100", "100x9000", "abc", "100x", "12x34x56"}) {
    r = run_sculpt(std::string("render --out bad.png --size ") + bad);
    CHECK(r.status == 2);
    CHECK(contains(r.out, "--size"));
    if (r.status != 2) std::fprintf(stderr, "  --size %s gave %d: %s\n", bad, r.status, r.out.c_str());
  }
  // --antialias N: 1 to 4 samples a pixel side, or edge (the filter); anything else is refused.
  r = run_sculpt("render --out cli_render_aa1.png --size 160x90 --antialias 1");
  CHECK(r.status == 0);
  r = run_sculpt("render --out cli_render_aae.png --size 160x90 --antialias edge");
  CHECK(r.status == 0);
  CHECK(read_png("cli_render_aae.png").width == 160);
  for (const char* bad : {"0", "5", "-1", "two", "1.5", "Edge", "edge2", "12", ""}) {
    r = run_sculpt(std::string("render --out bad.png --size 64x64 --antialias ") + bad);
    CHECK(r.status == 2);
    CHECK_CONTAINS(r.out, "--antialias");
  }
  r = run_sculpt("run --steps 5 --antialias 2");  // nothing drawn
  CHECK(r.status == 2);
  CHECK_CONTAINS(r.out, "--antialias changes frames and sessions only");
  r = run_sculpt("run --steps 5 --antialias edge");
  CHECK(r.status == 2);
  CHECK_CONTAINS(r.out, "--antialias changes frames and sessions only");
  // --shadows on|off: off takes the tool's shadow off the clay (and the ground's).
  r = run_sculpt("render --out cli_render_shadows_off.png --size 320x180 --antialias 1 --shadows off");
  CHECK(r.status == 0);
  r = run_sculpt("render --out cli_render_shadows_on.png --size 320x180 --antialias 1 --shadows on");
  CHECK(r.status == 0);
  if (r.status == 0) {
    const Image on = read_png("cli_render_shadows_on.png"), off = read_png("cli_render_shadows_off.png");
    int darker = 0;
    for (std::size_t i = 0; i + 3 < on.rgba.size(); i += 4) {
      const Rgba8 a{on.rgba[i], on.rgba[i + 1], on.rgba[i + 2], 255}, b{off.rgba[i], off.rgba[i + 1], off.rgba[i + 2], 255};
      darker += is_clay(b) && brightness(a) < 0.8 * brightness(b);
    }
    std::printf("  render --shadows on: %d clay pixels darker than with --shadows off\n", darker);
    CHECK(darker > 30);
  }
  for (const char* bad : {"yes", "0", "", "Off"}) {
    r = run_sculpt(std::string("render --out bad.png --size 64x64 --shadows ") + bad);
    CHECK(r.status == 2);
    CHECK_CONTAINS(r.out, "--shadows");
  }
  r = run_sculpt("run --steps 5 --shadows off");  // nothing drawn
  CHECK(r.status == 2);
  CHECK_CONTAINS(r.out, "--shadows changes frames and sessions only");
  r = run_sculpt("run --steps 3 --frames cli_frames_edge --every 3 --size 64x36 --antialias edge");
  CHECK(r.status == 0);
  CHECK(std::filesystem::exists("cli_frames_edge/frame_000000.png"));
  // A session's shots (drawn as the window draws) take every mode too.
  std::ofstream("cli_aa_shot.keys") << "0 p down\n0 p up\n0.1 end\n";
  for (const char* mode : {"edge", "1", "2"}) {
    const std::string prefix = std::string("cli_aa_shot_") + mode;
    std::filesystem::remove(prefix + "-000.png");
    r = run_sculpt("run --script cli_aa_shot.keys --shots " + prefix + " --window-size 160x90 --quiet --antialias " + mode);
    CHECK(r.status == 0);
    CHECK(std::filesystem::exists(prefix + "-000.png"));
  }
  // --color-by alone with a session: its shots (as the window draws) are
  // coloured so; the default bar at rest has no strain, so it turns grey.
  // (The skin has one colour per material, so strain and load are drawn on
  // the spheres without --draw being asked for.)
  {
    int clay_pixels[2] = {0, 0}, grey_pixels[2] = {0, 0};  // grey: the strain map's 0, lit
    const auto grey = [](const Rgba8& p) {
      return brightness(p) > 150 && std::abs(p[0] - p[1]) <= 8 && std::abs(p[1] - p[2]) <= 8;
    };
    const char* modes[2] = {"material", "strain"};
    for (int m = 0; m < 2; ++m) {
      const std::string prefix = std::string("cli_color_shot_") + modes[m];
      std::filesystem::remove(prefix + "-000.png");
      r = run_sculpt("run --script cli_aa_shot.keys --shots " + prefix + " --window-size 640x360 --quiet --color-by " + modes[m]);
      CHECK(r.status == 0);
      if (r.status != 0 || !std::filesystem::exists(prefix + "-000.png")) continue;
      const Image shot = read_png(prefix + "-000.png");
      // Below the overlay's text panel, above the legend.
      for (int y = 130; y < 300; ++y)
        for (int x = 0; x < shot.width; ++x) clay_pixels[m] += is_clay(shot.at(x, y)), grey_pixels[m] += grey(shot.at(x, y));
    }
    std::printf("  session shots: %d clay and %d grey pixels coloured by material, %d and %d by strain\n",
                clay_pixels[0], grey_pixels[0], clay_pixels[1], grey_pixels[1]);
    CHECK(clay_pixels[0] > 2000);
    CHECK(clay_pixels[1] < clay_pixels[0] / 2);
    CHECK(grey_pixels[1] > 1000 && grey_pixels[0] < grey_pixels[1] / 10);
  }
  // render --color-by strain without --draw draws the spheres (the same
  // picture as --draw spheres, not the skin's clay colour); --draw skin with
  // a colouring the skin cannot show is refused.
  {
    r = run_sculpt("render --out cli_strain_default.png --size 320x180 --color-by strain");
    CHECK(r.status == 0);
    const CommandResult r2 = run_sculpt("render --out cli_strain_spheres.png --size 320x180 --color-by strain --draw spheres");
    CHECK(r2.status == 0);
    const CommandResult r3 = run_sculpt("render --out cli_strain_skin_material.png --size 320x180");
    CHECK(r3.status == 0);
    if (r.status == 0 && r2.status == 0 && r3.status == 0) {
      const Image a = read_png("cli_strain_default.png"), b = read_png("cli_strain_spheres.png"),
                  c = read_png("cli_strain_skin_material.png");
      int differ_spheres = 0, differ_skin = 0, clay = 0;
      for (int y = 0; y < a.height; ++y)
        for (int x = 0; x < a.width; ++x) {
          differ_spheres += a.at(x, y) != b.at(x, y);
          differ_skin += a.at(x, y) != c.at(x, y);
          clay += is_clay(a.at(x, y));
        }
      std::printf("  render --color-by strain: %d pixels differ from --draw spheres, %d from the skin by material; "
                  "%d clay-coloured\n", differ_spheres, differ_skin, clay);
      CHECK(differ_spheres == 0);
      CHECK(differ_skin > 1000);
      CHECK(clay < 50);
    }
    for (const std::string bad : {"render --out x.png --size 64x64 --draw skin --color-by strain",
                                  "run --script cli_aa_shot.keys --quiet --draw skin --color-by load",
                                  "--draw skin --color-by strain"}) {
      r = run_sculpt(bad);
      CHECK(r.status == 2);
      CHECK_CONTAINS(r.out, "the skin has one colour per material");
    }
  }
  r = run_sculpt("run --steps 5 --color-by strain");  // nothing drawn
  CHECK(r.status == 2);
  CHECK_CONTAINS(r.out, "--color-by colours frames and sessions only");
  r = run_sculpt("--color-by bogus");
  CHECK(r.status == 2);
  CHECK_CONTAINS(r.out, "--color-by");
  r = run_sculpt("render --size 100x100");  // no --out
  CHECK(r.status == 2);
  CHECK(contains(r.out, "--out"));
  r = run_sculpt("render --out /proc/no/such/dir/x.png --size 64x64");
  CHECK(r.status == 1);
  CHECK(contains(r.out, "cannot write"));
}

void test_cli_frames() {
  std::filesystem::remove_all("cli_frames");
  CommandResult r = run_sculpt("run --steps 30 --every 10 --frames cli_frames/sub --size 160x90 --threads 1");
  CHECK(r.status == 0);
  CHECK(contains(r.out, "frames: 4 written to cli_frames/sub"));
  for (int n = 0; n < 4; ++n) {
    char name[64];
    std::snprintf(name, sizeof name, "cli_frames/sub/frame_%06d.png", n);
    CHECK(std::filesystem::exists(name));
    if (std::filesystem::exists(name)) {
      const Image img = read_png(name);
      CHECK(img.width == 160 && img.height == 90);
    }
  }
  CHECK(!std::filesystem::exists("cli_frames/sub/frame_000004.png"));
  // The default: about 30 frames per simulated second.
  std::filesystem::remove_all("cli_frames");
  r = run_sculpt("run --duration 0.1 --frames cli_frames --size 64x36 --threads 1");
  CHECK(r.status == 0);
  int count = 0;
  for (const auto& e : std::filesystem::directory_iterator("cli_frames")) count += e.is_regular_file();
  CHECK(count >= 3 && count <= 5);
  // Bad frame directories and options.
  std::ofstream("cli_frames_file") << "x";
  r = run_sculpt("run --steps 5 --frames cli_frames_file --size 64x36");
  CHECK(r.status == 1);
  CHECK(contains(r.out, "not a directory"));
  r = run_sculpt("run --steps 5 --frames /proc/no_such_dir/frames --size 64x36");
  CHECK(r.status == 1);
  CHECK(contains(r.out, "cannot create the frames directory"));
  r = run_sculpt("run --steps 5 --every 2");  // --every needs --frames
  CHECK(r.status == 2);
  r = run_sculpt("run --steps 5 --frames cli_frames --size 0x5");
  CHECK(r.status == 2);
  CHECK(contains(r.out, "--size"));
  r = run_sculpt("run --steps 5 --frames cli_frames --every 0");
  CHECK(r.status == 2);
}


// Edge pixels that are blended: across a step of more than 60 levels between
// its left and right neighbours (in the channel that steps most), the pixel
// lies strictly between them (15% of the step from either side).
int blended_edge_pixels(const Image& img) {
  int n = 0;
  for (int y = 0; y < img.height; ++y) {
    for (int x = 1; x + 1 < img.width; ++x) {
      const Rgba8 &l = img.at(x - 1, y), &p = img.at(x, y), &r = img.at(x + 1, y);
      int c = 0;
      for (int k = 1; k < 3; ++k) {
        if (std::abs(l[k] - r[k]) > std::abs(l[c] - r[c])) c = k;
      }
      const int lo = std::min(l[c], r[c]), hi = std::max(l[c], r[c]), step = hi - lo;
      if (step > 60 && p[c] > lo + 0.15 * step && p[c] < hi - 0.15 * step) ++n;
    }
  }
  return n;
}

// The share of the pixels whose colour differs by more than `levels` between a and b.
double changed_share(const Image& a, const Image& b, int levels) {
  int differ = 0;
  for (std::size_t i = 0; i + 3 < a.rgba.size(); i += 4) {
    int d = 0;
    for (int k = 0; k < 3; ++k) d = std::max(d, std::abs(int(a.rgba[i + k]) - int(b.rgba[i + k])));
    differ += d > levels;
  }
  return static_cast<double>(differ) / (a.width * a.height);
}

// Most objects' centre pixels are within 12 levels in a and b (the interiors are not smeared).
void check_interiors_same(const Frame& f, const Image& a, const Image& b) {
  int same = 0, seen = 0;
  for (Index i : bar_objects(f.world, false)) {
    const auto q = f.camera.project(f.world.objects.position[i], a.width, a.height);
    if (!q || !a.contains(static_cast<int>(q->x), static_cast<int>(q->y))) continue;
    const Rgba8 &p = a.at(static_cast<int>(q->x), static_cast<int>(q->y)),
                &r = b.at(static_cast<int>(q->x), static_cast<int>(q->y));
    ++seen;
    same += std::abs(p[0] - r[0]) <= 12 && std::abs(p[1] - r[1]) <= 12 && std::abs(p[2] - r[2]) <= 12;
  }
  CHECK(seen > 100 && same > 0.9 * seen);
}

// Anti-aliasing: the default scene drawn with 2x2 supersampling has blended
// edges where the same view drawn with one sample a pixel steps from one
// colour to the other; away from the edges the two pictures are the same.
void test_antialiased_edges() {
  Frame f = default_frame();
  SceneOptions aliased;
  aliased.overlay = false;
  aliased.supersample = 1;
  SceneOptions smooth = aliased;
  smooth.supersample = 2;
  render(f, false, aliased);
  const Image hard = f.image;
  render(f, false, smooth);
  const Image soft = f.image;
  CHECK(soft.width == hard.width && soft.height == hard.height);
  const int hard_blends = blended_edge_pixels(hard), soft_blends = blended_edge_pixels(soft);
  const double changed = changed_share(hard, soft, 12);
  std::printf("blended edge pixels: %d with 2x2 supersampling, %d with one sample; %.1f%% of the pixels changed by "
              "more than 12 levels\n", soft_blends, hard_blends, 100.0 * changed);
  CHECK(soft_blends > 300);
  CHECK(soft_blends > 3 * hard_blends);
  CHECK(changed < 0.08);
  check_interiors_same(f, hard, soft);
}

// The edge filter (--antialias edge): the default scene at one sample a pixel
// with the filter has blended edges along its silhouettes where the same view
// unfiltered has steps; flat and smoothly lit regions are left alone (few
// pixels change, the objects' centres stay), and the overlay, drawn after the
// filter, is exact: its text pixels are the same as unfiltered.
void test_edge_filter() {
  Frame f = default_frame();
  SceneOptions aliased;
  aliased.supersample = 1;
  aliased.overlay = false;
  SceneOptions filtered = aliased;
  filtered.edge_filter = true;
  render(f, false, aliased);
  const Image hard = f.image;
  render(f, false, filtered);
  const Image soft = f.image;
  const int hard_blends = blended_edge_pixels(hard), soft_blends = blended_edge_pixels(soft);
  const double changed = changed_share(hard, soft, 12), touched = changed_share(hard, soft, 0);
  std::printf("edge filter: %d blended edge pixels (one sample: %d); %.1f%% of the pixels changed by more than 12 "
              "levels, %.1f%% at all\n", soft_blends, hard_blends, 100.0 * changed, 100.0 * touched);
  CHECK(soft_blends > 300);
  CHECK(soft_blends > 3 * hard_blends);
  CHECK(changed < 0.05);
  CHECK(touched < 0.15);
  check_interiors_same(f, hard, soft);
  // Flat regions are untouched: a pixel whose 3x3 block spans at most 4 levels keeps its colour (within a
  // level: one ground pixel of the default view comes out a level apart, not from the filter's blend).
  int flat = 0, flat_kept = 0;
  for (int y = 1; y + 1 < hard.height; ++y) {
    for (int x = 1; x + 1 < hard.width; ++x) {
      int span = 0;
      for (int k = 0; k < 3; ++k) {
        int lo = 255, hi = 0;
        for (int dy = -1; dy <= 1; ++dy) {
          for (int dx = -1; dx <= 1; ++dx) {
            lo = std::min<int>(lo, hard.at(x + dx, y + dy)[k]);
            hi = std::max<int>(hi, hard.at(x + dx, y + dy)[k]);
          }
        }
        span = std::max(span, hi - lo);
      }
      if (span > 4) continue;
      ++flat;
      const Rgba8 &a = hard.at(x, y), &b = soft.at(x, y);
      const bool kept = std::abs(a[0] - b[0]) <= 1 && std::abs(a[1] - b[1]) <= 1 && std::abs(a[2] - b[2]) <= 1;
      flat_kept += kept;
      if (!kept) std::printf("flat pixel %d,%d changed: %d %d %d -> %d %d %d\n", x, y, a[0], a[1], a[2], b[0], b[1], b[2]);
    }
  }
  std::printf("flat pixels: %d, %d unchanged (within a level) by the edge filter\n", flat, flat_kept);
  CHECK(flat > hard.width * hard.height / 2 && flat_kept == flat);
  // Supersampling wins over the filter when both are asked.
  SceneOptions both = filtered;
  both.supersample = 2;
  render(f, false, both);
  CHECK(!f.scene.edge_filter);
  // The overlay's text: every pixel of its ink is the same with the filter.
  aliased.overlay = filtered.overlay = true;
  render(f, false, aliased);
  const Image text_hard = f.image;
  CHECK(!f.scene.text.empty());
  render(f, false, filtered);
  int ink = 0, kept = 0;
  for (int y = 0; y < text_hard.height; ++y) {
    for (int x = 0; x < text_hard.width; ++x) {
      const Rgba8 &a = text_hard.at(x, y), &b = f.image.at(x, y);
      if (a[0] != 235 || a[1] != 235 || a[2] != 230) continue;
      ++ink;
      kept += b[0] == a[0] && b[1] == a[1] && b[2] == a[2];
    }
  }
  std::printf("overlay ink pixels: %d, %d the same with the edge filter\n", ink, kept);
  CHECK(ink > 200 && kept == ink);
}

// A selected tool hidden behind the bar still shows: its outline is drawn in
// the selection colour over the material. A script lifts tool 2 over the
// bar, carries it to the far side (-y, behind the bar in the default view)
// and sets it down; P saves a headless shot with it selected, then one with
// tool 3 selected.
void test_hidden_selected_tool_shows() {
  const char* script =
      "0 2 down\n0 2 up\n0 shift down\n"
      "0 pageup down\n0.5 pageup up\n"        // +z 5 cm: over the bar
      "0.5 down down\n1.5 down up\n"          // -y 10 cm: to the far side
      "1.5 pagedown down\n2.2 pagedown up\n"  // -z 7 cm: 2 cm under its start
      "2.2 shift up\n2.4 p down\n2.4 p up\n"
      "2.5 3 down\n2.5 3 up\n2.6 p down\n2.6 p up\n2.7 end\n";
  std::ofstream("cli_hidden_tool.keys") << script;
  for (const char* f : {"cli_hidden-000.png", "cli_hidden-001.png", "cli_hidden.state"}) std::filesystem::remove(f);
  const int w = 960, h = 540;
  const CommandResult r = run_sculpt("run --script cli_hidden_tool.keys --shots cli_hidden --window-size 960x540 "
                                     "--save cli_hidden.state --quiet");
  CHECK(r.status == 0);
  if (r.status != 0) {
    std::fprintf(stderr, "%s\n", r.out.c_str());
    return;
  }
  const World end = load_state("cli_hidden.state").world;
  const World start = load_default_scene();
  // Tool 2 (manipulator-2) went from the near side to the far side of the bar.
  const std::vector<Index> tool = objects_of_group(end, "manipulator-2");
  const std::vector<Index> bar = bar_objects(end, false);
  Vec3 c = Vec3::Zero(), c0 = Vec3::Zero();
  for (Index i : tool) c += end.objects.position[i] / static_cast<double>(tool.size());
  for (Index i : tool) c0 += start.objects.position[i] / static_cast<double>(tool.size());
  std::printf("tool 2 moved from %.3f %.3f %.3f to %.3f %.3f %.3f m\n", c0.x(), c0.y(), c0.z(), c.x(), c.y(), c.z());
  CHECK(c0.y() > 0.04 && c.y() < -0.04 && std::abs(c.z() - (c0.z() - 0.02)) < 4e-3);
  // Hidden: in the default view the ray from the eye to each of the tool's
  // objects passes through the bar's box (its objects' centres) on the way.
  const Camera camera = fit_camera(world_bounds(start), static_cast<double>(w) / h);
  const Vec3 eye = camera.eye();
  Vec3 lo = Vec3::Constant(1e9), hi = Vec3::Constant(-1e9);
  for (Index b : bar) lo = lo.cwiseMin(end.objects.position[b]), hi = hi.cwiseMax(end.objects.position[b]);
  int hidden = 0;
  for (Index t : tool) {
    const Vec3 d = end.objects.position[t] - eye;  // the segment eye + s d, s in [0, 1]
    double s_in = 0.0, s_out = 1.0;
    for (int a = 0; a < 3; ++a) {
      if (std::abs(d[a]) < 1e-12) continue;
      double s0 = (lo[a] - eye[a]) / d[a], s1 = (hi[a] - eye[a]) / d[a];
      if (s0 > s1) std::swap(s0, s1);
      s_in = std::max(s_in, s0), s_out = std::min(s_out, s1);
    }
    if (s_in < s_out) ++hidden;
  }
  std::printf("%d of %zu tool objects are behind bar objects\n", hidden, tool.size());
  CHECK(hidden == static_cast<int>(tool.size()));
  // The selection colour (kSelect in session_view.cpp, sRGB 250 215 60), to a few levels.
  const auto selection = [](const Rgba8& p) {
    return std::abs(p[0] - 250) + std::abs(p[1] - 215) + std::abs(p[2] - 60) <= 24;
  };
  // Where the tool is on screen: its objects' projected box, a margin of 10 px.
  double x0 = w, y0 = h, x1 = 0, y1 = 0;
  for (Index t : tool) {
    const auto q = camera.project(end.objects.position[t], w, h);
    if (!q) continue;
    x0 = std::min(x0, q->x - 10), y0 = std::min(y0, q->y - 10), x1 = std::max(x1, q->x + 10), y1 = std::max(y1, q->y + 10);
  }
  const auto count = [&](const Image& img, bool in_box) {
    int n = 0;
    for (int y = 0; y < img.height; ++y)
      for (int x = 0; x < img.width; ++x)
        if ((!in_box || (x >= x0 && x <= x1 && y >= y0 && y <= y1)) && selection(img.at(x, y))) ++n;
    return n;
  };
  const Image selected = read_png("cli_hidden-000.png"), other = read_png("cli_hidden-001.png");
  CHECK(selected.width == w && selected.height == h);
  const int shown = count(selected, true), shown_all = count(selected, false), unselected = count(other, true);
  std::printf("selection-colour pixels at the hidden tool: %d selected (%d in the image), %d with tool 3 selected\n",
              shown, shown_all, unselected);
  CHECK(shown >= 150);
  CHECK(unselected < 10);
}


// The tools' shadows straight down on the material (sphere impostors, and the
// triangles of a surface): manipulator-1 hangs 9 mm above the bar's free end
// in the default scene. The tops of the bar's objects under it are darker
// than with shadows off and than with the tool moved away, and no clay pixel
// changes outside the column under the tool.
void test_tool_shadow_on_clay() {
  Frame on = default_frame();
  SceneOptions no_shadows;
  no_shadows.shadows = false;
  const auto same_view = [&](const World& w, const SceneOptions& options) {
    Frame g;
    g.world = w;
    g.camera = on.camera;
    g.scene.ground = on.scene.ground;
    render(g, false, options);
    return g;
  };
  const Frame off = same_view(on.world, no_shadows);
  World aside_world = on.world;
  const std::vector<Index> tool = objects_of_group(on.world, "manipulator-1");
  CHECK(!tool.empty());
  for (Index i : tool) aside_world.objects.position[i].y() += 0.12;  // over nothing but the ground
  const Frame aside = same_view(aside_world, SceneOptions{});
  write_png("render_tool_shadow.png", on.image);
  write_png("render_tool_shadow_off.png", off.image);

  // The tool's footprint and underside, from its objects.
  Vec3 lo = Vec3::Constant(1e9), hi = Vec3::Constant(-1e9);
  for (Index i : tool) {
    const Vec3 r = Vec3::Constant(on.world.objects.radius[i]);
    lo = lo.cwiseMin(on.world.objects.position[i] - r), hi = hi.cwiseMax(on.world.objects.position[i] + r);
  }
  // The tops of the bar's top layer inside the footprint (2 mm in from its edge)
  // that are in view (clay with shadows off, the tool standing where it is).
  const std::vector<Index> bar = bar_objects(on.world, false);
  double top = -1e9;
  for (Index i : bar) top = std::max(top, on.world.objects.position[i].z());
  double dark_on = 0, light_off = 0, light_aside = 0;
  int under = 0, darker = 0;
  for (Index i : bar) {
    const Vec3& c = on.world.objects.position[i];
    if (c.z() < top - 1e-9 || c.x() < lo.x() + 2e-3 || c.x() > hi.x() - 2e-3 || c.y() < lo.y() + 2e-3 ||
        c.y() > hi.y() - 2e-3) {
      continue;
    }
    const Vec3 p = c + Vec3(0.0, 0.0, on.world.objects.radius[i]);
    Rgba8 a, b, d;
    if (!pixel_at(off, p, b) || !is_clay(b) || !pixel_at(on, p, a) || !pixel_at(aside, p, d)) continue;
    ++under;
    darker += brightness(a) < 0.8 * brightness(b);
    dark_on += brightness(a), light_off += brightness(b), light_aside += brightness(d);
  }
  std::printf("  clay under tool 1: %d tops in view, %d darker by 20%%+; mean brightness %.0f with its shadow, "
              "%.0f without, %.0f with the tool moved away\n",
              under, darker, dark_on / std::max(under, 1), light_off / std::max(under, 1),
              light_aside / std::max(under, 1));
  CHECK(under >= 3);
  CHECK(darker == under);
  CHECK(dark_on < 0.75 * light_off);
  CHECK(std::abs(light_aside - light_off) <= 0.02 * light_off);

  // Everywhere else the clay is as it was: changed clay pixels lie within the
  // screen box of the column under the tool (its footprint from its underside
  // down to the bar's bottom), 3 px around it.
  double bottom = 1e9;
  for (Index i : bar) bottom = std::min(bottom, on.world.objects.position[i].z() - on.world.objects.radius[i]);
  double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
  for (int k = 0; k < 8; ++k) {
    const Vec3 q((k & 1) ? hi.x() : lo.x(), (k & 2) ? hi.y() : lo.y(), (k & 4) ? lo.z() : bottom);
    const auto s = on.camera.project(q, kWidth, kHeight);
    CHECK(s.has_value());
    if (!s) return;
    x0 = std::min(x0, s->x - 3), y0 = std::min(y0, s->y - 3), x1 = std::max(x1, s->x + 3), y1 = std::max(y1, s->y + 3);
  }
  int inside = 0, outside = 0, clay = 0;
  for (int y = 0; y < kHeight; ++y) {
    for (int x = 0; x < kWidth; ++x) {
      const Rgba8 a = on.image.at(x, y), b = off.image.at(x, y);
      if (!is_clay(b)) continue;
      ++clay;
      const bool changed = std::abs(a[0] - b[0]) + std::abs(a[1] - b[1]) + std::abs(a[2] - b[2]) > 6;
      if (!changed) continue;
      (x >= x0 && x <= x1 && y >= y0 && y <= y1 ? inside : outside) += 1;
    }
  }
  std::printf("  clay pixels changed by the shadow: %d under the tool, %d elsewhere (of %d)\n", inside, outside, clay);
  CHECK(inside > 150);
  CHECK(outside == 0);
}

// A closed mesh (the skin) casts its blob shadow from its downward faces
// only, at twice their strength: the same shadow as all its faces give
// (here a tall box whose top is high enough to count less), and a shadow
// there is (the ground beside it darker than with shadows off).
void test_closed_mesh_blob() {
  Frame f = default_frame();
  DrawScene scene = f.scene;
  scene.spheres.clear();
  scene.boxes.clear();
  const DrawGround& g = scene.ground;
  const float a = 0.15f * g.half_size, z0 = g.z + 0.002f, z1 = g.z + 0.6f * g.half_size;
  DrawMesh box;
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3f p(g.center.x() + ((k & 1) ? a : -a), g.center.y() + ((k & 2) ? a : -a), (k & 4) ? z1 : z0);
    box.positions.push_back(p);
    box.normals.push_back(Eigen::Vector3f(p.x() - g.center.x(), p.y() - g.center.y(), p.z() - 0.5f * (z0 + z1)).normalized());
  }
  // Counter-clockwise seen from outside.
  box.indices = {0, 2, 3, 0, 3, 1,  4, 5, 7, 4, 7, 6,  0, 1, 5, 0, 5, 4,
                 2, 6, 7, 2, 7, 3,  0, 4, 6, 0, 6, 2,  1, 3, 7, 1, 7, 5};
  box.color = Eigen::Vector3f(0.8f, 0.5f, 0.3f);
  box.closed = false;
  scene.meshes = {box};
  const Image all_faces = g_renderer->render(scene, f.camera);
  scene.meshes[0].closed = true;
  const Image down_faces = g_renderer->render(scene, f.camera);
  scene.ground.shadows = false;
  const Image no_shadow = g_renderer->render(scene, f.camera);
  write_png("render_closed_blob.png", down_faces);
  int differ = 0, largest = 0, shadowed = 0;
  for (int y = 0; y < kHeight; ++y) {
    for (int x = 0; x < kWidth; ++x) {
      int d = 0;
      for (int k = 0; k < 3; ++k) d = std::max(d, std::abs(all_faces.at(x, y)[k] - down_faces.at(x, y)[k]));
      differ += d > 0;
      largest = std::max(largest, d);
      shadowed += brightness(down_faces.at(x, y)) + 10 < brightness(no_shadow.at(x, y));
    }
  }
  std::printf("  a closed box's blob from its downward faces: %d pixels differ from all faces' (largest %d); %d shadowed\n",
              differ, largest, shadowed);
  CHECK(differ == 0);
  CHECK(shadowed > 200);
}

// The same on triangles: a flat green sheet (a mesh) 1 cm under a box is
// darker under the box with its shadow, the same elsewhere; and a box under
// another box is shadowed by it.
void test_tool_shadow_on_triangles() {
  Frame f = default_frame();
  DrawScene scene = f.scene;
  scene.spheres.clear();
  scene.boxes.resize(1);
  DrawBox& box = scene.boxes[0];
  box.center = Eigen::Vector3f(0.08f, 0.0f, 0.13f);
  box.axes = Eigen::Matrix3f::Identity();
  box.half_extent = Eigen::Vector3f(0.015f, 0.015f, 0.015f);
  const float sheet_z = 0.13f - 0.015f - 0.01f;
  DrawMesh sheet;
  for (int k = 0; k < 4; ++k) {
    sheet.positions.emplace_back(0.08f + ((k & 1) ? 0.06f : -0.06f), (k & 2) ? 0.06f : -0.06f, sheet_z);
    sheet.normals.emplace_back(0.0f, 0.0f, 1.0f);
  }
  sheet.indices = {0, 1, 3, 0, 3, 2};
  sheet.color = Eigen::Vector3f(0.1f, 0.8f, 0.1f);
  scene.meshes = {sheet};
  const Image on = g_renderer->render(scene, f.camera);
  scene.tool_shadows = false;
  const Image off = g_renderer->render(scene, f.camera);
  write_png("render_sheet_shadow.png", on);
  const auto green = [](const Rgba8& p) { return p[1] > p[0] + 30 && p[1] > p[2] + 30; };
  // Only the sheet at (px, py) and 2 px around (not a pixel the box's outline shares).
  const auto sheet_only = [&](int px, int py) {
    for (int dy = -2; dy <= 2; ++dy)
      for (int dx = -2; dx <= 2; ++dx)
        if (!off.contains(px + dx, py + dy) || !green(off.at(px + dx, py + dy))) return false;
    return true;
  };
  int under = 0, darker = 0, elsewhere = 0, changed_elsewhere = 0;
  // Sample the sheet on a 1 mm grid: points in view (green without shadows).
  for (float y = -0.055f; y <= 0.055f; y += 0.001f) {
    for (float x = 0.08f - 0.055f; x <= 0.08f + 0.055f; x += 0.001f) {
      const auto q = f.camera.project(Vec3(x, y, sheet_z), kWidth, kHeight);
      if (!q) continue;
      const int px = static_cast<int>(std::floor(q->x)), py = static_cast<int>(std::floor(q->y));
      if (!on.contains(px, py)) continue;
      const Rgba8 a = on.at(px, py), b = off.at(px, py);
      if (!sheet_only(px, py)) continue;
      const float inset = 0.002f, outset = 0.002f;
      const bool in = std::abs(x - 0.08f) < 0.015f - inset && std::abs(y) < 0.015f - inset;
      const bool out = std::abs(x - 0.08f) > 0.015f + outset || std::abs(y) > 0.015f + outset;
      if (in) {
        ++under;
        darker += brightness(a) < 0.8 * brightness(b);
      } else if (out) {
        ++elsewhere;
        changed_elsewhere += std::abs(a[0] - b[0]) + std::abs(a[1] - b[1]) + std::abs(a[2] - b[2]) > 6;
      }
    }
  }
  std::printf("  sheet under a box: %d points in view under it, %d darker by 20%%+; %d elsewhere, %d changed\n",
              under, darker, elsewhere, changed_elsewhere);
  CHECK(under > 50);
  CHECK(darker == under);
  CHECK(elsewhere > 1000);
  CHECK(changed_elsewhere == 0);

  // A wall under the box (a vertical sheet through the box's centre, turned
  // to face the eye): a light from straight above does not light it, so the
  // box's shadow must not darken it either. Before, the whole wall under the
  // box showed the box's outline as a dark stripe.
  {
    const Vec3 facing = -f.camera.forward();
    const Vec3 normal = Vec3(facing.x(), facing.y(), 0.0).normalized();
    const Vec3 along = Vec3::UnitZ().cross(normal);
    DrawMesh wall;
    const Vec3 base(0.08, 0.0, sheet_z);
    for (int k = 0; k < 4; ++k) {
      const Vec3 p = base + ((k & 1) ? 0.03 : -0.03) * along + Vec3(0.0, 0.0, (k & 2) ? 0.0 : -0.04);
      wall.positions.emplace_back(p.cast<float>());
      wall.normals.emplace_back(normal.cast<float>());
    }
    wall.indices = {0, 1, 3, 0, 3, 2};
    wall.color = Eigen::Vector3f(0.1f, 0.8f, 0.1f);
    scene.meshes = {wall};
    scene.tool_shadows = true;
    const Image wall_on = g_renderer->render(scene, f.camera);
    scene.tool_shadows = false;
    const Image wall_off = g_renderer->render(scene, f.camera);
    write_png("render_wall_shadow.png", wall_on);
    int seen = 0, wall_changed = 0;
    for (double u = -0.028; u <= 0.028; u += 0.001) {
      for (double z = -0.038; z <= -0.002; z += 0.001) {
        const auto q = f.camera.project(base + u * along + Vec3(0.0, 0.0, z), kWidth, kHeight);
        if (!q) continue;
        const int px = static_cast<int>(std::floor(q->x)), py = static_cast<int>(std::floor(q->y));
        if (!wall_off.contains(px, py) || !green(wall_off.at(px, py))) continue;
        ++seen;
        const Rgba8 a = wall_on.at(px, py), b = wall_off.at(px, py);
        wall_changed += std::abs(a[0] - b[0]) + std::abs(a[1] - b[1]) + std::abs(a[2] - b[2]) > 6;
      }
    }
    std::printf("  wall under a box: %d points in view, %d changed by the box's shadow\n", seen, wall_changed);
    CHECK(seen > 200);
    CHECK(wall_changed == 0);
    scene.meshes = {sheet};
  }

  // A second box 2 cm above the first, offset by half its width in +x: the
  // first box's top is shadowed where the second hangs over it, not elsewhere.
  scene.tool_shadows = true;
  scene.meshes.clear();
  DrawBox upper = box;
  upper.center = box.center + Eigen::Vector3f(0.015f, 0.0f, 0.05f);
  scene.boxes.push_back(upper);
  const Image stacked = g_renderer->render(scene, f.camera);
  scene.tool_shadows = false;
  const Image stacked_off = g_renderer->render(scene, f.camera);
  scene.boxes.pop_back();
  const Image single_off = g_renderer->render(scene, f.camera);  // which pixels show the lower box's top
  int shaded = 0, shaded_darker = 0, open = 0, open_same = 0;
  const float top = box.center.z() + box.half_extent.z();
  for (float y = -0.012f; y <= 0.012f; y += 0.002f) {
    for (float x = 0.08f - 0.012f; x <= 0.08f + 0.012f; x += 0.002f) {
      const auto q = f.camera.project(Vec3(x, y, top), kWidth, kHeight);
      if (!q) continue;
      const int px = static_cast<int>(std::floor(q->x)), py = static_cast<int>(std::floor(q->y));
      if (!stacked.contains(px, py) || !is_steel(stacked_off.at(px, py))) continue;
      const Rgba8 a = stacked.at(px, py), b = stacked_off.at(px, py), c = single_off.at(px, py);
      if (std::abs(b[0] - c[0]) + std::abs(b[1] - c[1]) + std::abs(b[2] - c[2]) > 3) continue;  // the upper box in front
      if (x > 0.08f + 0.002f) {
        ++shaded;
        shaded_darker += brightness(a) < 0.8 * brightness(b);
      } else if (x < 0.08f - 0.002f) {
        ++open;
        open_same += std::abs(brightness(a) - brightness(b)) <= 2;
      }
    }
  }
  std::printf("  box under a box: %d top points in view under the upper one, %d darker; %d open, %d unchanged\n",
              shaded, shaded_darker, open, open_same);
  CHECK(shaded > 5 && shaded_darker == shaded);
  CHECK(open > 5 && open_same == open);
}

// What the renderer keeps between frames (the meshes' buffers, the blob
// shadows, the tools' shadow map, the picture under the overlay) must give
// the image a fresh renderer draws, pixel for pixel, whatever changed from
// one frame to the next: only the overlay, a tool, the camera, the skin, the
// look, the image size; and the kept work must be used when nothing changed.
int pixels_differ(const Image& a, const Image& b) {
  if (a.width != b.width || a.height != b.height) return -1;
  int n = 0;
  for (std::size_t i = 0; i < a.rgba.size(); i += 4) {
    n += a.rgba[i] != b.rgba[i] || a.rgba[i + 1] != b.rgba[i + 1] || a.rgba[i + 2] != b.rgba[i + 2] ||
         a.rgba[i + 3] != b.rgba[i + 3];
  }
  return n;
}

bool ran(const Renderer& r, const std::string& pass) {
  for (const RenderPassTime& p : r.pass_times()) {
    if (pass == p.pass) return true;
  }
  return false;
}

void test_kept_work_is_a_fresh_render() {
  World world = load_default_scene();
  SceneOptions options;  // the window's: the skin, the edge filter, the shadows
  options.material_spheres = false;
  options.supersample = 1;
  options.edge_filter = true;
  SceneBuilder builder;
  DrawScene scene;
  builder.build(world, options, nullptr, scene);
  skin_draw_meshes(world, build_skin(world, SkinOptions{}), scene.meshes);
  for (DrawMesh& m : scene.meshes) m.version = next_mesh_version();
  Camera camera = fit_camera(scene.bounds, static_cast<double>(kWidth) / kHeight);
  Renderer kept(kWidth, kHeight);
  kept.set_pass_timing(true);  // to see which work was kept; the picture is the same
  int step = 0;
  const auto same_as_fresh = [&](const char* what) {
    const Image got = kept.render(scene, camera);
    Renderer fresh(got.width, got.height);
    const int differ = pixels_differ(got, fresh.render(scene, camera));
    std::printf("  %d. %s: %d pixels differ from a fresh renderer's\n", ++step, what, differ);
    if (differ != 0) {
      write_png("kept_got.png", got, 1);
      write_png("kept_fresh.png", fresh.render(scene, camera), 1);
      std::string names;
      for (const RenderPassTime& p : kept.pass_times()) names += std::string(p.pass) + "; ";
      std::printf("  passes: %s\n", names.c_str());
    }
    CHECK(differ == 0);
  };
  same_as_fresh("the skin, first frame");
  CHECK(ran(kept, "keep picture"));
  same_as_fresh("the same scene again");
  CHECK(ran(kept, "kept picture") && ran(kept, "blob shadows kept") && ran(kept, "tool map kept"));
  scene.text = {"another overlay", "of three lines,", "longer than the first frame's text was"};
  scene.labels.push_back(DrawLabel{Eigen::Vector2f(500.0f, 300.0f), "a label"});
  same_as_fresh("the same scene, another overlay");
  CHECK(ran(kept, "kept picture") && ran(kept, "blob shadows kept") && ran(kept, "tool map kept") &&
        !ran(kept, "scene") && !ran(kept, "prepare, meshes anew"));
  scene.text = {"t"};
  scene.labels.clear();
  same_as_fresh("the same scene, the overlay shrunk");
  CHECK(ran(kept, "kept picture"));
  // A tool moves: its shadows and the picture are drawn again, the skin's buffer kept.
  CHECK(!scene.boxes.empty());
  scene.boxes[0].center += Eigen::Vector3f(0.004f, 0.002f, -0.003f);
  same_as_fresh("a tool moved");
  CHECK(ran(kept, "blob shadows, boxes' only") && ran(kept, "tool map") && ran(kept, "scene, part") &&
        !ran(kept, "prepare, meshes anew"));
  same_as_fresh("a tool moved, drawn again");
  CHECK(ran(kept, "kept picture"));
  // Moving on, frame after frame, in part: sideways, down (the tools'
  // height range changes, so every tool's column is drawn again), a turn.
  for (int k = 0; k < 4; ++k) {
    scene.boxes[0].center += Eigen::Vector3f(-0.003f, 0.001f, 0.0f);
    same_as_fresh("a tool moving");
    CHECK(ran(kept, "scene, part"));
  }
  scene.boxes[0].center.z() -= 0.006f;
  same_as_fresh("a tool down");
  CHECK(ran(kept, "scene, part"));
  scene.boxes[1].center += Eigen::Vector3f(0.002f, -0.004f, 0.001f);
  scene.boxes[2].center += Eigen::Vector3f(-0.002f, 0.003f, 0.0f);
  same_as_fresh("two other tools moved");
  CHECK(ran(kept, "scene, part"));
  scene.boxes[0].axes = Eigen::AngleAxisf(0.3f, Eigen::Vector3f::UnitZ()).toRotationMatrix() * scene.boxes[0].axes;
  same_as_fresh("a tool turned");
  // Without the edge filter the part is drawn straight into the image.
  scene.edge_filter = false;
  same_as_fresh("no edge filter");
  same_as_fresh("no edge filter, again");
  scene.boxes[1].center.x() += 0.005f;
  same_as_fresh("no edge filter, a tool moved");
  CHECK(ran(kept, "scene, part"));
  scene.edge_filter = true;
  same_as_fresh("the edge filter again");
  CHECK(ran(kept, "scene") && !ran(kept, "scene, part"));
  same_as_fresh("the edge filter again, twice");
  camera.orbit(0.2, 0.05);
  same_as_fresh("the camera turned");
  CHECK(ran(kept, "blob shadows kept") && ran(kept, "scene"));
  same_as_fresh("the camera turned, again");
  // The material moves: a new skin (a new version).
  for (Index i = 0; i < world.objects.size(); ++i) {
    if (world.objects.group[i] == kNoGroup) world.objects.position[i].z() += 0.002 * std::sin(0.3 * i);
  }
  const std::vector<DrawMesh> first_skin = scene.meshes;
  skin_draw_meshes(world, build_skin(world, SkinOptions{}), scene.meshes);
  for (DrawMesh& m : scene.meshes) m.version = next_mesh_version();
  same_as_fresh("a new skin");
  CHECK(ran(kept, "prepare, meshes anew") && ran(kept, "blob shadows"));
  scene.meshes = first_skin;  // an older version again
  same_as_fresh("the first skin again");
  same_as_fresh("the first skin again, twice");
  // The same version with other content is the caller's error; version 0 is always taken anew.
  scene.meshes[0].version = 0;
  for (Eigen::Vector3f& p : scene.meshes[0].positions) p.z() += 0.003f;
  same_as_fresh("a mesh of version 0");
  for (Eigen::Vector3f& p : scene.meshes[0].positions) p.z() -= 0.006f;
  same_as_fresh("a mesh of version 0, changed");
  CHECK(ran(kept, "prepare, meshes anew") && !ran(kept, "kept picture"));
  // The spheres (no meshes), then one of them moved.
  options.material_spheres = true;
  builder.build(world, options, nullptr, scene);
  scene.meshes.clear();
  same_as_fresh("the spheres");
  CHECK(ran(kept, "keep picture"));
  same_as_fresh("the spheres again");
  CHECK(ran(kept, "kept picture"));
  same_as_fresh("the spheres a third time");
  CHECK(ran(kept, "kept picture") && ran(kept, "blob shadows kept"));
  CHECK(!scene.spheres.empty());
  scene.spheres[scene.spheres.size() / 2].center.x() += 0.01f;
  same_as_fresh("a sphere moved");
  CHECK(ran(kept, "blob shadows") && ran(kept, "scene"));
  // Another size, and back.
  kept.resize(kWidth / 2, kHeight / 2);
  same_as_fresh("half the size");
  kept.resize(kWidth, kHeight);
  same_as_fresh("the size again");
  same_as_fresh("the size again, twice");
  // A box's colour alone (a tool selected) changes the picture, not the shadows.
  scene.boxes[0].color = Eigen::Vector3f(0.95f, 0.72f, 0.1f);
  same_as_fresh("a tool's colour");
  CHECK(ran(kept, "scene") && ran(kept, "tool map kept"));
}

// The window's skin thread builds again only when the material moved, and
// each build's meshes carry a new version (so the renderer keeps its work
// between two builds and only then).
void test_skin_worker_skips_a_still_material() {
  World world = load_default_scene();
  SkinWorker worker;
  std::vector<DrawMesh> meshes;
  const auto rest = [&] { std::this_thread::sleep_for(std::chrono::milliseconds(300)); };
  CHECK(worker.submit(world, SkinOptions{}));
  worker.wait();
  CHECK(worker.take(meshes));
  CHECK(!meshes.empty() && meshes[0].version != 0);
  const std::uint64_t first = meshes.empty() ? 0 : meshes[0].version;
  rest();
  const bool again = worker.submit(world, SkinOptions{});
  std::printf("  the same state handed over again: %s\n", again ? "built again" : "not built");
  CHECK(!again);
  CHECK(!worker.take(meshes));
  world.time += 1.0;  // not what the skin shows
  world.objects.velocity[0] = Vec3(1.0, 0.0, 0.0);
  rest();
  CHECK(!worker.submit(world, SkinOptions{}));
  Index tool = 0;  // a tool's object moved: tools have no skin
  while (tool < world.objects.size() && world.objects.group[tool] == kNoGroup) ++tool;
  CHECK(tool < world.objects.size());
  if (tool < world.objects.size()) world.objects.position[tool].x() += 0.01;
  rest();
  const bool for_a_tool = worker.submit(world, SkinOptions{});
  std::printf("  a tool moved: %s\n", for_a_tool ? "built again" : "not built");
  CHECK(!for_a_tool);
  Index free = 0;
  while (free < world.objects.size() && world.objects.group[free] != kNoGroup) ++free;
  world.objects.position[free].x() += 1e-4;
  rest();
  CHECK(worker.submit(world, SkinOptions{}));
  worker.wait();
  CHECK(worker.take(meshes));
  CHECK(!meshes.empty() && meshes[0].version != first && meshes[0].version != 0);
}

}  // namespace

int main() {
  std::unique_ptr<Renderer> renderer;
  try {
    renderer = std::make_unique<Renderer>(kWidth, kHeight);
  } catch (const NoContextError& e) {
    std::printf("skipped: %s\n", e.what());
    return 77;
  }
  g_renderer = renderer.get();
  std::printf("renderer: %s\n", renderer->description().c_str());
  RUN_TEST(test_png_round_trip);
  RUN_TEST(test_camera);
  RUN_TEST(test_parse_image_size);
  RUN_TEST(test_scene_building);
  RUN_TEST(test_default_scene_pixels);
  RUN_TEST(test_moved_object_moves_its_pixels);
  RUN_TEST(test_broken_bar_shows_a_gap);
  RUN_TEST(test_mesh_is_drawn);
  RUN_TEST(test_resize_and_overlay);
  RUN_TEST(test_label_off_the_panel);
  RUN_TEST(test_label_off_the_legend);
  RUN_TEST(test_label_inside_the_image);
  RUN_TEST(test_antialiased_edges);
  RUN_TEST(test_edge_filter);
  RUN_TEST(test_cli_render);
  RUN_TEST(test_session_frames_draw_as_a_run);
  RUN_TEST(test_cli_frames);
  RUN_TEST(test_hidden_selected_tool_shows);
  RUN_TEST(test_tool_shadow_on_clay);
  RUN_TEST(test_tool_shadow_on_triangles);
  RUN_TEST(test_closed_mesh_blob);
  RUN_TEST(test_kept_work_is_a_fresh_render);
  RUN_TEST(test_skin_worker_skips_a_still_material);
  return check_exit_code();
}
