// Dynamics of the stepper against closed-form answers: the period of a
// two-body spring, energy behaviour of both integrators, damping and drag,
// free fall, momentum through a collision, Coulomb friction on a floor, and
// the automatic time step.
//
// Notation: w = sqrt(k / mu) with the reduced mass mu = m1 m2 / (m1 + m2);
// h = dt. For the relative coordinate x = L - l of two free objects joined by
// one connection on a line, mu x'' = -k x - b x' exactly (the connection force
// is linear in x as long as the objects do not pass through each other).
#include <sculpt/lattice.h>
#include <sculpt/stepper.h>
#include <sculpt/world.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>
#include <numbers>

#include "check.h"
#include "test_materials.h"

using namespace sculpt;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = std::numbers::pi;

Material plain_material(double k = 1000.0) { return lossless_material(k, "plain"); }

// Two free objects on the x axis joined by one connection of rest length l,
// started at length l + stretch, at rest (zero total momentum).
World pair_world(double m1, double m2, double k, double l, double b, double stretch) {
  World w;
  w.materials.push_back(plain_material(k));
  const Material& mat = w.materials[0];
  // Small radii: the two spheres never touch, so no contact is ever made.
  w.objects.add(Vec3(0.0, 0.0, 0.0), Vec3::Zero(), m1, 0.01, mat, 0, false, kNoGroup);
  w.objects.add(Vec3(l + stretch, 0.0, 0.0), Vec3::Zero(), m2, 0.01, mat, 0, false, kNoGroup);
  w.connections.add(0, 1, l, k, b, 0.0, kInf, ConnectionKind::kExplicit);
  return w;
}

double pair_length(const World& w) { return (w.objects.position[0] - w.objects.position[1]).norm(); }

double total_energy(const World& w) { return kinetic_energy(w) + elastic_energy(w); }

// ---------------------------------------------------------------------------
// Period of the two-body oscillator.
//
// Symplectic Euler on x'' = -w^2 x maps (x, v) by a matrix of determinant 1
// and trace 2 - w^2 h^2, so its eigenvalues are exp(+-i theta) with
// cos(theta) = 1 - w^2 h^2 / 2: the discrete motion is exactly
// x_n = A cos(n theta + phi), of period T_d = 2 pi h / theta, slightly shorter
// than T = 2 pi / w (T_d / T = 1 - (w h)^2 / 24 + ...).
void test_period() {
  const double m1 = 1.0, m2 = 3.0, k = 100.0, l = 1.0;
  const double mu = m1 * m2 / (m1 + m2);
  const double w = std::sqrt(k / mu);
  const double period = 2.0 * kPi / w;
  for (double wh : {0.01, 0.05, 0.2}) {
    const double dt = wh / w;
    const double theta = std::acos(1.0 - wh * wh / 2.0);
    const double period_discrete = 2.0 * kPi * dt / theta;
    World world = pair_world(m1, m2, k, l, 0.0, 0.1);
    world.settings.dt = dt;
    Stepper stepper(1);
    // Upward zero crossings of x = L - l, linearly interpolated in time.
    std::vector<double> crossings;
    double x_prev = pair_length(world) - l;
    const long steps = static_cast<long>(std::ceil(12.0 * period / dt));
    for (long n = 1; n <= steps; ++n) {
      stepper.step(world);
      const double x = pair_length(world) - l;
      if (x_prev < 0.0 && x >= 0.0) {
        crossings.push_back((n - 1) * dt + dt * (-x_prev) / (x - x_prev));
      }
      x_prev = x;
    }
    CHECK(crossings.size() >= 10);
    if (crossings.size() < 2) continue;
    const double measured =
        (crossings.back() - crossings.front()) / static_cast<double>(crossings.size() - 1);
    std::printf("  period w*dt=%.2f: measured %.9f s, 2pi/w %.9f s (rel %.2e), discrete %.9f s (rel %.2e)\n",
                wh, measured, period, measured / period - 1.0, period_discrete,
                measured / period_discrete - 1.0);
    CHECK_NEAR(measured / period, 1.0, 0.01);
    // Linear interpolation of a sampled cosine at its zero has an error of
    // order theta^3 h per crossing, far below 1e-6 of the period.
    CHECK_NEAR(measured / period_discrete, 1.0, 1e-6);
  }
}

