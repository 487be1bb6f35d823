// The implicit integrator against closed-form answers and against the
// explicit integrators on the same scene; friction that comes to rest; the
// explicit integrators' safety (contacts that stiffen an object, runaway
// energy).
//
// Backward Euler on x'' = -w^2 x maps (x, v) by the inverse of
// [[1, -h], [w^2 h, 1]]: its eigenvalues are 1 / (1 -+ i w h), of modulus
// 1 / sqrt(1 + w^2 h^2) < 1 for every h (stable, amplitude shrinking) and
// phase atan(w h), so the discrete period is 2 pi h / atan(w h), longer than
// 2 pi / w by (w h)^2 / 3 relatively for small w h.
#include <sculpt/lattice.h>
#include <sculpt/stepper.h>
#include <sculpt/world.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "check.h"
#include "test_materials.h"

using namespace sculpt;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = 3.14159265358979323846;

Material elastic_material(double k = 1000.0) { return lossless_material(k, "elastic"); }

// Two free objects on the x axis joined by one connection, stretched, at rest.
World pair_world(double m1, double m2, double k, double l, double stretch) {
  World w;
  w.settings.integrator = Integrator::kImplicitEuler;
  w.settings.solver_tolerance = 1e-12;
  w.settings.solver_iterations = 100;
  w.materials.push_back(elastic_material(k));
  const Material& mat = w.materials[0];
  w.objects.add(Vec3(0.0, 0.0, 0.0), Vec3::Zero(), m1, 0.01, mat, 0, false, kNoGroup);
  w.objects.add(Vec3(l + stretch, 0.0, 0.0), Vec3::Zero(), m2, 0.01, mat, 0, false, kNoGroup);
  w.connections.add(0, 1, l, k, 0.0, 0.0, kInf, ConnectionKind::kExplicit);
  return w;
}

double pair_length(const World& w) { return (w.objects.position[0] - w.objects.position[1]).norm(); }
double total_energy(const World& w) { return kinetic_energy(w) + elastic_energy(w); }

// A step far below the period: the frequency within 2% of the analytic one
// (and close to backward Euler's discrete one).
void test_period() {
  const double m1 = 1.0, m2 = 3.0, k = 100.0, l = 1.0;
  const double w = std::sqrt(k / (m1 * m2 / (m1 + m2)));
  const double period = 2.0 * kPi / w;
  const double h = period / 100.0;
  World world = pair_world(m1, m2, k, l, 0.1);
  world.settings.dt = h;
  Stepper stepper(1);
  std::vector<double> crossings;
  double x_prev = pair_length(world) - l;
  for (long n = 1; n <= 800; ++n) {
    CHECK(stepper.step(world) == StepStatus::kOk);
    const double x = pair_length(world) - l;
    if (x_prev < 0.0 && x >= 0.0) crossings.push_back((n - 1) * h + h * (-x_prev) / (x - x_prev));
    x_prev = x;
  }
  CHECK(crossings.size() >= 6);
  if (crossings.size() < 2) return;
  const double measured = (crossings.back() - crossings.front()) / static_cast<double>(crossings.size() - 1);
  const double discrete = 2.0 * kPi * h / std::atan(w * h);
  std::printf("  period at w h = %.4f: measured %.6f s, 2 pi / w %.6f s (rel %.2e), backward Euler's %.6f s (rel %.2e)\n",
              w * h, measured, period, measured / period - 1.0, discrete, measured / discrete - 1.0);
  CHECK_NEAR(measured / period, 1.0, 0.02);
  CHECK_NEAR(measured / discrete, 1.0, 1e-3);
}

