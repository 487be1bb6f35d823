// The benchmark suite of the paper's timing experiment (bench_suite.h).
#include "bench_suite.h"

#include <sculpt/lattice.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <numbers>

namespace sculpt {

namespace {

constexpr double kPi = std::numbers::pi;

// Uniform doubles from the standard-fixed 64-bit Mersenne twister (the
// standard's distributions are implementation-defined; this is not).
class Random {
 public:
  explicit Random(std::uint64_t seed) : m_engine(seed) {}
  double uniform() { return static_cast<double>(m_engine() >> 11) * 0x1.0p-53; }  // [0, 1)
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  Vec3 unit_vector() {  // uniform on the sphere
    const double z = uniform(-1.0, 1.0);
    const double phi = 2.0 * kPi * uniform();
    const double s = std::sqrt(std::max(0.0, 1.0 - z * z));
    return Vec3(s * std::cos(phi), s * std::sin(phi), z);
  }
  // Uniformly distributed rotation (Shoemake's quaternion method).
  Eigen::Matrix3d rotation() {
    const double u1 = uniform(), u2 = uniform(), u3 = uniform();
    const double a = std::sqrt(1.0 - u1), b = std::sqrt(u1);
    const double w = a * std::sin(2 * kPi * u2), x = a * std::cos(2 * kPi * u2);
    const double y = b * std::sin(2 * kPi * u3), z = b * std::cos(2 * kPi * u3);
    Eigen::Matrix3d r;
    r << 1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
        2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
        2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y);
    return r;
  }

 private:
  std::mt19937_64 m_engine;
};

void check_params(const BenchSuiteParams& p) {
  const auto fail = [](const std::string& what) { throw std::invalid_argument("bench suite: " + what); };
  if (p.aggregates < 1) fail("aggregates must be >= 1, got " + std::to_string(p.aggregates));
  for (int c : p.counts) {
    if (c < 1) fail("counts must be >= 1");
  }
  if (!(p.spacing > 0.0) || !(p.radius > 0.0)) fail("spacing and radius must be > 0");
  if (!(p.volume_fraction > 0.0 && p.volume_fraction <= 0.35)) fail("volume_fraction must be in (0, 0.35]");
  if (!(p.speed >= 0.0) || !(p.spin >= 0.0)) fail("speed and spin must be >= 0");
  if (!(p.aim >= 0.0 && p.aim <= 1.0)) fail("aim must be in [0, 1]");
  if (p.max_attempts < 1) fail("max_attempts must be >= 1");
  if (!(p.time_scale > 0.0) || !std::isfinite(p.time_scale)) fail("time_scale must be a finite number > 0");
}

}  // namespace

Material bench_clay() {
  // The suite was measured (docs/benchmarks.md) with this clay at half the
  // default scene's density.
  // Elastic, as the paper's material (the default clay now flows plastically).
  Material clay = default_clay();
  clay.density = 1000.0;
  clay.flow_rate = 0.0;
  clay.yield_strain = 0.0;
  return clay;
}

bool oriented_boxes_overlap(const Vec3& center_a, const Eigen::Matrix3d& rot_a, const Vec3& half_a,
                            const Vec3& center_b, const Eigen::Matrix3d& rot_b, const Vec3& half_b) {
  const Vec3 t = center_b - center_a;
  const auto separated = [&](const Vec3& axis) {
    double pa = 0.0, pb = 0.0;
    for (int i = 0; i < 3; ++i) {
      pa += half_a[i] * std::fabs(rot_a.col(i).dot(axis));
      pb += half_b[i] * std::fabs(rot_b.col(i).dot(axis));
    }
    return std::fabs(t.dot(axis)) > pa + pb;
  };
  for (int i = 0; i < 3; ++i) {
    if (separated(rot_a.col(i)) || separated(rot_b.col(i))) return false;
  }
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      const Vec3 axis = rot_a.col(i).cross(rot_b.col(j));
      if (axis.squaredNorm() > 1e-12 && separated(axis)) return false;
    }
  }
  return true;
}