// ---------------------------------------------------------------------------
// Energy of symplectic Euler.
//
// The map v' = v - h w^2 x, x' = x + h v' keeps exactly
//   Q = v^2 + w^2 x^2 - h w^2 x v        (check: expand Q(x', v') - Q(x, v) = 0).
// With E = (v^2 + w^2 x^2) / 2 (energy per unit reduced mass) and
// |w x v| <= E, Q lies in [E (2 - w h), E (2 + w h)]. Started at rest
// (v = 0, Q = 2 E_0):  E_n / E_0 in [2 / (2 + w h), 2 / (2 - w h)], so the
// relative deviation is at most w h / (2 - w h), and the bound is reached
// whenever |w x| = |v|. The invariant is exact, so there is no drift.
void test_symplectic_energy() {
  const double m1 = 1.0, m2 = 3.0, k = 100.0, l = 1.0;
  const double mu = m1 * m2 / (m1 + m2);
  const double w = std::sqrt(k / mu);
  const double wh = 0.05;
  World world = pair_world(m1, m2, k, l, 0.0, 0.1);
  world.settings.dt = wh / w;
  Stepper stepper(1);
  const double e0 = total_energy(world);
  const double bound = wh / (2.0 - wh);
  const long steps = 100000;
  const long window = 5000;  // about 40 periods
  double max_dev = 0.0;
  double early_max = -kInf, early_min = kInf, late_max = -kInf, late_min = kInf;
  for (long n = 1; n <= steps; ++n) {
    stepper.step(world);
    const double r = total_energy(world) / e0;
    max_dev = std::max(max_dev, std::fabs(r - 1.0));
    if (n <= window) {
      early_max = std::max(early_max, r);
      early_min = std::min(early_min, r);
    }
    if (n > steps - window) {
      late_max = std::max(late_max, r);
      late_min = std::min(late_min, r);
    }
  }
  std::printf("  symplectic energy: max |E/E0-1| = %.6e, bound w*dt/(2-w*dt) = %.6e; early [%.9f, %.9f] late [%.9f, %.9f]\n",
              max_dev, bound, early_min, early_max, late_min, late_max);
  CHECK(max_dev <= bound * (1.0 + 1e-9));
  CHECK(max_dev >= 0.9 * bound);  // the oscillation is really O(w dt), not zero
  // No drift: the band of the energy is the same after 1e5 steps.
  CHECK_NEAR(late_max, early_max, 1e-3 * bound);
  CHECK_NEAR(late_min, early_min, 1e-3 * bound);
}

// ---------------------------------------------------------------------------
// Forward Euler: x' = x + h v, v' = v - h w^2 x. Then
//   v'^2 + w^2 x'^2 = v^2 - 2 h w^2 x v + h^2 w^4 x^2 + w^2 x^2 + 2 h w^2 x v + h^2 w^2 v^2
//                   = (v^2 + w^2 x^2) (1 + w^2 h^2),
// the determinant of the map [[1, h], [-w^2 h, 1]]. With zero total momentum
// the whole kinetic energy is that of the relative motion, so
// E_N / E_0 = (1 + w^2 h^2)^N exactly, up to rounding.
void test_forward_euler_growth() {
  const double m1 = 1.0, m2 = 3.0, k = 100.0, l = 1.0;
  const double mu = m1 * m2 / (m1 + m2);
  const double w = std::sqrt(k / mu);
  for (double wh : {0.01, 0.03}) {
    World world = pair_world(m1, m2, k, l, 0.0, 0.1);
    world.settings.dt = wh / w;
    world.settings.integrator = Integrator::kForwardEuler;
    Stepper stepper(1);
    const double e0 = total_energy(world);
    const int steps = 1000;
    for (int n = 0; n < steps; ++n) stepper.step(world);
    const double growth = total_energy(world) / e0;
    const double expected = std::pow(1.0 + wh * wh, steps);
    std::printf("  forward Euler w*dt=%.2f: E_N/E_0 = %.12f, (1+w^2dt^2)^N = %.12f (rel %.2e)\n", wh,
                growth, expected, growth / expected - 1.0);
    CHECK_NEAR(growth / expected, 1.0, 1e-6);
    CHECK(growth > 1.05);  // it really grows
  }
}

