// Scene loader: the default scene, blocks, explicit objects and connections,
// and the error message of every kind of bad input.
#include <sculpt/lattice.h>
#include <sculpt/scene_loader.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <initializer_list>
#include <limits>
#include <string>
#include <vector>

#include "check.h"

using namespace sculpt;

namespace {

/// Connections of an nx x ny x nz lattice joined to its 26 neighbours,
/// counted independently of the implementation: along one axis of n sites,
/// each site has 3 offsets in {-1, 0, 1} except the 2 ends, so 3n - 2 ordered
/// (site, neighbour-or-self) pairs. The product over the axes counts ordered
/// pairs including the n^3 self pairs; each connection is 2 ordered pairs.
long long lattice_connections(long long nx, long long ny, long long nz) {
  return ((3 * nx - 2) * (3 * ny - 2) * (3 * nz - 2) - nx * ny * nz) / 2;
}

/// Minimal world header used by the small scenes below.
const char* const kClay = R"(
[[material]]
name = "clay"
density = 1000.0
stiffness = 500.0
bond_damping = 0.2
friction = 0.4
tolerance = 3.0
)";

/// Loads `text` expecting an InputError whose message contains every one of `parts`.
void expect_error(const std::string& text, std::initializer_list<const char*> parts) {
  try {
    (void)load_scene_text(text, "t.toml");
    std::fprintf(stderr, "expected an InputError, but the scene loaded:\n%s\n", text.c_str());
    CHECK(false);
  } catch (const InputError& e) {
    const std::string message = e.what();
    if (std::getenv("SCENE_TEST_VERBOSE") != nullptr) std::printf("  %s\n", message.c_str());
    CHECK(message_has_all(message, parts));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "expected an InputError, got another exception: %s\n", e.what());
    CHECK(false);
  }
}

/// A clay scene with one block whose extra lines are `block_lines`.
std::string one_block(const std::string& block_lines) {
  return std::string(kClay) + "\n[[block]]\n" + block_lines;
}

void test_default_scene() {
  const World w = load_default_scene();
  // bar 17x5x5, wall 1x9x9, three 3x3x3 manipulators.
  CHECK(w.objects.size() == 425u + 81u + 3u * 27u);
  CHECK(w.materials.size() == 2u);
  CHECK(w.find_material("clay") == 0u);
  CHECK(w.find_material("steel") == 1u);
  CHECK(w.settings.dt == 0.0);  // "auto"
  CHECK_NEAR(w.settings.dt_safety, 0.9, 0.0);
  CHECK_NEAR(w.settings.gravity.z(), -9.81, 0.0);
  CHECK(w.settings.integrator == Integrator::kImplicitEuler);
  CHECK(w.settings.vicinity == VicinityMethod::kHalf);
  CHECK(w.settings.floor.enabled);
  CHECK(w.settings.floor.height == 0.0);
  CHECK(w.materials[0].flow_rate > 0.0);  // the clay is plastic
  CHECK(w.materials[1].flow_rate == 0.0);
  CHECK(w.group_names.size() == 4u);

  // The bar (the first 425 objects) spans x in [0, 0.16]; exactly the 25
  // objects at its -x end are fixed.
  int fixed_end = 0;
  bool flags_match = true;
  for (Index i = 0; i < 425; ++i) {
    CHECK(w.objects.material[i] == 0u);
    const bool at_min_x = std::fabs(w.objects.position[i].x() - 0.0) < 1e-9;
    if (at_min_x) ++fixed_end;
    if ((w.objects.fixed[i] != 0) != at_min_x) flags_match = false;
    if (at_min_x && w.objects.inv_mass[i] != 0.0) flags_match = false;
  }
  CHECK(fixed_end == 25);
  CHECK(flags_match);
  // Wall and manipulators: all fixed, steel, in a rigid group.
  bool rest_fixed = true;
  for (Index i = 425; i < w.objects.size(); ++i) {
    rest_fixed = rest_fixed && w.objects.fixed[i] != 0 && w.objects.material[i] == 1u &&
                 w.objects.group[i] != kNoGroup;
  }
  CHECK(rest_fixed);
  // Bar lattice, no wall lattice (connect = false), three manipulator lattices.
  CHECK(static_cast<long long>(w.connections.size()) ==
        lattice_connections(17, 5, 5) + 3 * lattice_connections(3, 3, 3));
  // The bar's mass: density * spacing^3 per object.
  CHECK_NEAR(w.objects.mass[0], 2000.0 * 1e-6, 1e-15);  // clay 2000 kg/m^3, 1 cm cells
}

