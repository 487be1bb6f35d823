// The implicit step's substeps (docs/model.md, "Step length, substeps and
// tunnelling"): they follow the relative motion of what can meet within the
// step, not how fast things fly. Pieces that fly together, far apart, or
// spin as one body take one substep a step; pieces that fly at each other, a
// tool pushed fast into clay and a piece thrown at the floor still take as
// many as it takes to meet with bounded overlap and never pass through.
#include <sculpt/lattice.h>
#include <sculpt/manipulator.h>
#include <sculpt/stepper.h>
#include <sculpt/world.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "check.h"

using namespace sculpt;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kSpacing = 0.01, kRadius = 0.0055;

World empty_world() {
  World w;
  w.settings.integrator = Integrator::kImplicitEuler;
  Material clay;
  clay.name = "clay";
  clay.stiffness = 5000.0;
  clay.bond_damping = 0.3;
  clay.drag = 0.0;
  clay.friction = 0.3;
  clay.tolerance = kInf;  // nothing breaks, and what touches stays joined (adhesion as tolerance)
  w.materials.push_back(clay);
  return w;
}

BlockRange block(World& w, std::array<int, 3> counts, const Vec3& centre, const Vec3& velocity,
                 const Vec3& rotation = Vec3::Zero()) {
  BlockDesc d;
  d.counts = counts;
  d.spacing = kSpacing;
  d.radius = kRadius;
  d.center = centre;
  d.velocity = velocity;
  d.rotation_deg = rotation;
  d.material = 0;
  return add_block(w, d);
}

// Substeps of the steps taken by `steps` more steps.
double substeps_per_step(World& w, Stepper& s, int steps) {
  const StepCounters before = s.counters();
  for (int k = 0; k < steps; ++k) CHECK(s.step(w) == StepStatus::kOk);
  return static_cast<double>(s.counters().substeps - before.substeps) / static_cast<double>(s.counters().steps - before.steps);
}

// What the rule on absolute speed took: the fastest object's travel a step
// over max_travel of its radius.
int absolute_substeps(const World& w) {
  double rate = 0.0;
  for (Index i = 0; i < w.objects.size(); ++i) rate = std::max(rate, w.objects.velocity[i].norm() / w.objects.radius[i]);
  return std::max(1, static_cast<int>(std::ceil(rate * kImplicitFrameStep / w.settings.max_travel)));
}

bool joined(const World& w, Index i, Index j) {
  for (Index c = 0; c < w.connections.size(); ++c)
    if ((w.connections.a[c] == i && w.connections.b[c] == j) || (w.connections.a[c] == j && w.connections.b[c] == i)) return true;
  return false;
}

// The deepest overlap of a pair, one object of `a` and one of `b`, that is
// not joined, in units of the sum of their radii (0: none).
double deepest_unjoined_overlap(const World& w, BlockRange a, BlockRange b) {
  double deepest = 0.0;
  for (Index i = a.first; i < a.first + a.count; ++i)
    for (Index j = b.first; j < b.first + b.count; ++j) {
      const double sum = w.objects.radius[i] + w.objects.radius[j];
      const double depth = sum - (w.objects.position[i] - w.objects.position[j]).norm();
      if (depth / sum > deepest && !joined(w, i, j)) deepest = depth / sum;
    }
  return deepest;
}

Index contacts_between(const World& w, BlockRange a, BlockRange b) {
  Index n = 0;
  for (Index c = 0; c < w.connections.size(); ++c) {
    const Index i = w.connections.a[c], j = w.connections.b[c];
    const bool ia = i >= a.first && i < a.first + a.count, jb = j >= b.first && j < b.first + b.count;
    const bool ib = i >= b.first && i < b.first + b.count, ja = j >= a.first && j < a.first + a.count;
    n += (ia && jb) || (ib && ja);
  }
  return n;
}

// Two bars side by side, 1.5 radii apart, flying at 3 m/s together: the rule
// on absolute speed took 23 substeps a step; relative motion is nil.
void test_side_by_side() {
  World w = empty_world();
  const Vec3 v(3.0, 0.5, -1.0);
  block(w, {5, 5, 17}, Vec3(0.0, 0.0, 0.0), v);
  block(w, {5, 5, 17}, Vec3(0.05 + 2.0 * kRadius + 1.5 * kRadius - kSpacing, 0.0, 0.0), v);
  Stepper s(2);
  const int before = absolute_substeps(w);
  const double taken = substeps_per_step(w, s, 20);
  std::printf("  side by side at %.2f m/s: %.2f substeps a step (by absolute speed: %d)\n", v.norm(), taken, before);
  CHECK(before >= 10);
  CHECK(taken == 1.0);
}