// ---------------------------------------------------------------------------
// Damping. mu x'' = -k x - b x' has x = A exp(-gamma t) cos(w_d t + phi) with
// gamma = b / (2 mu), w_d = sqrt(w^2 - gamma^2): successive maxima are T_d =
// 2 pi / w_d apart and their ratio is exp(-gamma T_d).
void test_connection_damping() {
  const double m1 = 1.0, m2 = 3.0, k = 100.0, l = 1.0;
  const double mu = m1 * m2 / (m1 + m2);
  const double w = std::sqrt(k / mu);
  const double b = 0.1 * std::sqrt(k * mu);  // damping ratio gamma / w = 0.05
  const double gamma = b / (2.0 * mu);
  const double wd = std::sqrt(w * w - gamma * gamma);
  const double td = 2.0 * kPi / wd;
  const double expected_ratio = std::exp(-gamma * td);
  const double dt = 0.002 / w;
  World world = pair_world(m1, m2, k, l, b, 0.1);
  world.settings.dt = dt;
  Stepper stepper(1);
  std::vector<double> peaks, peak_times;
  double x2 = pair_length(world) - l, x1 = x2;
  const long steps = static_cast<long>(6.0 * td / dt);
  for (long n = 1; n <= steps; ++n) {
    stepper.step(world);
    const double x = pair_length(world) - l;
    if (n >= 2 && x1 > x2 && x1 >= x && x1 > 0.0) {
      peaks.push_back(x1);
      peak_times.push_back((n - 1) * dt);
    }
    x2 = x1;
    x1 = x;
  }
  CHECK(peaks.size() >= 4);
  for (std::size_t i = 1; i < peaks.size(); ++i) {
    const double ratio = peaks[i] / peaks[i - 1];
    if (i == 1) {
      std::printf("  damping: peak ratio %.6f, exp(-b Td/(2mu)) %.6f (rel %.2e); peak spacing %.6f s, Td %.6f s\n",
                  ratio, expected_ratio, ratio / expected_ratio - 1.0,
                  peak_times[i] - peak_times[i - 1], td);
    }
    CHECK_NEAR(ratio / expected_ratio, 1.0, 0.02);
    CHECK_NEAR((peak_times[i] - peak_times[i - 1]) / td, 1.0, 0.01);
  }
}

// Drag d on one free object: m v' = -d v, so v = v0 exp(-d t / m). The
// symplectic (and forward) Euler step multiplies v by (1 - d h / m) exactly.
void test_drag() {
  World world;
  Material mat = plain_material();
  mat.drag = 0.5;  // N s/m
  world.materials.push_back(mat);
  const double m = 2.0, v0 = 3.0;
  world.objects.add(Vec3(0, 0, 0), Vec3(v0, 0.0, 0.0), m, 0.01, mat, 0, false, kNoGroup);
  const double dt = 1e-3 * m / mat.drag;  // d h / m = 1e-3
  world.settings.dt = dt;
  Stepper stepper(1);
  const int steps = 3000;  // t = 3 m / d, v falls to e^-3
  for (int n = 1; n <= steps; ++n) {
    stepper.step(world);
    if (n % 1000 == 0) {
      const double t = n * dt;
      const double v = world.objects.velocity[0].x();
      CHECK_NEAR(v / (v0 * std::exp(-mat.drag * t / m)), 1.0, 0.01);
      CHECK_NEAR(v / (v0 * std::pow(1.0 - mat.drag * dt / m, n)), 1.0, 1e-12);
      if (n == steps) {
        std::printf("  drag: v(t)/v0 = %.6f, exp(-d t/m) = %.6f (rel %.2e)\n", v / v0,
                    std::exp(-mat.drag * t / m), v / (v0 * std::exp(-mat.drag * t / m)) - 1.0);
      }
    }
  }
  CHECK(world.objects.velocity[0].y() == 0.0 && world.objects.velocity[0].z() == 0.0);
}