void test_default_scene_file_matches_embedded() {
  // The asset file and the embedded copy are the same text.
  std::ifstream in(SCULPT_SOURCE_DIR "/assets/scenes/default.toml", std::ios::binary);
  CHECK(in.good());
  const std::string file((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  CHECK(file == std::string(default_scene_text()));
  const World w = load_scene_file(SCULPT_SOURCE_DIR "/assets/scenes/default.toml");
  CHECK(w.objects.size() == 587u);
}

void test_documented_example() {
  // The complete example of docs/scene-format.md (its last ```toml block) loads as described.
  std::ifstream in(SCULPT_SOURCE_DIR "/docs/scene-format.md", std::ios::binary);
  CHECK(in.good());
  const std::string doc((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::size_t start = doc.rfind("```toml\n");
  CHECK(start != std::string::npos);
  if (start == std::string::npos) return;
  const std::size_t body = start + 8;
  const std::size_t end = doc.find("```", body);
  CHECK(end != std::string::npos);
  const World w = load_scene_text(doc.substr(body, end - body), "scene-format.md example");
  CHECK(w.objects.size() == 425u + 27u + 2u);
  CHECK(w.settings.duration == 2.0);
  // The clamped end and the held tip: 25 + 25 fixed beam objects.
  int fixed = 0;
  for (Index i = 0; i < 425; ++i) fixed += w.objects.fixed[i];
  CHECK(fixed == 50);
  CHECK(w.objects.fixed[452] == 1 && w.objects.fixed[453] == 0);
  CHECK(w.objects.velocity[430] == Vec3(0, 0, -0.5));
  const Index last = w.connections.size() - 1;
  CHECK(w.connections.kind[last] == ConnectionKind::kExplicit);
  CHECK(w.connections.a[last] == 452u && w.connections.b[last] == 453u);
  CHECK_NEAR(w.connections.rest_length[last], 0.05, 1e-15);
  CHECK(static_cast<long long>(w.connections.size()) ==
        lattice_connections(17, 5, 5) + lattice_connections(3, 3, 3) + 1);
}

void test_block_counts() {
  const World w = load_scene_text(one_block("counts = [5, 5, 17]\nspacing = 0.01\n"), "block");
  CHECK(w.objects.size() == 425u);
  CHECK(lattice_connections(5, 5, 17) == 3928);
  CHECK(static_cast<long long>(w.connections.size()) == lattice_connections(5, 5, 17));
  // Every lattice connection starts at its current length and is kLattice.
  bool rest_ok = true;
  for (Index c = 0; c < w.connections.size(); ++c) {
    const double d = (w.objects.position[w.connections.a[c]] - w.objects.position[w.connections.b[c]]).norm();
    rest_ok = rest_ok && std::fabs(d - w.connections.rest_length[c]) < 1e-12 &&
              w.connections.kind[c] == ConnectionKind::kLattice &&
              w.connections.a[c] < w.connections.b[c];
  }
  CHECK(rest_ok);
  // Other sizes, including flat and single-object blocks.
  for (const auto& c : std::vector<std::array<int, 3>>{{1, 1, 1}, {2, 1, 1}, {2, 2, 2}, {4, 3, 1}, {3, 4, 5}}) {
    const std::string counts = "counts = [" + std::to_string(c[0]) + ", " + std::to_string(c[1]) +
                               ", " + std::to_string(c[2]) + "]\n";
    const World b = load_scene_text(one_block(counts), "block");
    CHECK(b.objects.size() == static_cast<Index>(c[0] * c[1] * c[2]));
    CHECK(static_cast<long long>(b.connections.size()) == lattice_connections(c[0], c[1], c[2]));
  }
  // connect = false: no connections.
  const World loose = load_scene_text(one_block("counts = [3, 3, 3]\nconnect = false\n"), "block");
  CHECK(loose.objects.size() == 27u);
  CHECK(loose.connections.size() == 0u);
}

void test_block_defaults_and_only_material() {
  // One material: a block may omit `material`; other keys take BlockDesc defaults.
  const World w = load_scene_text(one_block("name = \"b\"\n"), "defaults");
  const BlockDesc d;
  CHECK(w.objects.size() == static_cast<Index>(d.counts[0] * d.counts[1] * d.counts[2]));
  CHECK_NEAR(w.objects.radius[0], d.radius, 0.0);
  CHECK(w.objects.material[0] == 0u);
  CHECK(w.objects.group[0] == kNoGroup);
  // World defaults.
  const WorldSettings s;
  CHECK(w.settings.dt == s.dt);
  CHECK(w.settings.dt_safety == s.dt_safety);
  CHECK(w.settings.leaf_size == s.leaf_size);
  CHECK(w.settings.duration == s.duration);
  CHECK(w.settings.slip_velocity == s.slip_velocity);
  // Material defaults.
  const World m = load_scene_text("[[material]]\nname = \"m\"\n[[block]]\ncounts = [1, 1, 1]\n", "m");
  const Material def;
  CHECK(m.materials[0].density == def.density);
  CHECK(m.materials[0].stiffness == def.stiffness);
  CHECK(m.materials[0].tolerance == def.tolerance);
  CHECK(m.materials[0].color == def.color);
}

void test_world_settings() {
  const World w = load_scene_text(std::string(R"(
[world]
dt = 1e-4
dt_safety = 1
integrator = "euler"
gravity = [1, 2, -3.5]
duration = 2.5
vicinity = "median"
leaf_size = 8
slip_velocity = 0.01
)") + kClay + "[[block]]\ncounts = [1, 1, 1]\n",
                                  "world");
  CHECK_NEAR(w.settings.dt, 1e-4, 0.0);
  CHECK_NEAR(w.settings.dt_safety, 1.0, 0.0);
  CHECK(w.settings.integrator == Integrator::kForwardEuler);
  CHECK(w.settings.gravity == Vec3(1, 2, -3.5));
  CHECK_NEAR(w.settings.duration, 2.5, 0.0);
  CHECK(w.settings.vicinity == VicinityMethod::kMedian);
  CHECK(w.settings.leaf_size == 8);
  CHECK_NEAR(w.settings.slip_velocity, 0.01, 0.0);
  const World b = load_scene_text(std::string("[world]\nvicinity = \"brute\"\n") + kClay +
                                      "[[block]]\ncounts = [1, 1, 1]\n",
                                  "brute");
  CHECK(b.settings.vicinity == VicinityMethod::kBrute);
}

void test_materials() {
  const World w = load_scene_text(R"(
[[material]]
name = "a"
density = 2000
stiffness = 10
bond_damping = 0
drag = 0.5
friction = 0
tolerance = "inf"
color = [0, 0.5, 1]

[[material]]
name = "b"

[[block]]
material = "b"
counts = [1, 1, 2]

[[block]]
material = "a"
counts = [2, 1, 1]
spacing = 0.1
)",
                                  "materials");
  CHECK(w.materials.size() == 2u);
  const Material& a = w.materials[0];
  CHECK(a.name == "a");
  CHECK(a.density == 2000.0);
  CHECK(a.stiffness == 10.0);
  CHECK(a.bond_damping == 0.0);
  CHECK(a.drag == 0.5);
  CHECK(std::isinf(a.tolerance) && a.tolerance > 0);
  CHECK(a.color == Eigen::Vector3f(0.0f, 0.5f, 1.0f));
  CHECK(w.objects.size() == 4u);
  CHECK(w.objects.material[0] == 1u && w.objects.material[1] == 1u);
  CHECK(w.objects.material[2] == 0u && w.objects.material[3] == 0u);
  // Lattice mass = density * spacing^3; the unbreakable material's bond is unbreakable.
  CHECK_NEAR(w.objects.mass[2], 2000.0 * 1e-3, 1e-12);
  CHECK(w.connections.size() == 2u);
  CHECK(std::isinf(w.connections.tolerance[1]));
  CHECK(w.connections.stiffness[1] == 10.0);
}

void test_rotation() {
  // A row of 3 along x, turned 90 degrees about z, lies along y.
  const World z = load_scene_text(
      one_block("counts = [3, 1, 1]\nspacing = 1.0\nradius = 0.5\ncenter = [1, 2, 3]\nrotation = [0, 0, 90]\n"),
      "rot");
  CHECK(z.objects.size() == 3u);
  std::vector<double> ys;
  for (Index i = 0; i < 3; ++i) {
    CHECK_NEAR(z.objects.position[i].x(), 1.0, 1e-12);
    CHECK_NEAR(z.objects.position[i].z(), 3.0, 1e-12);
    ys.push_back(z.objects.position[i].y());
  }
  std::sort(ys.begin(), ys.end());
  CHECK_NEAR(ys[0], 1.0, 1e-12);
  CHECK_NEAR(ys[1], 2.0, 1e-12);
  CHECK_NEAR(ys[2], 3.0, 1e-12);
  // Order: about x first, then y. A column along y turned 90 about x lies
  // along z, and 90 about y then takes z to x: the result lies along x.
  // (The other order would leave it along z.)
  const World xy = load_scene_text(
      one_block("counts = [1, 3, 1]\nspacing = 1.0\nradius = 0.5\nrotation = [90, 90, 0]\n"), "rot");
  std::vector<double> xs;
  for (Index i = 0; i < 3; ++i) {
    CHECK_NEAR(xy.objects.position[i].y(), 0.0, 1e-12);
    CHECK_NEAR(xy.objects.position[i].z(), 0.0, 1e-12);
    xs.push_back(xy.objects.position[i].x());
  }
  std::sort(xs.begin(), xs.end());
  CHECK_NEAR(xs[0], -1.0, 1e-12);
  CHECK_NEAR(xs[2], 1.0, 1e-12);
}

void test_fixed_faces_and_boxes() {
  // 3 x 3 x 3, +z face fixed: 9 objects, all with top z.
  const World f = load_scene_text(
      one_block("counts = [3, 3, 3]\nspacing = 1.0\nradius = 0.5\nfixed_faces = [\"+z\"]\n"), "faces");
  int fixed = 0;
  bool top = true;
  for (Index i = 0; i < f.objects.size(); ++i) {
    if (f.objects.fixed[i]) {
      ++fixed;
      top = top && std::fabs(f.objects.position[i].z() - 1.0) < 1e-12;
    }
  }
  CHECK(fixed == 9);
  CHECK(top);
  // Two opposite faces: 18.
  const World two = load_scene_text(
      one_block("counts = [3, 3, 3]\nspacing = 1.0\nradius = 0.5\nfixed_faces = [\"-y\", \"+y\"]\n"),
      "faces");
  fixed = 0;
  for (Index i = 0; i < two.objects.size(); ++i) fixed += two.objects.fixed[i];
  CHECK(fixed == 18);

  // A row of 5 along x at x = -2..2; a box over x in [0.5, 2.5] fixes the last two,
  // a second box around the origin fixes the middle one.
  const World b = load_scene_text(one_block(R"(counts = [5, 1, 1]
spacing = 1.0
radius = 0.4
velocity = [0, 0, 1]
fixed_boxes = [ { min = [0.5, -1, -1], max = [2.5, 1, 1] },
                { min = [-0.1, -0.1, -0.1], max = [0.1, 0.1, 0.1] } ]
)"),
                                  "boxes");
  CHECK(b.objects.size() == 5u);
  for (Index i = 0; i < 5; ++i) {
    const double x = b.objects.position[i].x();
    const bool expect_fixed = x > 0.4 || std::fabs(x) < 0.05;
    CHECK((b.objects.fixed[i] != 0) == expect_fixed);
    CHECK((b.objects.inv_mass[i] == 0.0) == expect_fixed);
    if (!expect_fixed) CHECK(b.objects.velocity[i] == Vec3(0, 0, 1));
  }
  // Every object fixed.
  const World all = load_scene_text(one_block("counts = [2, 2, 2]\nfixed = true\n"), "all");
  bool every = true;
  for (Index i = 0; i < all.objects.size(); ++i) every = every && all.objects.fixed[i];
  CHECK(every);
}

void test_groups() {
  World w = load_scene_text(std::string(kClay) + R"(
[[block]]
counts = [1, 1, 2]
group = "g1"
[[block]]
counts = [1, 1, 1]
center = [1, 0, 0]
group = "g2"
[[object]]
position = [5, 0, 0]
radius = 0.1
group = "g1"
)",
                                  "groups");
  CHECK(w.group_names.size() == 2u);
  CHECK(w.objects.group[0] == w.group_index("g1"));
  CHECK(w.objects.group[2] != w.objects.group[0]);
  CHECK(w.objects.group[3] == w.objects.group[0]);
}

void test_objects_and_connections() {
  // A block of 2 first (objects 0 and 1), then three explicit objects
  // (objects 2, 3, 4): connection indices count [[object]] entries only.
  const World w = load_scene_text(R"(
[[material]]
name = "soft"
density = 500
stiffness = 100
bond_damping = 0.1
friction = 0.2
tolerance = 5

[[material]]
name = "hard"
density = 4000
stiffness = 300
bond_damping = 0.3
friction = 0.8
tolerance = 2

[[block]]
material = "soft"
counts = [2, 1, 1]
spacing = 0.01

[[object]]
position = [0, 0, 1]
radius = 0.1
material = "soft"

[[object]]
position = [0, 0, 1.5]
velocity = [1, 2, 3]
radius = 0.2
mass = 7.5
material = "hard"

[[object]]
position = [0, 2, 1]
radius = 0.1
material = "hard"
fixed = true

[[connection]]
a = 0
b = 1

[[connection]]
a = 2
b = 0
rest_length = 0.25
stiffness = 42
damping = 0.5
friction = 0
tolerance = "inf"
)",
                                  "explicit");
  CHECK(w.objects.size() == 5u);
  CHECK(w.objects.position[2] == Vec3(0, 0, 1));
  CHECK(w.objects.velocity[3] == Vec3(1, 2, 3));
  CHECK(w.objects.mass[3] == 7.5);
  // Default mass: density * (2 r)^3.
  CHECK_NEAR(w.objects.mass[2], 500.0 * 0.2 * 0.2 * 0.2, 1e-12);
  CHECK_NEAR(w.objects.mass[4], 4000.0 * 0.2 * 0.2 * 0.2, 1e-12);
  CHECK(w.objects.fixed[4] == 1 && w.objects.inv_mass[4] == 0.0);
  CHECK(w.objects.material[3] == 1u);
  CHECK(w.objects.stiffness[3] == 300.0);

  // One lattice connection (the block) + two explicit ones.
  CHECK(w.connections.size() == 3u);
  CHECK(w.connections.kind[0] == ConnectionKind::kLattice);
  // [[object]] 0 and 1 are objects 2 and 3; defaults combine the two objects.
  CHECK(w.connections.a[1] == 2u && w.connections.b[1] == 3u);
  CHECK(w.connections.kind[1] == ConnectionKind::kExplicit);
  const ContactParameters p = combine_contact(w.objects, 2, 3);
  CHECK_NEAR(w.connections.rest_length[1], 0.5, 1e-15);  // current distance, not r1 + r2
  CHECK(w.connections.stiffness[1] == p.stiffness);
  CHECK(w.connections.damping[1] == p.damping);
  CHECK(w.connections.friction[1] == p.friction);
  CHECK(w.connections.tolerance[1] == p.tolerance);
  // [[object]] 2 and 0 are objects 4 and 2, stored with a < b; given values kept.
  CHECK(w.connections.a[2] == 2u && w.connections.b[2] == 4u);
  CHECK(w.connections.kind[2] == ConnectionKind::kExplicit);
  CHECK(w.connections.rest_length[2] == 0.25);
  CHECK(w.connections.stiffness[2] == 42.0);
  CHECK(w.connections.damping[2] == 0.5);
  CHECK(w.connections.friction[2] == 0.0);
  CHECK(std::isinf(w.connections.tolerance[2]));

  // Objects only, no block.
  const World only = load_scene_text(std::string(kClay) + "[[object]]\nposition = [0, 0, 0]\nradius = 1\n",
                                     "only");
  CHECK(only.objects.size() == 1u);
  CHECK(only.connections.size() == 0u);
}

void test_missing_and_empty_files() {
  try {
    (void)load_scene_file("/nonexistent/dir/no-such-scene.toml");
    CHECK(false);
  } catch (const InputError& e) {
    const std::string m = e.what();
    CHECK(m.find("cannot open scene file '/nonexistent/dir/no-such-scene.toml'") != std::string::npos);
    CHECK(m.find("No such file or directory") != std::string::npos);
  }
  {
    std::FILE* f = std::fopen("scene_test_empty.toml", "wb");
    CHECK(f != nullptr);
    if (f) std::fclose(f);
    try {
      (void)load_scene_file("scene_test_empty.toml");
      CHECK(false);
    } catch (const InputError& e) {
      const std::string m = e.what();
      CHECK(m.find("scene_test_empty.toml") != std::string::npos);
      CHECK(m.find("empty") != std::string::npos);
    }
    std::remove("scene_test_empty.toml");
  }
  expect_error("", {"t.toml", "empty"});
  expect_error("# only a comment\n\n", {"t.toml", "empty"});
  expect_error("[world]\ndt = 0.001\n", {"t.toml", "scene has no objects"});
  expect_error(std::string(kClay), {"scene has no objects"});
  // A directory is not a scene file.
  try {
    (void)load_scene_file(".");
    CHECK(false);
  } catch (const InputError& e) {
    CHECK(std::string(e.what()).find("'.'") != std::string::npos);
  }
}

void test_syntax_errors() {
  // toml++ parse errors become FILE:LINE:COL: message.
  expect_error("[world]\ndt = 0.1\ngravity = [0, 0,\n", {"t.toml:"});
  expect_error("[world]\n\ndt = = 3\n", {"t.toml:3:"});
  expect_error("[world]\ndt = 1\ndt = 2\n", {"t.toml:3:"});
  expect_error("[[block]\n", {"t.toml:1:"});
  expect_error(std::string("\xff\xfe garbage"), {"t.toml:1:"});
}

void test_unknown_keys() {
  // A typo names the key, its line and the closest known key.
  expect_error("[[material]]\nname = \"m\"\nstifness = 3\n",
               {"t.toml:3:1:", "material[0].stifness", "unknown key", "stiffness"});
  expect_error("[world]\ngravty = [0, 0, 1]\n", {"t.toml:2:", "world.gravty", "did you mean \"gravity\""});
  expect_error(one_block("counts = [1, 1, 1]\ncenter = [0, 0, 0]\ncentre = [0, 0, 0]\n"),
               {"block[0].centre", "did you mean \"center\""});
  expect_error(one_block("counts = [1, 1, 1]\nfixed_boxes = [{min = [0, 0, 0], max = [1, 1, 1], maz = 1}]\n"),
               {"block[0].fixed_boxes[0].maz", "unknown key"});
  expect_error(std::string(kClay) + "[[object]]\nposition = [0, 0, 0]\nradius = 1\nspeed = [1, 0, 0]\n",
               {"object[0].speed", "unknown key", "velocity"});
  expect_error(std::string(kClay) +
                   "[[object]]\nposition = [0, 0, 0]\nradius = 1\n[[object]]\nposition = [1, 0, 0]\nradius = 1\n"
                   "[[connection]]\na = 0\nb = 1\nrest = 1\n",
               {"connection[0].rest", "unknown key"});
  // Top level: a misspelt section, and a key with no section at all.
  expect_error(std::string(kClay) + "[[blocks]]\ncounts = [1, 1, 1]\n", {"blocks", "did you mean \"block\""});
  expect_error("dt = 0.1\n" + std::string(kClay) + "[[block]]\n", {"t.toml:1:1:", "dt", "unknown key", "key of [world]"});
  expect_error("counts = [1, 1, 1]\n" + std::string(kClay) + "[[block]]\n", {"t.toml:1:1:", "counts", "[[block]]"});
  expect_error(std::string(kClay) + "counts = [1, 1, 1]\n[[block]]\n",
               {"t.toml:9:1:", "material[0].counts", "key of [[block]]"});
  // With no close match, the known keys are listed.
  expect_error("[world]\nzzzzzzzz = 1\n", {"world.zzzzzzzz", "expected one of", "dt_safety"});
}

void test_world_errors() {
  const std::string tail = std::string(kClay) + "[[block]]\ncounts = [1, 1, 1]\n";
  expect_error("[world]\ndt = -0.1\n" + tail, {"t.toml:2:", "world.dt", "> 0", "auto"});
  expect_error("[world]\ndt = 0\n" + tail, {"world.dt", "> 0"});
  expect_error("[world]\ndt = \"fast\"\n" + tail, {"world.dt", "\"auto\"", "\"fast\""});
  expect_error("[world]\ndt = nan\n" + tail, {"world.dt", "nan"});
  expect_error("[world]\ndt_safety = 1.5\n" + tail, {"world.dt_safety", "(0, 1]"});
  expect_error("[world]\ndt_safety = 0\n" + tail, {"world.dt_safety", "(0, 1]"});
  expect_error("[world]\nintegrator = \"rk4\"\n" + tail, {"world.integrator", "symplectic", "euler", "rk4"});
  expect_error("[world]\ngravity = [0, 0]\n" + tail, {"t.toml:2:", "world.gravity", "3 numbers"});
  expect_error("[world]\ngravity = [0, 0, inf]\n" + tail, {"world.gravity[2]", "inf"});
  expect_error("[world]\ngravity = [0, \"down\", 0]\n" + tail, {"world.gravity[1]", "number", "string"});
  expect_error("[world]\ngravity = 9.81\n" + tail, {"world.gravity", "array of 3 numbers"});
  expect_error("[world]\nduration = -1\n" + tail, {"world.duration", "> 0"});
  expect_error("[world]\nvicinity = \"octree\"\n" + tail, {"world.vicinity", "half", "median", "brute"});
  expect_error("[world]\nleaf_size = 0\n" + tail, {"world.leaf_size", "integer"});
  expect_error("[world]\nleaf_size = 2.5\n" + tail, {"world.leaf_size", "integer"});
  expect_error("[world]\nleaf_size = 99999999999\n" + tail, {"world.leaf_size", "integer"});
  expect_error("[world]\nslip_velocity = 0\n" + tail, {"world.slip_velocity", "> 0"});
  expect_error("world = 3\n" + tail, {"t.toml:1:", "world", "table"});
}

void test_material_errors() {
  const std::string block = "[[block]]\ncounts = [1, 1, 1]\n";
  expect_error("[[material]]\ndensity = 3\n" + block, {"t.toml:1:", "material[0].name", "missing"});
  expect_error("[[material]]\nname = 3\n" + block, {"material[0].name", "string"});
  expect_error("[[material]]\nname = \"\"\n" + block, {"material[0].name", "non-empty"});
  expect_error("[[material]]\nname = \"a\"\n[[material]]\nname = \"a\"\n" + block,
               {"t.toml:4:", "material[1].name", "duplicate", "material[0]"});
  expect_error("[[material]]\nname = \"a\"\ndensity = -5\n" + block,
               {"t.toml:3:", "material[0].density", "> 0", "-5"});
  expect_error("[[material]]\nname = \"a\"\ndensity = \"heavy\"\n" + block,
               {"material[0].density", "number", "string"});
  expect_error("[[material]]\nname = \"a\"\nstiffness = 0\n" + block, {"material[0].stiffness", "> 0"});
  expect_error("[[material]]\nname = \"a\"\nbond_damping = -0.1\n" + block, {"material[0].bond_damping", ">= 0"});
  expect_error("[[material]]\nname = \"a\"\ndrag = -1\n" + block, {"material[0].drag", ">= 0"});
  expect_error("[[material]]\nname = \"a\"\nfriction = -1\n" + block, {"material[0].friction", ">= 0"});
  expect_error("[[material]]\nname = \"a\"\ntolerance = -1\n" + block, {"material[0].tolerance", ">= 0", "inf"});
  expect_error("[[material]]\nname = \"a\"\ntolerance = \"never\"\n" + block, {"material[0].tolerance", "\"inf\""});
  expect_error("[[material]]\nname = \"a\"\ntolerance = inf\n" + block, {"material[0].tolerance", "\"inf\""});
  expect_error("[[material]]\nname = \"a\"\ndensity = nan\n" + block, {"material[0].density", "nan"});
  expect_error("[[material]]\nname = \"a\"\ncolor = [1, 0.5, 2]\n" + block, {"material[0].color[2]", "[0, 1]"});
  expect_error("[[material]]\nname = \"a\"\ncolor = \"red\"\n" + block, {"material[0].color", "[r, g, b]"});
  expect_error("material = \"a\"\n" + block, {"material", "[[material]]"});
  expect_error("[material]\nname = \"a\"\n" + block, {"material", "[[material]]"});
}

void test_block_errors() {
  expect_error(one_block("counts = [5, 0, 17]\n"), {"t.toml:11:", "block[0].counts[1]", "positive integer"});
  expect_error(one_block("counts = [5, 5]\n"), {"t.toml:11:", "block[0].counts", "3 positive integers"});
  expect_error(one_block("counts = [5, 5, 2.5]\n"), {"block[0].counts[2]", "integer"});
  expect_error(one_block("counts = [5, 5, 2.0]\n"), {"block[0].counts[2]", "integer"});
  expect_error(one_block("counts = [-1, 5, 5]\n"), {"block[0].counts[0]", "positive integer", "-1"});
  expect_error(one_block("counts = \"big\"\n"), {"block[0].counts", "3 positive integers"});
  expect_error(one_block("counts = [1000, 1000, 6]\n"), {"t.toml:11:", "block[0].counts", "5000000"});
  expect_error(one_block("counts = [5000000, 5000000, 5000000]\n"), {"block[0].counts", "5000000"});
  expect_error(one_block("counts = [99999999999, 1, 1]\n"), {"block[0].counts[0]", "5000000"});
  // Blocks within the per-block limit but over the scene limit together.
  std::string many = kClay;
  for (int i = 0; i < 5; ++i) many += "[[block]]\ncounts = [1000, 1000, 5]\n";
  expect_error(many, {"t.toml:17:", "block[4]", "25000000", "20000000"});
  expect_error(one_block("spacing = 0\n"), {"block[0].spacing", "> 0"});
  expect_error(one_block("spacing = -0.01\n"), {"block[0].spacing", "> 0"});
  expect_error(one_block("radius = -1\n"), {"t.toml:11:", "block[0].radius", "> 0"});
  expect_error(one_block("radius = nan\n"), {"block[0].radius", "nan"});
  expect_error(one_block("center = [0, 0, -inf]\n"), {"block[0].center[2]", "inf"});
  expect_error(one_block("rotation = [0, 0]\n"), {"block[0].rotation", "3 numbers"});
  expect_error(one_block("velocity = [0, 0, \"x\"]\n"), {"block[0].velocity[2]", "number"});
  expect_error(one_block("fixed = 1\n"), {"block[0].fixed", "true or false"});
  expect_error(one_block("connect = \"yes\"\n"), {"block[0].connect", "true or false"});
  expect_error(one_block("fixed_faces = [\"-x\", \"top\"]\n"), {"block[0].fixed_faces[1]", "\"+z\"", "top"});
  expect_error(one_block("fixed_faces = \"-x\"\n"), {"block[0].fixed_faces", "array"});
  expect_error(one_block("fixed_boxes = [{min = [1, 0, 0], max = [0, 1, 1]}]\n"),
               {"t.toml:11:", "block[0].fixed_boxes[0]", "min <= max"});
  expect_error(one_block("fixed_boxes = [{min = [0, 0, 0]}]\n"), {"block[0].fixed_boxes[0].max", "missing"});
  expect_error(one_block("fixed_boxes = [[0, 0, 0]]\n"), {"block[0].fixed_boxes[0]", "table"});
  expect_error(one_block("fixed_boxes = {min = [0, 0, 0], max = [1, 1, 1]}\n"), {"block[0].fixed_boxes", "array"});
  expect_error(one_block("group = 7\n"), {"block[0].group", "string"});
  expect_error(one_block("name = 7\n"), {"block[0].name", "string"});
  expect_error(one_block("material = \"steel\"\n"), {"t.toml:11:", "block[0].material", "unknown material", "\"clay\""});
  // Second block: the index in the path and the line.
  expect_error(one_block("counts = [1, 1, 1]\n[[block]]\nspacing = \"wide\"\n"),
               {"t.toml:13:", "block[1].spacing"});
  // Material required when there are several, and when there are none.
  expect_error("[[material]]\nname = \"a\"\n[[material]]\nname = \"b\"\n[[block]]\ncounts = [1, 1, 1]\n",
               {"t.toml:5:", "block[0].material", "missing", "\"a\"", "\"b\""});
  expect_error("[[block]]\ncounts = [1, 1, 1]\n", {"block[0].material", "no [[material]]"});
  expect_error("block = 5\n", {"block", "[[block]]"});
}

void test_object_errors() {
  const std::string m = kClay;
  expect_error(m + "[[object]]\nradius = 1\n", {"object[0].position", "missing"});
  expect_error(m + "[[object]]\nposition = [0, 0, 0]\n", {"object[0].radius", "missing", "> 0"});
  expect_error(m + "[[object]]\nposition = [0, 0, 0]\nradius = -1\n", {"t.toml:11:", "object[0].radius", "> 0", "-1"});
  expect_error(m + "[[object]]\nposition = [0, 0, 0]\nradius = 0\n", {"object[0].radius", "> 0"});
  expect_error(m + "[[object]]\nposition = [0, 0, 0]\nradius = 1\nmass = -2\n",
               {"t.toml:12:", "object[0].mass", "> 0", "-2"});
  expect_error(m + "[[object]]\nposition = [0, 0, 0]\nradius = 1\nmass = 0\n", {"object[0].mass", "> 0"});
  expect_error(m + "[[object]]\nposition = [0, nan, 0]\nradius = 1\n", {"object[0].position[1]", "nan"});
  expect_error(m + "[[object]]\nposition = [0, 0, 0]\nradius = 1\nvelocity = 3\n", {"object[0].velocity", "3 numbers"});
  expect_error(m + "[[object]]\nposition = [0, 0, 0]\nradius = 1\nmaterial = \"rock\"\n",
               {"object[0].material", "unknown material", "rock"});
  expect_error(m + "[[object]]\nposition = [0, 0, 0]\nradius = 1\nfixed = \"no\"\n", {"object[0].fixed", "true or false"});
  expect_error(m + "[[object]]\nposition = [0, 0, 0]\nradius = 1\ngroup = \"\"\n", {"object[0].group", "non-empty"});
  // A default mass that overflows is refused, not passed on as inf.
  expect_error("[[material]]\nname = \"d\"\ndensity = 1e300\n[[object]]\nposition = [0, 0, 0]\nradius = 1e10\n",
               {"object[0].mass"});
}

void test_connection_errors() {
  const std::string two = std::string(kClay) + R"(
[[block]]
counts = [3, 1, 1]
[[object]]
position = [0, 0, 0]
radius = 1
[[object]]
position = [1, 0, 0]
radius = 1
)";  // the [[connection]] entries below start on line 18
  expect_error(two + "[[connection]]\na = 0\nb = 2\n", {"t.toml:20:", "connection[0].b", "[0, 1]"});
  expect_error(two + "[[connection]]\na = -1\nb = 1\n", {"t.toml:19:", "connection[0].a", "[0, 1]"});
  expect_error(two + "[[connection]]\na = 1\nb = 1\n", {"t.toml:20:", "connection[0].b", "different"});
  expect_error(two + "[[connection]]\na = 0\n", {"connection[0].b", "missing"});
  expect_error(two + "[[connection]]\na = 0.5\nb = 1\n", {"connection[0].a", "integer"});
  expect_error(two + "[[connection]]\na = 0\nb = 1\n[[connection]]\na = 1\nb = 0\n",
               {"t.toml:21:", "connection[1]", "duplicate", "connection[0]"});
  expect_error(two + "[[connection]]\na = 0\nb = 1\nrest_length = -1\n", {"connection[0].rest_length", ">= 0"});
  expect_error(two + "[[connection]]\na = 0\nb = 1\nstiffness = -1\n", {"connection[0].stiffness", ">= 0"});
  expect_error(two + "[[connection]]\na = 0\nb = 1\ndamping = nan\n", {"connection[0].damping", "nan"});
  expect_error(two + "[[connection]]\na = 0\nb = 1\nfriction = -1\n", {"connection[0].friction", ">= 0"});
  expect_error(two + "[[connection]]\na = 0\nb = 1\ntolerance = -1\n", {"connection[0].tolerance", "inf"});
  // No [[object]] entries at all: block objects cannot be connected explicitly.
  expect_error(one_block("counts = [2, 1, 1]\n") + "[[connection]]\na = 0\nb = 1\n",
               {"connection[0].a", "no [[object]]"});
}

}  // namespace

int main() {
  RUN_TEST(test_default_scene);
  RUN_TEST(test_default_scene_file_matches_embedded);
  RUN_TEST(test_documented_example);
  RUN_TEST(test_block_counts);
  RUN_TEST(test_block_defaults_and_only_material);
  RUN_TEST(test_world_settings);
  RUN_TEST(test_materials);
  RUN_TEST(test_rotation);
  RUN_TEST(test_fixed_faces_and_boxes);
  RUN_TEST(test_groups);
  RUN_TEST(test_objects_and_connections);
  RUN_TEST(test_missing_and_empty_files);
  RUN_TEST(test_syntax_errors);
  RUN_TEST(test_unknown_keys);
  RUN_TEST(test_world_errors);
  RUN_TEST(test_material_errors);
  RUN_TEST(test_block_errors);
  RUN_TEST(test_object_errors);
  RUN_TEST(test_connection_errors);
  return check_exit_code();
}