// Two slabs two layers thick flying at each other at 1 m/s each, 20 cm
// apart: their facing layers close 3.3 cm a step, three diameters. The first
// step, when they cannot meet, takes one substep; the step in which their
// facing objects first overlap makes their contacts (the substep in which
// they come within reach is seen by its vicinity phase); no pair is ever left
// overlapping without its connection by more than one substep's allowed
// travel; and the facing layers stop at contact, never through each other.
void test_head_on() {
  World w = empty_world();
  const double speed = 1.0;
  const BlockRange a = block(w, {2, 6, 6}, Vec3(-0.1, 0.0, 0.0), Vec3(speed, 0.0, 0.0));
  const BlockRange b = block(w, {2, 6, 6}, Vec3(0.1, 0.0, 0.0), Vec3(-speed, 0.0, 0.0));
  // Free flight: the facing layers (x = -0.095 and 0.095) overlap once
  // closer than two radii.
  const int overlap_step = static_cast<int>(std::floor((0.19 - 2.0 * kRadius) / (2.0 * speed) / kImplicitFrameStep));
  Stepper s(2);
  double deepest = 0.0, most_substeps = 0.0, far_substeps = 0.0, closest = kInf;
  int first_contact = -1;
  for (int k = 0; k < 30; ++k) {
    const double sub = substeps_per_step(w, s, 1);
    if (k == 0) far_substeps = sub;
    most_substeps = std::max(most_substeps, sub);
    deepest = std::max(deepest, deepest_unjoined_overlap(w, a, b));
    if (first_contact < 0 && contacts_between(w, a, b) > 0) first_contact = k;
    double a_front = -kInf, b_front = kInf;
    for (Index i = a.first; i < a.first + a.count; ++i) a_front = std::max(a_front, w.objects.position[i].x());
    for (Index i = b.first; i < b.first + b.count; ++i) b_front = std::min(b_front, w.objects.position[i].x());
    closest = std::min(closest, b_front - a_front);
  }
  std::printf("  head on at %.1f m/s relative: %.0f substep(s) in the first step, up to %.0f; contact in step %d (free flight "
              "overlaps in step %d); deepest unjoined overlap at a step's end %.3f of the radii; facing layers at least "
              "%.4f m apart (2 radii %.4f)\n",
              2.0 * speed, far_substeps, most_substeps, first_contact, overlap_step, deepest, closest, 2.0 * kRadius);
  CHECK(far_substeps == 1.0);
  CHECK(most_substeps >= 8.0);  // 2 m/s over 0.4 of two radii: 8 a step where they meet
  CHECK(first_contact == overlap_step);
  CHECK(deepest <= w.settings.max_travel + 1e-9);
  CHECK(closest > kRadius);  // stopped at contact: neither layer went into or through the other
}

// Angular momentum about the centre of mass of objects r, about the x axis.
double spin_momentum(const World& w, BlockRange r) {
  Vec3 centre = Vec3::Zero(), velocity = Vec3::Zero();
  for (Index i = r.first; i < r.first + r.count; ++i) {
    centre += w.objects.position[i];
    velocity += w.objects.velocity[i];
  }
  centre /= static_cast<double>(r.count);
  velocity /= static_cast<double>(r.count);
  double l = 0.0;
  for (Index i = r.first; i < r.first + r.count; ++i)
    l += w.objects.mass[i] * (w.objects.position[i] - centre).cross(w.objects.velocity[i] - velocity).x();
  return l;
}

// A free bar 16 cm long spinning at 30 rad/s about its middle while it
// drifts: its tips move at 2.4 m/s, 19 substeps a step by absolute speed.
// It turns as one body, so only the turn per substep (0.1 rad, for the
// spin to survive the implicit step) sets its substeps: 5. After 1 s it
// still spins (no drag) and is whole.
void test_spinning_bar() {
  World w = empty_world();
  const BlockRange r = block(w, {3, 3, 17}, Vec3::Zero(), Vec3::Zero());
  const Vec3 spin(30.0, 0.0, 0.0);
  for (Index i = r.first; i < r.first + r.count; ++i) w.objects.velocity[i] = spin.cross(w.objects.position[i]) + Vec3(0.3, 0.0, 0.0);
  Stepper s(2);
  const int before = absolute_substeps(w);
  const double l0 = spin_momentum(w, r);
  const double taken = substeps_per_step(w, s, 60);
  const double kept = spin_momentum(w, r) / l0;
  const Vec3 axis = w.objects.position[r.first + r.count - 1] - w.objects.position[r.first];
  std::printf("  spinning bar, tips at %.2f m/s: %.2f substeps a step (by absolute speed: %d); %.1f%% of its spin kept "
              "after 1 s; %llu connections broken\n",
              spin.norm() * 0.08, taken, before, 100.0 * kept, static_cast<unsigned long long>(s.counters().broken));
  CHECK(before >= 18);
  CHECK(taken <= 6.0);
  CHECK(kept > 0.9);
  CHECK(s.counters().broken == 0);
  CHECK(axis.norm() > 0.15);  // still a bar 16 spacings long
}