// ---------------------------------------------------------------------------
// Free fall. Symplectic Euler: v_{n+1} = v_n - g h, z_{n+1} = z_n + h v_{n+1},
// so v_n = -g h n and z_N = z_0 - g h^2 (1 + 2 + ... + N) = z_0 - g h^2 N (N+1) / 2
// = z_0 - g t^2 / 2 - g h t / 2: the O(h) error of the scheme is g h t / 2.
void test_free_fall() {
  World world;
  world.materials.push_back(plain_material());
  const double g = 9.81, z0 = 10.0, dt = 1e-3;
  world.settings.gravity = Vec3(0.0, 0.0, -g);
  world.settings.dt = dt;
  world.objects.add(Vec3(0.0, 0.0, z0), Vec3::Zero(), 0.3, 0.01, world.materials[0], 0, false,
                    kNoGroup);
  Stepper stepper(1);
  const long steps = 1000;
  for (long n = 1; n <= steps; ++n) {
    stepper.step(world);
    const double z = world.objects.position[0].z();
    const double exact_discrete = z0 - g * dt * dt * static_cast<double>(n * (n + 1)) / 2.0;
    CHECK_NEAR(z, exact_discrete, 1e-12 * z0);
    if (n == steps) {
      const double t = n * dt;
      const double continuous = z0 - g * t * t / 2.0;
      std::printf("  free fall: z_N = %.15f, discrete %.15f, continuous %.15f (diff %.3e, g dt t/2 = %.3e)\n",
                  z, exact_discrete, continuous, continuous - z, g * dt * t / 2.0);
      CHECK_NEAR(continuous - z, g * dt * t / 2.0, 1e-9);
      CHECK_NEAR(world.objects.velocity[0].z(), -g * t, 1e-12 * g * t);
    }
  }
  CHECK(world.objects.position[0].x() == 0.0 && world.objects.position[0].y() == 0.0);
}

// ---------------------------------------------------------------------------
// Momentum through a collision of two lattice blocks. Every connection force
// acts on its two objects with opposite signs and there is no drag, gravity or
// fixed object, so the total momentum can change only by rounding.
void test_momentum_collision() {
  World world;
  Material soft = plain_material(200.0);
  soft.name = "soft";
  soft.bond_damping = 0.005;
  soft.tolerance = 0.0;  // contacts break as soon as they are stretched: they only push
  world.materials.push_back(soft);
  BlockDesc d;
  d.counts = {3, 3, 3};
  d.spacing = 0.01;
  d.radius = 0.0055;
  d.center = Vec3(-0.02, 0.0, 0.0);
  d.velocity = Vec3(0.3, 0.0, 0.0);
  const BlockRange left = add_block(world, d);
  d.center = Vec3(0.02, 0.003, -0.002);  // slightly off-centre: not a 1-D problem
  d.velocity = Vec3(-0.3, 0.0, 0.0);
  const BlockRange right = add_block(world, d);
  // Lattice bonds are unbreakable; only the contacts have tolerance 0.
  for (Index c = 0; c < world.connections.size(); ++c) world.connections.tolerance[c] = kInf;
  world.settings.dt = 2e-4;
  Stepper stepper(1);

  auto block_velocity = [&](const BlockRange& r) {
    Vec3 p = Vec3::Zero();
    double m = 0.0;
    for (Index i = r.first; i < r.first + r.count; ++i) {
      p += world.objects.mass[i] * world.objects.velocity[i];
      m += world.objects.mass[i];
    }
    return Vec3(p / m);
  };
  double scale = 0.0;  // sum of |m v|: the size of the momenta that cancel
  for (Index i = 0; i < world.objects.size(); ++i) {
    scale += world.objects.mass[i] * world.objects.velocity[i].norm();
  }
  const Vec3 p0 = total_momentum(world);
  const double rel_v0 = (block_velocity(right) - block_velocity(left)).x();
  double max_err = 0.0;
  std::uint64_t most_contacts = 0;
  for (int n = 0; n < 2000; ++n) {
    stepper.step(world);
    max_err = std::max(max_err, (total_momentum(world) - p0).norm());
    std::uint64_t contacts = 0;
    for (Index c = 0; c < world.connections.size(); ++c) {
      contacts += world.connections.kind[c] == ConnectionKind::kContact;
    }
    most_contacts = std::max(most_contacts, contacts);
  }
  const double rel_v1 = (block_velocity(right) - block_velocity(left)).x();
  std::uint64_t contacts_left = 0;
  for (Index c = 0; c < world.connections.size(); ++c) {
    contacts_left += world.connections.kind[c] == ConnectionKind::kContact;
  }
  std::printf("  momentum: max |P-P0| = %.3e (scale %.3e, rel %.2e); created %llu, broken %llu, most contacts %llu, left %llu; relative vx %.4f -> %.4f m/s\n",
              max_err, scale, max_err / scale, (unsigned long long)stepper.counters().created,
              (unsigned long long)stepper.counters().broken, (unsigned long long)most_contacts,
              (unsigned long long)contacts_left, rel_v0, rel_v1);
  CHECK(max_err <= 1e-12 * scale);
  CHECK(stepper.counters().created > 0);
  CHECK(most_contacts > 0);
  CHECK(stepper.counters().broken > 0);
  CHECK(contacts_left == 0);
  CHECK(rel_v0 < 0.0);
  CHECK(rel_v1 > 0.0);  // they move apart after the collision
  CHECK(count_components(world) == 2);
}

