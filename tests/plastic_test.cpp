// Clay that keeps its shape (docs/model.md, "Plastic flow"; the presets of
// docs/scene-format.md): on the default scene a bend stays bent without R, a
// press of the tip stays, a fast pull still tears the bar and a slow one makes
// it flow; the floor holds a dropped piece and stops a tool driven into it;
// rubber springs back and steel does not visibly deform.
#include <sculpt/lattice.h>
#include <Eigen/Geometry>
#include <sculpt/manipulator.h>
#include <sculpt/scene_loader.h>
#include <sculpt/solids.h>
#include <sculpt/stepper.h>
#include <sculpt/world.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "check.h"

using namespace sculpt;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr Index kBar = 425;  // the default scene's bar: objects 0..424, x fastest (17), then y (5), then z (5)

// Steps until the world's clock has advanced by `seconds`, tools kept above the floor.
void run_for(World& world, Stepper& stepper, std::vector<Manipulator>& tools, double seconds) {
  const double end = world.time + seconds - 1e-9;
  while (world.time < end) {
    for (Manipulator& m : tools) m.keep_above_floor(world, stepper.time_step(world));
    CHECK(stepper.step(world) == StepStatus::kOk);
  }
}

// Mean position of the bar's cross-section at lattice column x (0..16).
Vec3 section(const World& world, int x) {
  Vec3 sum = Vec3::Zero();
  for (int k = 0; k < 25; ++k) sum += world.objects.position[static_cast<std::size_t>(k * 17 + x)];
  return sum / 25.0;
}

// Lattice bonds left (contacts come and go; bonds only break).
Index bonds(const World& world) {
  Index n = 0;
  for (ConnectionKind k : world.connections.kind) n += k == ConnectionKind::kLattice;
  return n;
}

// The angle of the bar's free end below the horizontal, degrees.
double end_angle(const World& world) {
  const Vec3 d = section(world, 16) - section(world, 12);
  return std::atan2(-d.z(), d.x()) * 180.0 / kPi;
}

void test_bend_stays() {
  World world = load_default_scene();
  world.settings.floor.enabled = false;  // room below the bar for a right-angle bend
  std::vector<Manipulator> tools = find_manipulators(world);
  Stepper stepper(2);
  Manipulator& tool = tools[0];  // above the free end
  run_for(world, stepper, tools, 0.3);
  const Index bonds_before = bonds(world);
  // Down onto the tip and on, then down and toward the wall so that the tip keeps being pushed round.
  tool.set_velocity(world, Vec3(0.0, 0.0, -0.05));
  run_for(world, stepper, tools, 1.6);
  tool.set_velocity(world, Vec3(-0.035, 0.0, -0.035));
  run_for(world, stepper, tools, 1.6);
  tool.set_velocity(world, Vec3::Zero());
  run_for(world, stepper, tools, 0.3);
  const double bent = end_angle(world);
  // Withdraw away from the bar and let it be.
  tool.set_velocity(world, Vec3(0.1, 0.0, 0.0));
  run_for(world, stepper, tools, 0.6);
  tool.set_velocity(world, Vec3::Zero());
  run_for(world, stepper, tools, 1.5);
  const double after = end_angle(world);
  std::printf("  bend: the free end at %.1f degrees while held, %.1f degrees 1.5 s after the tool left (springs back %.1f%%); %u of %u bonds broken\n",
              bent, after, 100.0 * (bent - after) / bent, bonds_before - bonds(world), bonds_before);
  CHECK(bent >= 80.0);
  CHECK(after >= 0.9 * bent);
}

constexpr const char* kSlab = R"(
[world]
gravity = [0.0, 0.0, -9.81]
[floor]
height = 0.0
[[material]]
name = "clay"
preset = "clay"
[[material]]
name = "steel"
preset = "steel"
[[block]]
name = "slab"
material = "clay"
counts = [17, 9, 4]
spacing = 0.01
radius = 0.0055
center = [0.0, 0.0, 0.0205]
[[block]]
name = "manipulator-1"
material = "steel"
counts = [3, 3, 3]
spacing = 0.01
radius = 0.0055
center = [0.0, 0.0, 0.07]
fixed = true
group = "manipulator-1"
)";