// A tool (a manipulator, a plate one object thick) pushed at 6 m/s into a
// free slab two layers thick: 10 cm a step, three times tool and slab
// together. The slab is pushed ahead of the tool; none of its objects is left
// behind the tool's face. Once as an upright plate (a solid box, whose
// contact also looks ahead along the step), once turned 30 degrees about x
// (not a box: only its spheres' contacts stop the slab, so only the
// substeps keep the slab from slipping through).
void fast_tool(bool turned) {
  World w = empty_world();
  const BlockRange slab = block(w, {2, 8, 8}, Vec3(0.0, 0.0, 0.0), Vec3::Zero());
  BlockDesc d;
  d.counts = {1, 4, 4};
  d.spacing = kSpacing;
  d.radius = kRadius;
  d.center = Vec3(-0.08, 0.0, 0.0);
  d.rotation_deg = Vec3(turned ? 30.0 : 0.0, 0.0, 0.0);
  d.material = 0;
  d.group = w.group_index("manipulator-1");
  const BlockRange tool_range = add_block(w, d);
  Manipulator tool(w, d.group);
  tool.set_velocity(w, Vec3(6.0, 0.0, 0.0));
  Stepper s(2);
  const double taken = substeps_per_step(w, s, 6);
  double tool_front = -kInf;
  for (Index i = tool_range.first; i < tool_range.first + tool_range.count; ++i) tool_front = std::max(tool_front, w.objects.position[i].x());
  double slab_back = kInf;
  for (Index i = slab.first; i < slab.first + slab.count; ++i) slab_back = std::min(slab_back, w.objects.position[i].x());
  std::printf("  %s tool at 6 m/s into a slab: %.2f substeps a step; tool front %.4f m, slab's rearmost object %.4f m\n",
              turned ? "turned" : "upright", taken, tool_front, slab_back);
  CHECK(tool_front > 0.4);        // the tool went well past where the slab was
  CHECK(slab_back > tool_front);  // and pushed all of it ahead
}

void test_fast_tool() {
  fast_tool(false);
  fast_tool(true);
}

// A block thrown at the floor at 4 m/s under gravity (6.7 cm a step, six
// layers of objects): it lands and comes to rest on the floor, not in it.
void test_fall_onto_floor() {
  World w = empty_world();
  w.settings.gravity = Vec3(0.0, 0.0, -9.81);
  w.settings.floor.enabled = true;
  w.settings.floor.height = 0.0;
  const BlockRange r = block(w, {5, 5, 5}, Vec3(0.0, 0.0, 0.1), Vec3(0.0, 0.0, -4.0));
  Stepper s(2);
  double lowest = kInf;
  for (int k = 0; k < 90; ++k) {
    CHECK(s.step(w) == StepStatus::kOk);
    for (Index i = r.first; i < r.first + r.count; ++i) lowest = std::min(lowest, w.objects.position[i].z());
  }
  double mean_z = 0.0;
  for (Index i = r.first; i < r.first + r.count; ++i) mean_z += w.objects.position[i].z();
  mean_z /= static_cast<double>(r.count);
  std::printf("  thrown at the floor at 4 m/s: lowest centre %.4f m (radius %.4f), mean height after 1.5 s %.4f m, %.2f substeps a step\n",
              lowest, kRadius, mean_z,
              static_cast<double>(s.counters().substeps) / static_cast<double>(s.counters().steps));
  CHECK(lowest > 0.5 * kRadius);      // no object sank half its radius into the floor
  CHECK(mean_z > 0.015 && mean_z < 0.03);  // resting on it: the block's middle ~2 spacings up
}

}  // namespace

int main() {
  RUN_TEST(test_side_by_side);
  RUN_TEST(test_head_on);
  RUN_TEST(test_spinning_bar);
  RUN_TEST(test_fast_tool);
  RUN_TEST(test_fall_onto_floor);
  return check_exit_code();
}