// ---------------------------------------------------------------------------
// Friction on a floor. A block of weight W sliding on a fixed floor with
// Coulomb coefficient u feels u N = u W against its motion, so it decelerates
// at u g and stops after t = v0 / (u g). Contact normal forces fluctuate on
// the lattice floor, so the stop time is only checked within [0.3, 2] t.
struct SlideResult {
  double stop_time;    // first time the block's speed falls below 1% of v0, or inf
  double final_speed;  // horizontal speed at the end, m/s
};

SlideResult slide(double u, double v0, double duration) {
  World world;
  const double g = 9.81;
  world.settings.gravity = Vec3(0.0, 0.0, -g);
  world.settings.dt = 5e-5;
  // Low damping everywhere; the floor is soft (contact stiffness is the
  // harmonic mean, about 2 k_floor here) so that its bumps are smoothed out.
  Material block = plain_material(2000.0);
  block.name = "block";
  block.bond_damping = 0.002;
  block.friction = u;
  Material floor = plain_material(100.0);
  floor.name = "floor";
  floor.bond_damping = 0.002;
  floor.friction = u;
  floor.tolerance = 0.0;  // contacts with the floor let go when the block lifts off
  world.materials.push_back(block);
  world.materials.push_back(floor);
  // The floor: a fixed, dense, single layer, so that the surface is nearly flat
  // (a sphere of the block between floor spheres dips by about s^2 / (4 R)).
  BlockDesc f;
  f.counts = {40, 20, 1};  // 0.1 m x 0.05 m
  f.spacing = 0.0025;
  f.radius = 0.0015;
  f.center = Vec3(0.03, 0.0, 0.0);
  f.material = 1;
  f.fixed = true;
  f.connect = false;
  add_block(world, f);
  BlockDesc d;
  d.counts = {3, 3, 2};
  d.spacing = 0.01;
  d.radius = 0.0055;
  d.material = 0;
  d.center = Vec3(0.0, 0.0, 0.0015 + 0.0055 - 0.0001 + 0.005);  // bottom layer just touching
  const BlockRange b = add_block(world, d);
  Stepper stepper(1);
  // Settle on the floor first, then push.
  for (int n = 0; n < 8000; ++n) stepper.step(world);
  for (Index i = b.first; i < b.first + b.count; ++i) world.objects.velocity[i].x() += v0;
  SlideResult r{kInf, 0.0};
  const int steps = static_cast<int>(duration / world.settings.dt);
  for (int n = 1; n <= steps; ++n) {
    stepper.step(world);
    Vec3 p = Vec3::Zero();
    double m = 0.0;
    for (Index i = b.first; i < b.first + b.count; ++i) {
      p += world.objects.mass[i] * world.objects.velocity[i];
      m += world.objects.mass[i];
    }
    const Vec3 v = p / m;
    const double speed = std::hypot(v.x(), v.y());
    if (r.stop_time == kInf && speed < 0.01 * v0) r.stop_time = n * world.settings.dt;
    r.final_speed = speed;
  }
  return r;
}