void test_dent_stays() {
  // The tool pressed 5 mm into the slab's top and withdrawn leaves a dent:
  // the face under it stays at least 3 mm down, the slab 3 cm and more away
  // stays within 0.5 mm, and no bond breaks. (Pressed into the side of the
  // cantilevered bar instead, the clay bends at the wall before it dents: the
  // root's bending stress grows with the lever, the contact's does not; the
  // table backs the slab as a hand backs real clay.)
  World world = load_scene_text(kSlab, "slab.toml");
  std::vector<Manipulator> tools = find_manipulators(world);
  CHECK(tools.size() == 1);
  Stepper stepper(2);
  Manipulator& tool = tools[0];
  const Index slab = 17 * 9 * 4;
  run_for(world, stepper, tools, 0.5);  // settle on the table
  std::vector<Vec3> before(world.objects.position.begin(), world.objects.position.begin() + slab);
  double top = -1.0;
  for (Index i = 0; i < slab; ++i) top = std::max(top, before[i].z() + world.objects.radius[i]);
  double bottom = 1.0;
  for (Index i : tool.members()) bottom = std::min(bottom, world.objects.position[i].z() - world.objects.radius[i]);
  const Index bonds_before = bonds(world);
  const double press = 0.005, speed = 0.01;
  tool.set_velocity(world, Vec3(0.0, 0.0, -speed));
  run_for(world, stepper, tools, (bottom - top + press) / speed);
  tool.set_velocity(world, Vec3::Zero());  // held a moment, as a thumb is
  run_for(world, stepper, tools, 0.3);
  tool.set_velocity(world, Vec3(0.0, 0.0, 0.02));
  run_for(world, stepper, tools, 1.0);
  tool.set_velocity(world, Vec3::Zero());
  run_for(world, stepper, tools, 1.0);
  double dent = 0.0, elsewhere = 0.0;
  for (Index i = 0; i < slab; ++i) {
    const Vec3& p = world.objects.position[i];
    const double off = std::max(std::fabs(before[i].x()), std::fabs(before[i].y()));
    if (off < 0.011 && before[i].z() > 0.025) dent = std::max(dent, before[i].z() - p.z());
    if (off > 0.03) elsewhere = std::max(elsewhere, (p - before[i]).norm());
  }
  std::printf("  dent: the top under the tool %.2f mm down after it left (pressed %.1f mm), the slab 3 cm and more away moved at most %.2f mm; %u of %u bonds broken\n",
              1e3 * dent, 1e3 * press, 1e3 * elsewhere, bonds_before - bonds(world), bonds_before);
  CHECK(dent >= 0.003);
  CHECK(elsewhere <= 0.0005);
  CHECK(bonds(world) == bonds_before);
}

// The centre of mass of every object, m.
Vec3 mass_centre(const World& world) {
  Vec3 c = Vec3::Zero();
  double m = 0.0;
  for (Index i = 0; i < world.objects.size(); ++i) {
    c += world.objects.mass[i] * world.objects.position[i];
    m += world.objects.mass[i];
  }
  return c / m;
}

// Angular momentum about the z axis through the centre of mass, kg m^2/s.
double spin_momentum(const World& world) {
  const Vec3 c = mass_centre(world);
  double l = 0.0;
  for (Index i = 0; i < world.objects.size(); ++i) {
    const Vec3 r = world.objects.position[i] - c;
    l += world.objects.mass[i] * r.cross(world.objects.velocity[i]).z();
  }
  return l;
}

// The angle (about z, unwrapped) the cube has turned: object 0's bearing
// from the centre of mass, followed step by step.
double bearing(const World& world) {
  const Vec3 r = world.objects.position[0] - mass_centre(world);
  return std::atan2(r.y(), r.x());
}

