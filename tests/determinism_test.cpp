// Determinism: a scene of blocks that collide, fracture and land on a floor
// gives bit-identical states when run twice, with 1 to 4 threads, with both
// pair-search schedules, and with each vicinity method (the contacts are appended in sorted pair order, so
// the connection order does not depend on how the pairs were found).
#include <sculpt/lattice.h>
#include <sculpt/stepper.h>
#include <sculpt/world.h>

#include <cstdio>
#include <vector>

#include "check.h"

using namespace sculpt;

namespace {

constexpr int kSteps = 2000;
constexpr int kSample = 250;  // hash every kSample steps, to tell where runs part

// Two 4x4x4 blocks meet head-on at 3 m/s, a 3x3x3 block falls on them, all
// above a fixed floor, under gravity. Impact strain ~ v / c with c ~ 30 m/s is
// about 0.1, a bond tension of k s e ~ 2 N, above the 0.5 N tolerance:
// lattice bonds break, fragments fly and land.
World collision_scene() {
  World w;
  w.settings.gravity = Vec3(0.0, 0.0, -9.81);
  w.settings.dt = 5e-5;
  Material brittle;
  brittle.name = "brittle";
  brittle.stiffness = 2000.0;
  brittle.bond_damping = 0.02;
  brittle.friction = 0.3;
  brittle.drag = 0.0005;
  brittle.tolerance = 0.5;
  Material floor;
  floor.name = "floor";
  floor.stiffness = 2000.0;
  floor.bond_damping = 0.05;
  floor.friction = 0.3;
  floor.tolerance = 0.0;
  w.materials = {brittle, floor};

  BlockDesc f;
  f.counts = {16, 16, 1};
  f.spacing = 0.01;
  f.radius = 0.0055;
  f.center = Vec3(0.0, 0.0, -0.03);
  f.material = 1;
  f.fixed = true;
  f.connect = false;
  add_block(w, f);

  BlockDesc d;
  d.counts = {4, 4, 4};
  d.spacing = 0.01;
  d.radius = 0.0055;
  d.center = Vec3(-0.03, 0.0, 0.0);
  d.velocity = Vec3(1.5, 0.0, 0.0);
  add_block(w, d);
  d.center = Vec3(0.03, 0.004, 0.002);
  d.rotation_deg = Vec3(0.0, 0.0, 20.0);
  d.velocity = Vec3(-1.5, 0.0, 0.0);
  add_block(w, d);
  d.counts = {3, 3, 3};
  d.center = Vec3(0.0, 0.0, 0.05);
  d.rotation_deg = Vec3(30.0, 10.0, 0.0);
  d.velocity = Vec3(0.0, 0.0, -1.0);
  add_block(w, d);
  return w;
}

struct Run {
  std::vector<std::uint64_t> hashes;  // after each kSample steps
  StepCounters counters;
  Index lattice_left = 0;
};

Run run(int threads, VicinityMethod method, PairSchedule schedule = PairSchedule::kBalanced) {
  World w = collision_scene();
  w.settings.vicinity = method;
  Stepper stepper(threads, schedule);
  Run r;
  for (int n = 1; n <= kSteps; ++n) {
    const StepStatus status = stepper.step(w);
    CHECK(status == StepStatus::kOk);
    if (n % kSample == 0) r.hashes.push_back(state_hash(w));
  }
  r.counters = stepper.counters();
  for (Index c = 0; c < w.connections.size(); ++c) {
    r.lattice_left += w.connections.kind[c] == ConnectionKind::kLattice;
  }
  return r;
}

Index lattice_initial() {
  const World w = collision_scene();
  return w.connections.size();  // all lattice at the start
}

void report_difference(const char* what, const Run& a, const Run& b) {
  for (std::size_t k = 0; k < a.hashes.size() && k < b.hashes.size(); ++k) {
    if (a.hashes[k] != b.hashes[k]) {
      std::fprintf(stderr, "  %s: states part by step %zu\n", what, (k + 1) * kSample);
      return;
    }
  }
}

void test_repeat_and_threads() {
  const Run reference = run(1, VicinityMethod::kHalf);
  const Index lattice0 = lattice_initial();
  std::printf("  scene: %llu contacts made, %llu connections broken, lattice bonds %u -> %u; final hash %016llx\n",
              (unsigned long long)reference.counters.created,
              (unsigned long long)reference.counters.broken, lattice0, reference.lattice_left,
              (unsigned long long)reference.hashes.back());
  // The scene does what it is meant to: contacts form, bonds fracture.
  CHECK(reference.counters.created > 0);
  CHECK(reference.lattice_left < lattice0);
  CHECK(reference.hashes.front() != reference.hashes.back());

  const Run again = run(1, VicinityMethod::kHalf);
  CHECK(again.hashes == reference.hashes);
  report_difference("repeat", reference, again);

  for (int threads : {1, 2, 3, 4}) {
    const Run r = run(threads, VicinityMethod::kHalf);
    const bool same = r.hashes == reference.hashes;
    std::printf("  %d thread(s): final hash %016llx %s\n", threads,
                (unsigned long long)r.hashes.back(), same ? "identical" : "DIFFERENT");
    CHECK(same);
    CHECK(r.counters.created == reference.counters.created);
    CHECK(r.counters.broken == reference.counters.broken);
    if (!same) report_difference("threads", reference, r);
  }
}

void test_vicinity_methods() {
  const Run reference = run(1, VicinityMethod::kHalf);
  for (VicinityMethod m : {VicinityMethod::kMedian, VicinityMethod::kBrute}) {
    for (int threads : {1, 3}) {
      const Run r = run(threads, m);
      const bool same = r.hashes == reference.hashes;
      std::printf("  vicinity %s, %d thread(s): %s\n", m == VicinityMethod::kMedian ? "median" : "brute",
                  threads, same ? "identical" : "DIFFERENT");
      CHECK(same);
      if (!same) report_difference("vicinity", reference, r);
    }
  }
}

// Two 9x9x9 blocks (about 17,000 connections: above the sizes at which the
// pair search is split over the workers (2048 objects) and the adjacency is
// rebuilt in parallel (8192 connections)) hit each other hard enough to
// break bonds.
World large_collision() {
  World w;
  w.settings.dt = 5e-5;
  Material m;
  m.name = "brittle";
  m.stiffness = 2000.0;
  m.bond_damping = 0.02;
  m.friction = 0.3;
  m.tolerance = 1.5;  // most bonds survive: the scene stays above the parallel thresholds
  w.materials = {m};
  BlockDesc d;
  d.counts = {9, 9, 9};
  d.spacing = 0.01;
  d.radius = 0.0055;
  d.center = Vec3(-0.05, 0.0, 0.0);
  d.velocity = Vec3(2.0, 0.0, 0.0);
  add_block(w, d);
  d.center = Vec3(0.05, 0.003, 0.004);
  d.rotation_deg = Vec3(10.0, 0.0, 25.0);
  d.velocity = Vec3(-2.0, 0.0, 0.0);
  add_block(w, d);
  // A third block so that there are more than 2048 objects.
  d.center = Vec3(0.0, 0.12, 0.0);
  d.rotation_deg = Vec3(0.0, 0.0, 0.0);
  d.velocity = Vec3(0.0, -2.0, 0.0);
  d.counts = {10, 10, 10};
  add_block(w, d);
  return w;
}

void test_large_scene_threads() {
  std::vector<std::uint64_t> reference;
  std::uint64_t created = 0, broken = 0;
  for (int threads : {1, 2, 3}) {
    for (PairSchedule schedule : {PairSchedule::kBalanced, PairSchedule::kPartitioned}) {
      if (threads == 1 && schedule == PairSchedule::kPartitioned) continue;
      World w = large_collision();
      Stepper stepper(threads, schedule);
      std::vector<std::uint64_t> hashes;
      for (int n = 1; n <= 600; ++n) {
        CHECK(stepper.step(w) == StepStatus::kOk);
        if (n % 100 == 0) hashes.push_back(state_hash(w));
      }
      if (reference.empty()) {
        reference = hashes;
        created = stepper.counters().created;
        broken = stepper.counters().broken;
        std::printf("  large scene: %u objects, %llu contacts made, %llu broken\n", w.objects.size(),
                    (unsigned long long)created, (unsigned long long)broken);
        CHECK(w.objects.size() > 2048);
        CHECK(w.connections.size() > 8192);
        CHECK(created > 0 && broken > 0);
      } else {
        CHECK(hashes == reference);
        CHECK(stepper.counters().created == created);
      }
    }
  }
}

void test_schedules() {
  // The paper's partitioned pair search gives the same state as the
  // balanced one, for any number of threads.
  const Run reference = run(1, VicinityMethod::kHalf);
  for (int threads : {2, 3, 4}) {
    const Run r = run(threads, VicinityMethod::kHalf, PairSchedule::kPartitioned);
    const bool same = r.hashes == reference.hashes;
    std::printf("  partitioned, %d thread(s): %s\n", threads, same ? "identical" : "DIFFERENT");
    CHECK(same);
    if (!same) report_difference("partitioned", reference, r);
  }
}

}  // namespace

int main() {
  RUN_TEST(test_repeat_and_threads);
  RUN_TEST(test_vicinity_methods);
  RUN_TEST(test_schedules);
  RUN_TEST(test_large_scene_threads);
  return check_exit_code();
}