// A step 10 and 1000 times the explicit limit 2 / w: stable, and the
// amplitude (the energy) never grows.
void test_large_step() {
  const double m1 = 1.0, m2 = 3.0, k = 100.0, l = 1.0;
  const double w = std::sqrt(k / (m1 * m2 / (m1 + m2)));
  for (double factor : {10.0, 1000.0}) {
    World world = pair_world(m1, m2, k, l, 0.1);
    world.settings.dt = factor * 2.0 / w;
    Stepper stepper(1);
    double e_prev = total_energy(world);
    const double e0 = e_prev;
    bool grew = false;
    for (int n = 0; n < 2000; ++n) {
      CHECK(stepper.step(world) == StepStatus::kOk);
      const double e = total_energy(world);
      if (e > e_prev + 1e-14 * e0) grew = true;  // beyond the rounding of the energy's sum
      e_prev = e;
    }
    std::printf("  dt = %g x the explicit limit: energy %.3e -> %.3e J, grew: %s\n", factor, e0, e_prev,
                grew ? "yes" : "no");
    CHECK(!grew);
    CHECK(std::isfinite(e_prev) && e_prev < e0);
  }
}

// An undamped lattice with no fracture, shaken: the total energy never increases.
void test_lattice_energy() {
  World world;
  world.settings.integrator = Integrator::kImplicitEuler;
  world.materials.push_back(elastic_material(1000.0));
  BlockDesc d;
  d.counts = {4, 4, 4};
  d.spacing = 0.01;
  d.radius = 0.0055;
  d.material = 0;
  const BlockRange b = add_block(world, d);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-0.05, 0.05);
  Vec3 mean = Vec3::Zero();
  for (Index i = b.first; i < b.first + b.count; ++i) {
    world.objects.velocity[i] = Vec3(u(rng), u(rng), u(rng));
    mean += world.objects.velocity[i] / static_cast<double>(b.count);
  }
  for (Index i = b.first; i < b.first + b.count; ++i) world.objects.velocity[i] -= mean;
  Stepper stepper(2);
  double e_prev = total_energy(world);
  const double e0 = e_prev;
  int increases = 0;
  double worst = 0.0;
  for (int n = 0; n < 10000; ++n) {
    CHECK(stepper.step(world) == StepStatus::kOk);
    const double e = total_energy(world);
    // Rounding of the energy's own sum is about 1e-16 of e0.
    if (e > e_prev + 1e-13 * e0) {
      ++increases;
      worst = std::max(worst, (e - e_prev) / e0);
    }
    e_prev = e;
  }
  const StepCounters& c = stepper.counters();
  std::printf("  lattice: energy %.4e -> %.4e J over 10000 steps of %.4g s; increases %d (worst %.2e of E0); CG %.1f iterations a step; broken %llu\n",
              e0, e_prev, stepper.last_time_step(), increases, worst,
              static_cast<double>(c.cg_iterations) / static_cast<double>(c.substeps),
              static_cast<unsigned long long>(c.broken));
  CHECK(increases == 0);
  CHECK(c.broken == 0);
}

// The default scene's bar (5 x 5 x 17 objects of 1 cm, fixed at its -x face)
// under gravity, its clay elastic and frictionless: the implicit integrator's
// static tip sag equals the explicit integrators' to 1%.
World cantilever(Integrator integrator) {
  World world;
  world.settings.integrator = integrator;
  world.settings.gravity = Vec3(0.0, 0.0, -9.81);
  world.settings.dt_safety = 0.9;
  world.settings.solver_tolerance = 1e-8;
  world.settings.solver_iterations = 2000;
  Material clay = material_preset("clay");
  clay.friction = 0.0;
  clay.flow_rate = 0.0;
  clay.tolerance = kInf;
  clay.drag = 0.02;  // settles the explicit runs within a few seconds; no force at rest
  world.materials.push_back(clay);
  BlockDesc d;
  d.counts = {17, 5, 5};
  d.spacing = 0.01;
  d.radius = 0.0055;
  d.center = Vec3(0.08, 0.0, 0.1);
  d.material = 0;
  d.fixed_faces = kFaceMinX;
  add_block(world, d);
  return world;
}