void test_spin_keeps_going() {
  // A piece cut off and set spinning keeps turning: lattice bonds carry no
  // friction (docs/model.md, "Friction on bonds"), so only the drag brakes
  // its spin. The symplectic step brakes it by exp(-d t / m) exactly; on the
  // implicit step, whose own numerical damping would stop a spin within a
  // second, each free piece's angular momentum is kept through the step
  // as far as the energy the step took allows (docs/model.md, "Spin on the
  // implicit step"): nearly the drag's backward Euler share
  // (1 + h d / m)^-steps is left. The cube turns by the angle its spin
  // integrates to. With the paper's friction on every bond (u = 0.3) both
  // steps brake the same spin far more (each bond's ends slide across it as
  // the body turns).
  for (const char* integrator : {"symplectic", "implicit"}) {
    const bool implicit = std::string(integrator) == "implicit";
    double kept[2] = {0.0, 0.0};
    double drag_share = 0.0, turned = 0.0, expected_turn = 0.0;
    for (int with_friction = 0; with_friction < 2; ++with_friction) {
      World world = load_scene_text(std::string("[world]\nintegrator = \"") + integrator +
                                        "\"\n[[material]]\nname = \"clay\"\npreset = \"clay\"\n"
                                        "[[block]]\nmaterial = \"clay\"\ncounts = [5, 5, 5]\nspacing = 0.01\n"
                                        "radius = 0.0055\n",
                                    "spin.toml");
      if (with_friction) {
        for (Index c = 0; c < world.connections.size(); ++c) world.connections.friction[c] = 0.3;
      }
      const double omega = 10.0;  // rad/s about z: the corners at 0.28 m/s
      for (Index i = 0; i < world.objects.size(); ++i) {
        const Vec3& p = world.objects.position[i];
        world.objects.velocity[i] = Vec3(-omega * p.y(), omega * p.x(), 0.0);
      }
      const double before = spin_momentum(world);
      const double rate = world.objects.drag[0] / world.objects.mass[0];  // 1/s
      Stepper stepper(1);
      double angle = bearing(world), total = 0.0, share = 1.0, integral = 0.0;
      while (world.time < 1.0 - 1e-9) {
        const double dt = stepper.time_step(world);
        const std::uint64_t substeps = stepper.counters().substeps;
        CHECK(stepper.step(world) == StepStatus::kOk);
        const double n = static_cast<double>(stepper.counters().substeps - substeps);
        const double h = dt / n;
        const double now = bearing(world);
        total += std::remainder(now - angle, 2.0 * M_PI);
        angle = now;
        // The drag's share of the spin after this step, and its integral.
        for (int k = 0; k < static_cast<int>(n); ++k) {
          share = implicit ? share / (1.0 + h * rate) : std::exp(-rate * (world.time - dt + (k + 1) * h));
          integral += h * share;
        }
      }
      kept[with_friction] = spin_momentum(world) / before;
      if (!with_friction) {
        drag_share = share;
        turned = total;
        expected_turn = omega * integral;
      }
    }
    std::printf("  spin (%s): %.1f%% of the angular momentum kept after 1 s (the drag's share: %.1f%%), turned "
                "%.3f rad (the spin integrates to %.3f); with friction on the bonds %.1f%% kept\n",
                integrator, 100.0 * kept[0], 100.0 * drag_share, turned, expected_turn, 100.0 * kept[1]);
    if (implicit) {
      // The turn that restores the spin is capped by the energy the solve
      // took (the step never adds energy): at least 90% of the drag's share
      // is kept, never more than it.
      CHECK(kept[0] > 0.9 * drag_share && kept[0] < 1.001 * drag_share);
      CHECK(turned > 0.9 * expected_turn && turned < 1.01 * expected_turn);
    } else {
      CHECK(std::fabs(kept[0] / drag_share - 1.0) < 0.01);
      CHECK(std::fabs(turned / expected_turn - 1.0) < 0.02);
    }
    CHECK(kept[1] < 0.5 * kept[0]);
  }
}