BenchSuite build_bench_suite(const BenchSuiteParams& params) {
  check_params(params);
  BenchSuite suite;
  Random rng(params.seed);
  const int k = params.aggregates;
  const Vec3 half(0.5 * (params.counts[0] - 1) * params.spacing + params.radius,
                  0.5 * (params.counts[1] - 1) * params.spacing + params.radius,
                  0.5 * (params.counts[2] - 1) * params.spacing + params.radius);
  const double box_volume = 8.0 * half.x() * half.y() * half.z();
  const double side = std::cbrt(k * box_volume / params.volume_fraction);
  const double bound = half.norm();  // radius of a box's bounding sphere
  suite.half_extent = half;
  suite.cube_side = side;

  // Random sequential addition: O(K^2) box tests behind a bounding-sphere
  // test, which is nothing beside one step of K bars.
  suite.bars.reserve(static_cast<std::size_t>(k));
  for (int b = 0; b < k; ++b) {
    bool placed = false;
    for (int attempt = 0; attempt < params.max_attempts && !placed; ++attempt) {
      BenchBar bar;
      bar.center = Vec3(rng.uniform(0.0, side), rng.uniform(0.0, side), rng.uniform(0.0, side));
      bar.rotation = rng.rotation();
      placed = true;
      for (const BenchBar& other : suite.bars) {
        if ((bar.center - other.center).squaredNorm() >= 4.0 * bound * bound) continue;
        if (oriented_boxes_overlap(bar.center, bar.rotation, half, other.center, other.rotation, half)) {
          placed = false;
          break;
        }
      }
      if (placed) suite.bars.push_back(bar);
    }
    if (!placed) {
      throw std::runtime_error("bench suite: could not place bar " + std::to_string(b + 1) + " of " +
                               std::to_string(k) + " in " + std::to_string(params.max_attempts) +
                               " attempts; lower the volume fraction");
    }
  }

  // Velocities: a direction between "random" and "at the nearest bar" (so
  // that neighbours meet within the few hundred steps that are timed), a
  // speed drawn per bar, and a spin about a random axis.
  const double tip = std::max({half.x(), half.y(), half.z()}) - params.radius;
  for (int b = 0; b < k; ++b) {
    BenchBar& bar = suite.bars[static_cast<std::size_t>(b)];
    Vec3 toward = Vec3::Zero();
    double nearest = std::numeric_limits<double>::infinity();
    for (int o = 0; o < k; ++o) {
      const double d2 = (suite.bars[static_cast<std::size_t>(o)].center - bar.center).squaredNorm();
      if (o != b && d2 < nearest) {
        nearest = d2;
        toward = (suite.bars[static_cast<std::size_t>(o)].center - bar.center).normalized();
      }
    }
    Vec3 direction = params.aim * toward + (1.0 - params.aim) * rng.unit_vector();
    if (direction.squaredNorm() < 1e-12) direction = rng.unit_vector();
    const double speed = params.speed * rng.uniform(0.5, 1.5) / params.time_scale;
    bar.velocity = speed * direction.normalized();
    bar.angular_velocity = (tip > 0.0 ? params.spin * speed / tip : 0.0) * rng.unit_vector();
  }

  // The world: clay, no gravity, the automatic (stable) time step.
  World& world = suite.world;
  world.settings.gravity = Vec3::Zero();
  world.settings.dt = 0.0;
  world.settings.duration = 0.0;
  Material clay = bench_clay();
  const double s = params.time_scale;
  clay.stiffness /= s * s;
  clay.tolerance /= s * s;
  clay.bond_damping /= s;
  clay.drag /= s;
  world.materials.push_back(clay);
  world.settings.slip_velocity /= s;
  const std::size_t per_bar = static_cast<std::size_t>(params.counts[0]) * params.counts[1] * params.counts[2];
  world.objects.reserve(per_bar * static_cast<std::size_t>(k));
  world.connections.reserve(13 * per_bar * static_cast<std::size_t>(k));
  BlockDesc desc;
  desc.counts = params.counts;
  desc.spacing = params.spacing;
  desc.radius = params.radius;
  desc.material = 0;
  for (BenchBar& bar : suite.bars) {
    // Built at the origin, then moved with the exact rotation the box test used.
    const BlockRange range = add_block(world, desc);
    bar.first_object = range.first;
    for (Index i = range.first; i < range.first + range.count; ++i) {
      const Vec3 local = world.objects.position[i];
      const Vec3 arm = bar.rotation * local;
      world.objects.position[i] = bar.center + arm;
      world.objects.velocity[i] = bar.velocity + bar.angular_velocity.cross(arm);
    }
  }
  return suite;
}

}  // namespace sculpt