void test_friction() {
  const double g = 9.81, u = 0.5, v0 = 0.2;
  const double t_stop = v0 / (u * g);
  const SlideResult with = slide(u, v0, 2.0 * t_stop);
  const SlideResult without = slide(0.0, v0, 2.0 * t_stop);
  std::printf("  friction: u=%.2f v0=%.2f: stop at %.4f s (Coulomb v0/(u g) = %.4f s, ratio %.2f); u=0: speed %.4f m/s after %.4f s (%.1f%%)\n",
              u, v0, with.stop_time, t_stop, with.stop_time / t_stop, without.final_speed,
              2.0 * t_stop, 100.0 * without.final_speed / v0);
  CHECK(with.stop_time <= 2.0 * t_stop);
  CHECK(with.stop_time >= 0.3 * t_stop);
  CHECK(without.final_speed > 0.9 * v0);
}

// ---------------------------------------------------------------------------
// Automatic time step. Symplectic Euler on a mode of angular frequency w is
// stable for w h < 2; auto_time_step bounds the highest w of the lattice from
// above (Gershgorin), so h_auto = safety * 2 / w_bound <= safety * 2 / w_max.
// Here w_max is computed exactly from the eigenvalues of M^-1/2 K M^-1/2 of
// the block at rest (K: a k n n^T block per bond).
double highest_frequency(const World& world) {
  const Index n = world.objects.size();
  Eigen::MatrixXd K = Eigen::MatrixXd::Zero(3 * n, 3 * n);
  for (Index c = 0; c < world.connections.size(); ++c) {
    const Index a = world.connections.a[c], b = world.connections.b[c];
    const Vec3 dir = (world.objects.position[a] - world.objects.position[b]).normalized();
    const Eigen::Matrix3d blk = world.connections.stiffness[c] * dir * dir.transpose();
    K.block<3, 3>(3 * a, 3 * a) += blk;
    K.block<3, 3>(3 * b, 3 * b) += blk;
    K.block<3, 3>(3 * a, 3 * b) -= blk;
    K.block<3, 3>(3 * b, 3 * a) -= blk;
  }
  for (Index i = 0; i < n; ++i) {
    const double s = 1.0 / std::sqrt(world.objects.mass[i]);
    K.middleRows(3 * i, 3) *= s;
    K.middleCols(3 * i, 3) *= s;
  }
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(K, Eigen::EigenvaluesOnly);
  return std::sqrt(eig.eigenvalues().maxCoeff());
}

World stiff_block_world(unsigned seed) {
  World world;
  Material stiff = plain_material(1e5);
  stiff.name = "stiff";
  stiff.bond_damping = 0.0;
  world.materials.push_back(stiff);
  BlockDesc d;
  d.counts = {5, 5, 5};
  d.spacing = 0.01;
  d.radius = 0.0055;
  add_block(world, d);
  // Shake it: random velocities of 0.1 m/s, zero total momentum not needed.
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-0.1, 0.1);
  for (Vec3& v : world.objects.velocity) v = Vec3(u(rng), u(rng), u(rng));
  return world;
}

bool all_finite(const World& world) {
  for (const Vec3& p : world.objects.position) {
    if (!p.allFinite()) return false;
  }
  for (const Vec3& v : world.objects.velocity) {
    if (!v.allFinite()) return false;
  }
  return true;
}