void test_solid_boxes() {
  // Which rigid groups are solid boxes (solids.h): a fixed unrotated block
  // is; a rotated block, two blocks sharing a group and loose spheres are not.
  World world = load_scene_text(R"(
[[material]]
name = "steel"
preset = "steel"
[[block]]
counts = [2, 3, 4]
spacing = 0.01
radius = 0.0055
fixed = true
group = "box"
[[block]]
counts = [2, 2, 2]
spacing = 0.01
radius = 0.0055
center = [0.5, 0.0, 0.0]
rotation = [0.0, 0.0, 30.0]
fixed = true
group = "rotated"
[[block]]
counts = [2, 2, 2]
spacing = 0.01
radius = 0.0055
center = [1.0, 0.0, 0.0]
fixed = true
group = "two"
[[block]]
counts = [2, 2, 2]
spacing = 0.01
radius = 0.0055
center = [1.1, 0.0, 0.0]
fixed = true
group = "two"
[[block]]
counts = [3, 1, 1]
spacing = 0.03
radius = 0.0055
center = [2.0, 0.0, 0.0]
fixed = true
connect = false
group = "loose"
)",
                                "solids.toml");
  std::vector<Solid> solids;
  find_solids(world, solids);
  CHECK(solids.size() == 1);
  if (solids.size() == 1) {
    CHECK(world.group_names[solids[0].group] == "box");
    CHECK_NEAR(solids[0].box.min.x(), -0.0105, 1e-12);
    CHECK_NEAR(solids[0].box.max.z(), 0.0205, 1e-12);
  }
  // A sphere thrown at a wall box (1 m/s) stops at its face, on either
  // integrator: its centre never enters the box, and it comes back at under
  // a third of its speed (the face is damped to half critical: restitution
  // exp(-pi / sqrt(3)) = 0.16 for a lone contact).
  for (const char* integrator : {"implicit", "symplectic"}) {
    World w = load_scene_text(std::string("[world]\nintegrator = \"") + integrator + R"("
[[material]]
name = "clay"
preset = "clay"
[[material]]
name = "steel"
preset = "steel"
[[block]]
material = "steel"
counts = [1, 5, 5]
spacing = 0.01
radius = 0.0055
fixed = true
group = "wall"
[[object]]
material = "clay"
position = [0.05, 0.005, 0.005]
radius = 0.0055
velocity = [-1.0, 0.0, 0.0]
)",
                              "throw.toml");
    Stepper stepper(1);
    double deepest = 0.0;  // how far the sphere reached past the face (x = 5.5 mm), m
    while (w.time < 0.2) {
      CHECK(stepper.step(w) == StepStatus::kOk);
      deepest = std::max(deepest, 0.0055 - (w.objects.position.back().x() - 0.0055));
    }
    const Vec3 back = w.objects.velocity.back();
    std::printf("  a clay sphere thrown at a steel wall at 1 m/s (%s): reached %.2f mm into it at most (radius 5.5 mm), "
                "comes back at %.3f m/s\n",
                integrator, 1e3 * deepest, back.x());
    CHECK(deepest < 0.0055);  // the centre stayed out of the box
    CHECK(back.x() >= 0.0 && back.x() < 0.33);
  }
}

void test_pull_tears_fast_flows_slow() {
  for (double speed : {0.5, 0.005}) {
    World world = load_default_scene();
    world.settings.gravity = Vec3::Zero();
    // The free end's section held and pulled along the bar.
    for (int k = 0; k < 25; ++k) {
      const Index i = static_cast<Index>(k * 17 + 16);
      world.objects.set_fixed(i, true);
      world.objects.velocity[i] = Vec3(speed, 0.0, 0.0);
    }
    std::vector<Manipulator> tools;
    Stepper stepper(2);
    run_for(world, stepper, tools, 0.01 / speed * 1.5);  // 1.5 cm of pull
    std::printf("  pull at %.3f m/s for 1.5 cm: %llu connections broken, %llu rest-length updates by flow\n", speed,
                static_cast<unsigned long long>(stepper.counters().broken),
                static_cast<unsigned long long>(stepper.counters().flowed));
    if (speed > 0.1) {
      CHECK(stepper.counters().broken > 0);
      CHECK(count_components(world) >= 1);
    } else {
      CHECK(stepper.counters().broken == 0);
      CHECK(stepper.counters().flowed > 0);
    }
  }
}

void test_floor_holds() {
  // A piece of clay dropped from 5 cm comes to rest on the floor.
  World world = load_default_scene();
  const Material clay = world.materials[0];
  World drop;
  drop.settings = world.settings;
  drop.materials = {clay};
  BlockDesc d;
  d.counts = {4, 4, 3};
  d.center = Vec3(0.0, 0.0, 0.05);
  add_block(drop, d);
  std::vector<Manipulator> none;
  Stepper stepper(1);
  run_for(drop, stepper, none, 2.0);
  double lowest = 1.0, fastest = 0.0;
  for (Index i = 0; i < drop.objects.size(); ++i) {
    lowest = std::min(lowest, drop.objects.position[i].z());
    fastest = std::max(fastest, drop.objects.velocity[i].norm());
  }
  std::printf("  floor: a dropped piece rests with its lowest centre at %.2f mm (radius 5.5 mm), speed %.2e m/s\n",
              1e3 * lowest, fastest);
  CHECK(lowest > 0.0);  // no object more than a radius below the floor
  CHECK(fastest < 1e-3);

  // A tool driven into the floor stops on it.
  std::vector<Manipulator> tools = find_manipulators(world);
  Stepper s2(1);
  tools[2].set_velocity(world, Vec3(0.0, 0.0, -0.05));  // the block below the bar, 2.5 cm above the floor
  run_for(world, s2, tools, 1.5);
  double bottom = 1.0;
  for (Index i : tools[2].members()) bottom = std::min(bottom, world.objects.position[i].z() - world.objects.radius[i]);
  std::printf("  floor: a tool driven down for 7.5 cm stops with its bottom at %.3f mm\n", 1e3 * bottom);
  CHECK(bottom >= -1e-9);
  CHECK(bottom < 1e-3);
}