double tip_z(const World& world) {
  // The 25 objects of the free end (largest x at the start: the last 25 of x order).
  double z = 0.0;
  int count = 0;
  for (Index i = 0; i < world.objects.size(); ++i) {
    if (i % 17 == 16) {
      z += world.objects.position[i].z();
      ++count;
    }
  }
  return z / count;
}

void test_static_sag() {
  double sag[3] = {0, 0, 0};
  const Integrator kinds[3] = {Integrator::kImplicitEuler, Integrator::kSymplecticEuler,
                               Integrator::kForwardEuler};
  for (int k = 0; k < 3; ++k) {
    World world = cantilever(kinds[k]);
    // Forward Euler needs h < b / k on the lattice's damped modes (docs/model.md):
    // half of that, where the auto step (made for symplectic Euler) is just above it.
    if (kinds[k] == Integrator::kForwardEuler) {
      world.settings.dt = 0.5 * world.materials[0].bond_damping / world.materials[0].stiffness;
    }
    const double z0 = tip_z(world);
    Stepper stepper(2);
    const double duration = 2.5;  // the explicit runs at rest (below 1e-5 m/s) by then
    while (world.time < duration) CHECK(stepper.step(world) == StepStatus::kOk);
    sag[k] = tip_z(world) - z0;
    double vmax = 0.0;
    for (const Vec3& v : world.objects.velocity) vmax = std::max(vmax, v.norm());
    std::printf("  static sag (%s): %.5f mm after %.1f s (step %.3g s, %llu steps), max speed %.2e m/s\n",
                k == 0 ? "implicit" : k == 1 ? "symplectic" : "forward Euler", 1e3 * sag[k], world.time,
                stepper.last_time_step(), static_cast<unsigned long long>(stepper.counters().steps), vmax);
    CHECK(vmax < 1e-4);
  }
  CHECK(sag[0] < -1e-3);  // it does sag, by millimetres
  CHECK_NEAR(sag[0] / sag[1], 1.0, 0.01);
  CHECK_NEAR(sag[0] / sag[2], 1.0, 0.01);
}

// A block sliding on a frictional surface comes to rest: below 1e-6 m/s and
// stays there, with every integrator, on the floor plane and on a plate of
// fixed spheres (contact connections with friction).
double max_speed(const World& world, Index first, Index count) {
  double v = 0.0;
  for (Index i = first; i < first + count; ++i) v = std::max(v, world.objects.velocity[i].norm());
  return v;
}

void test_friction_rest() {
  for (int surface = 0; surface < 2; ++surface) {
    for (Integrator integrator : {Integrator::kImplicitEuler, Integrator::kSymplecticEuler}) {
      World world;
      world.settings.integrator = integrator;
      world.settings.gravity = Vec3(0.0, 0.0, -9.81);
      world.settings.dt_safety = 0.9;
      Material clay = material_preset("clay");
      clay.flow_rate = 0.0;
      clay.friction = 0.5;
      world.materials.push_back(clay);
      world.materials.push_back(material_preset("steel"));
      double base = 0.0;
      if (surface == 0) {
        world.settings.floor.enabled = true;
        world.settings.floor.friction = 0.5;
      } else {
        BlockDesc plate;
        plate.counts = {12, 8, 1};
        plate.spacing = 0.01;
        plate.radius = 0.0055;
        plate.center = Vec3(0.03, 0.0, -0.0055);
        plate.material = 1;
        plate.fixed = true;
        plate.connect = false;
        add_block(world, plate);
        base = 0.0055 - 0.0055;  // top of the plate's spheres at z = 0
      }
      BlockDesc d;
      d.counts = {3, 3, 2};
      d.spacing = 0.01;
      d.radius = 0.0055;
      d.center = Vec3(0.0, 0.0, base + 0.0055 + 0.005 - 0.0002);
      d.material = 0;
      const BlockRange b = add_block(world, d);
      for (Index i = b.first; i < b.first + b.count; ++i) world.objects.velocity[i].x() = 0.05;
      Stepper stepper(1);
      while (world.time < 1.5) CHECK(stepper.step(world) == StepStatus::kOk);
      const double at_rest = max_speed(world, b.first, b.count);
      double later = 0.0;
      while (world.time < 2.5) {
        CHECK(stepper.step(world) == StepStatus::kOk);
        later = std::max(later, max_speed(world, b.first, b.count));
      }
      std::printf("  friction rest (%s, %s): max speed %.2e m/s at 1.5 s, at most %.2e m/s over the next second\n",
                  surface == 0 ? "floor" : "sphere plate",
                  integrator == Integrator::kImplicitEuler ? "implicit" : "symplectic", at_rest, later);
      CHECK(at_rest < 1e-6);
      CHECK(later < 1e-6);
    }
  }
}