void test_auto_dt() {
  World world = stiff_block_world(7);
  world.settings.dt = 0.0;
  Stepper stepper(1);
  const double h_auto = auto_time_step(world);
  CHECK(stepper.time_step(world) == h_auto);
  CHECK(effective_time_step(world) == h_auto);
  const double w_max = highest_frequency(world);
  const double h_limit = 2.0 / w_max;  // the true stability limit of the lattice
  std::printf("  auto dt: %.4e s; true limit 2/w_max = %.4e s; auto/limit = %.3f (safety %.2f)\n",
              h_auto, h_limit, h_auto / h_limit, world.settings.dt_safety);
  CHECK(h_auto <= world.settings.dt_safety * h_limit);
  CHECK(h_auto >= 0.2 * world.settings.dt_safety * h_limit);  // not uselessly small

  // Stable: many steps, energy stays within the symplectic band. The worst
  // mode has w h <= safety = 0.5, so E / E0 <= (2 + wh) / (2 - wh) < 1.7.
  const double e0 = total_energy(world);
  double e_max = 0.0;
  bool ok = true;
  for (int n = 0; n < 20000; ++n) {
    ok = ok && stepper.step(world) == StepStatus::kOk;
    e_max = std::max(e_max, total_energy(world));
  }
  std::printf("  auto dt: 20000 steps, max E/E0 = %.4f\n", e_max / e0);
  CHECK(ok);
  CHECK(all_finite(world));
  CHECK(e_max / e0 < 1.7);

  // Unstable: 10x the true limit. What a user sees: step() reports kDiverged
  // within a few hundred steps, and the stored state stays finite.
  World bad = stiff_block_world(7);
  bad.settings.dt = 10.0 * h_limit;
  Stepper bad_stepper(1);
  int diverged_at = -1;
  double e_bad_max = 0.0;
  const double e_bad0 = total_energy(bad);
  for (int n = 0; n < 2000 && diverged_at < 0; ++n) {
    if (bad_stepper.step(bad) == StepStatus::kDiverged) diverged_at = n;
    if (all_finite(bad)) e_bad_max = std::max(e_bad_max, total_energy(bad));
  }
  std::printf("  dt = 10x limit: kDiverged at step %d (object %u), max E/E0 before = %.3e\n",
              diverged_at, bad_stepper.diverged_object(), e_bad_max / e_bad0);
  CHECK(diverged_at >= 0);
  CHECK(bad_stepper.diverged_object() != kNoIndex);
  CHECK(all_finite(bad));
  CHECK(e_bad_max / e_bad0 > 1e6);
}

// Auto dt with damping. For x'' = -w^2 x - c x' symplectic Euler has trace
// 2 - c h - w^2 h^2 and determinant 1 - c h; it is stable iff
// w^2 h^2 + 2 c h < 4, stricter than both w h < 2 and c h < 2. Two free equal
// objects with one bond: w^2 = 2 k / m and c = 2 b / m, which is exactly what
// the Gershgorin bound of auto_time_step gives, so any dt_safety < 1 must
// give a stable run.
void test_auto_dt_damped_pair() {
  const double m = 1e-3, k = 5000.0;
  const double w = std::sqrt(2.0 * k / m);
  const double b = 0.5 * w * m;  // c = 2 b / m = w: heavy damping
  for (double safety : {0.5, 0.6, 0.8, 0.9}) {
    World world = pair_world(m, m, k, 0.02, b, 0.002);
    world.settings.dt = 0.0;
    world.settings.dt_safety = safety;
    Stepper stepper(1);
    const double h = stepper.time_step(world);
    const double c = 2.0 * b / m;
    const double margin = w * w * h * h + 2.0 * c * h;  // < 4 for stability
    bool ok = true;
    for (int n = 0; n < 2000; ++n) ok = ok && stepper.step(world) == StepStatus::kOk;
    const double x = pair_length(world) - 0.02;
    std::printf("  damped pair, dt_safety %.1f: w h = %.3f, c h = %.3f, w^2h^2+2ch = %.3f (stable < 4); |x| after 2000 steps %.3e m\n",
                safety, w * h, c * h, margin, std::fabs(x));
    CHECK(ok);
    CHECK(std::fabs(x) < 1e-6);
  }
}

}  // namespace

int main() {
  RUN_TEST(test_period);
  RUN_TEST(test_symplectic_energy);
  RUN_TEST(test_forward_euler_growth);
  RUN_TEST(test_connection_damping);
  RUN_TEST(test_drag);
  RUN_TEST(test_free_fall);
  RUN_TEST(test_momentum_collision);
  RUN_TEST(test_friction);
  RUN_TEST(test_auto_dt);
  RUN_TEST(test_auto_dt_damped_pair);
  return check_exit_code();
}