// The bar of the default scene in another material, its tip pressed down 2 cm
// and released: how much of the press stays.
double kept_fraction(const char* preset, double* pressed_mm) {
  World world = load_default_scene();
  const Index m = 0;
  const Material steel = world.materials[1];
  Material mat = material_preset(preset);
  world.materials[m] = mat;
  for (Index i = 0; i < kBar; ++i) {
    world.objects.stiffness[i] = mat.stiffness;
    world.objects.bond_damping[i] = mat.bond_damping;
  }
  // The bar's bonds take the preset's values (density too).
  for (Index c = 0; c < world.connections.size(); ++c) {
    if (world.connections.a[c] < kBar && world.connections.b[c] < kBar) {
      world.connections.stiffness[c] = mat.stiffness;
      world.connections.damping[c] = mat.bond_damping;
      world.connections.tolerance[c] = mat.tolerance;
    }
  }
  for (Index i = 0; i < kBar; ++i) {
    world.objects.mass[i] = mat.density * 1e-6;
    if (!world.objects.fixed[i]) world.objects.inv_mass[i] = 1.0 / world.objects.mass[i];
  }
  (void)steel;
  std::vector<Manipulator> tools = find_manipulators(world);
  Stepper stepper(2);
  run_for(world, stepper, tools, 1.0);
  const double rest = section(world, 16).z();
  tools[0].set_velocity(world, Vec3(0.0, 0.0, -0.03));
  run_for(world, stepper, tools, 0.3 + 0.02 / 0.03);  // 9 mm of gap, then 2 cm down
  tools[0].set_velocity(world, Vec3::Zero());
  run_for(world, stepper, tools, 0.3);
  const double pressed = section(world, 16).z();
  tools[0].set_velocity(world, Vec3(0.0, 0.0, 0.1));
  run_for(world, stepper, tools, 0.5);
  tools[0].set_velocity(world, Vec3::Zero());
  run_for(world, stepper, tools, 2.0);
  const double after = section(world, 16).z();
  *pressed_mm = 1e3 * (rest - pressed);
  return (rest - after) / (rest - pressed);
}

void test_presets() {
  double pressed = 0.0;
  const double rubber = kept_fraction("rubber", &pressed);
  std::printf("  rubber: tip pressed %.1f mm, %.2f%% of it kept after release\n", pressed, 100.0 * rubber);
  CHECK(pressed > 15.0);
  CHECK(std::fabs(rubber) <= 0.02);
  const double clay = kept_fraction("clay", &pressed);
  std::printf("  clay: tip pressed %.1f mm, %.1f%% of it kept after release\n", pressed, 100.0 * clay);
  CHECK(clay > 0.5);

  // Steel: a cantilever of the bar's size under its own weight sags invisibly.
  World world;
  world.settings.integrator = Integrator::kImplicitEuler;
  world.settings.gravity = Vec3(0.0, 0.0, -9.81);
  world.settings.solver_tolerance = 1e-8;
  world.settings.solver_iterations = 1000;
  world.materials = {material_preset("steel")};
  BlockDesc d;
  d.counts = {17, 5, 5};
  d.center = Vec3(0.08, 0.0, 0.1);
  d.fixed_faces = kFaceMinX;
  add_block(world, d);
  std::vector<Manipulator> none;
  Stepper stepper(2);
  const double z0 = section(world, 16).z();
  run_for(world, stepper, none, 1.0);
  const double sag = z0 - section(world, 16).z();
  std::printf("  steel: the bar's tip sags %.4f mm under its own weight\n", 1e3 * sag);
  CHECK(sag > 0.0 && sag < 1e-4);  // under a tenth of a millimetre: a pixel at most
}

}  // namespace

int main() {
  RUN_TEST(test_solid_boxes);
  RUN_TEST(test_dent_stays);
  RUN_TEST(test_spin_keeps_going);
  RUN_TEST(test_floor_holds);
  RUN_TEST(test_pull_tears_fast_flows_slow);
  RUN_TEST(test_presets);
  RUN_TEST(test_bend_stays);
  return check_exit_code();
}