// A light sphere pinched between two stiff fixed ones: its two contacts make
// it twice as stiff as the one contact the first auto step charged it; the
// step must be lowered when they form (it diverged at dt_safety 0.72 before).
void test_pinched_sphere() {
  World world;
  world.settings.integrator = Integrator::kSymplecticEuler;
  world.settings.dt_safety = 0.9;
  Material steel = elastic_material(20000.0);
  steel.tolerance = 0.0;
  world.materials.push_back(steel);
  const double r = 0.005;
  world.objects.add(Vec3(-2 * r + 2e-4, 0, 0), Vec3::Zero(), 1.0, r, steel, 0, true, kNoGroup);
  world.objects.add(Vec3(0, 0, 0), Vec3(1e-3, 0, 0), 1e-4, r, steel, 0, false, kNoGroup);
  world.objects.add(Vec3(2 * r - 2e-4, 0, 0), Vec3::Zero(), 1.0, r, steel, 0, true, kNoGroup);
  Stepper stepper(1);
  const double first = stepper.time_step(world);
  bool ok = true;
  double worst = 0.0;
  for (int n = 0; n < 20000 && ok; ++n) {
    ok = stepper.step(world) == StepStatus::kOk;
    worst = std::max(worst, std::fabs(world.objects.position[1].x()));
  }
  std::printf("  pinched sphere: auto step %.4g s, lowered to %.4g s by its two contacts; largest |x| %.2e m\n",
              first, stepper.last_time_step(), worst);
  CHECK(ok);
  CHECK(worst < r);
  CHECK(stepper.last_time_step() < first);
}

// A fixed explicit step at 100x the bound blows up in a few steps: the stepper
// reports it as soon as the energy runs away, while every value is still finite.
void test_runaway_reported() {
  World world = cantilever(Integrator::kSymplecticEuler);
  world.settings.dt = 100.0 * explicit_stability_limit(world);
  Stepper stepper(1);
  int failed_at = -1;
  for (int n = 1; n <= 30 && failed_at < 0; ++n) {
    if (stepper.step(world) != StepStatus::kOk) failed_at = n;
  }
  double largest = 0.0;
  for (const Vec3& p : world.objects.position) largest = std::max(largest, p.norm());
  std::printf("  runaway at 100x the bound: reported at step %d (%s); largest |p| %.3g m\n", failed_at,
              stepper.diverged_reason().c_str(), largest);
  CHECK(failed_at > 0 && failed_at <= 4);
  CHECK(largest < 10.0);  // reported while the bar is still in view, not at 1e28 m
  CHECK(std::isfinite(largest));
}

}  // namespace

int main() {
  RUN_TEST(test_period);
  RUN_TEST(test_large_step);
  RUN_TEST(test_lattice_energy);
  RUN_TEST(test_static_sag);
  RUN_TEST(test_friction_rest);
  RUN_TEST(test_pinched_sphere);
  RUN_TEST(test_runaway_reported);
  return check_exit_code();
}
