// The pinned state hash: a fixed scene stepped a fixed number of times must
// end in one known state, bit for bit, with 1 to 4 threads and with both
// pair-search schedules (like Box2D's determinism test and its EXPECTED_HASH).
// determinism_test checks that runs agree with each other; this one also
// notices when every run changes together, which is a change of results: it
// must be deliberate, and the hash below updated with a commit that says why.
//
// The scene keeps to what is settled: frictionless materials, the symplectic
// integrator, no gravity, no floor, no plasticity, a fixed time step. Two
// brittle blocks meet head on: contacts are made and lattice bonds break.
#include <sculpt/lattice.h>
#include <sculpt/names.h>
#include <sculpt/stepper.h>
#include <sculpt/world.h>

#include <cinttypes>
#include <cstdint>
#include <cstdio>

#include "check.h"

using namespace sculpt;

namespace {

/// The state hash (world.h) of the scene below after kSteps steps.
constexpr std::uint64_t kExpectedHash = 0x2e310d8810f0634cull;
constexpr int kSteps = 400;

// Two 12x12x12 blocks (3456 objects, enough for the balanced schedule to split
// the search over threads) 19 mm apart close at 3 m/s; the second is turned
// 20 degrees about z so the impact is not symmetric. Impact strain ~ v / c
// (c ~ 30 m/s) gives bond tensions of about k s e ~ 2 N, above the 0.5 N
// tolerance: bonds near the faces break.
World pinned_scene() {
  World w;
  w.settings.dt = 5e-5;
  w.settings.integrator = Integrator::kSymplecticEuler;
  w.settings.gravity = Vec3::Zero();
  w.settings.vicinity = VicinityMethod::kHalf;
  w.settings.leaf_size = 4;
  Material brittle;
  brittle.name = "brittle";
  brittle.density = 1000.0;
  brittle.stiffness = 2000.0;
  brittle.bond_damping = 0.02;
  brittle.drag = 0.0;
  brittle.friction = 0.0;
  brittle.tolerance = 0.5;
  w.materials = {brittle};

  BlockDesc d;
  d.counts = {12, 12, 12};
  d.spacing = 0.01;
  d.radius = 0.0055;
  d.center = Vec3(-0.07, 0.0, 0.0);
  d.velocity = Vec3(1.5, 0.0, 0.0);
  add_block(w, d);
  d.center = Vec3(0.075, 0.01, 0.005);
  d.rotation_deg = Vec3(0.0, 0.0, 20.0);
  d.velocity = Vec3(-1.5, 0.0, 0.0);
  add_block(w, d);
  return w;
}

struct Outcome {
  std::uint64_t hash = 0;
  StepCounters counters;
};

Outcome run(int threads, PairSchedule schedule) {
  World w = pinned_scene();
  Stepper stepper(threads, schedule);
  for (int n = 0; n < kSteps; ++n) {
    if (stepper.step(w) != StepStatus::kOk) {
      CHECK(false);
      break;
    }
  }
  return {state_hash(w), stepper.counters()};
}

void test_pinned_hash() {
  for (PairSchedule schedule : {PairSchedule::kPartitioned, PairSchedule::kBalanced}) {
    for (int threads = 1; threads <= 4; ++threads) {
      const Outcome o = run(threads, schedule);
      const char* schedule_name = name_of(schedule);
      std::printf("  %s, %d thread(s): hash 0x%016" PRIx64 " (%llu contacts made, %llu connections broken)\n",
                  schedule_name, threads, o.hash, static_cast<unsigned long long>(o.counters.created),
                  static_cast<unsigned long long>(o.counters.broken));
      // The scene does what it is meant to: contacts form, bonds break.
      CHECK(o.counters.created > 0);
      CHECK(o.counters.broken > 0);
      CHECK(o.hash == kExpectedHash);
      if (o.hash != kExpectedHash) {
        std::fprintf(stderr,
                     "  the state after %d steps (%s, %d thread(s)) hashes to 0x%016" PRIx64
                     ", pinned 0x%016" PRIx64 ".\n"
                     "  The simulation's results changed. If that is deliberate (a new model, a fixed bug),\n"
                     "  set kExpectedHash in tests/pinned_hash_test.cpp to the new hash and say why in the\n"
                     "  commit; if not, the change broke determinism or the physics.\n",
                     kSteps, schedule_name, threads, o.hash, kExpectedHash);
      }
    }
  }
}

}  // namespace

int main() {
  RUN_TEST(test_pinned_hash);
  return check_exit_code();
}
