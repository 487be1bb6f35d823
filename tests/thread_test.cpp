// Threads, briefly: the default scene's first steps on 1, 2 and 4 workers,
// with the implicit step (its solver's products and chunk sums over the pool)
// and the explicit one (the force and pair-search phases), under both
// pair-search schedules, give bit-identical states. Short enough to run under
// ThreadSanitizer (the thread stage of .ci/run), where determinism_test's
// long runs would take too long; determinism_test is the thorough check.
#include <sculpt/scene_loader.h>
#include <sculpt/stepper.h>
#include <sculpt/worker_pool.h>
#include <sculpt/world.h>

#include <cstdint>
#include <cstdio>

#include "check.h"

using namespace sculpt;

namespace {

std::uint64_t run(Integrator integrator, int threads, PairSchedule schedule, int steps) {
  World w = load_default_scene();
  w.settings.integrator = integrator;
  Stepper stepper(threads, schedule);
  for (int s = 0; s < steps; ++s) CHECK(stepper.step(w) == StepStatus::kOk);
  return state_hash(w);
}

void same_state_on_any_thread_count() {
  struct Case {
    Integrator integrator;
    int steps;
  };
  // 20 implicit steps (a third of a second: the bar sags, CG runs each step);
  // 200 explicit steps (contacts of the bar with its wall and the floor).
  for (const Case& c : {Case{Integrator::kImplicitEuler, 20}, Case{Integrator::kSymplecticEuler, 200}}) {
    const std::uint64_t reference = run(c.integrator, 1, PairSchedule::kBalanced, c.steps);
    for (int threads : {2, 4}) {
      for (PairSchedule schedule : {PairSchedule::kBalanced, PairSchedule::kPartitioned}) {
        const std::uint64_t h = run(c.integrator, threads, schedule, c.steps);
        std::printf("  %s, %d threads, schedule %d: %016llx %s\n",
                    c.integrator == Integrator::kImplicitEuler ? "implicit" : "symplectic", threads,
                    static_cast<int>(schedule), static_cast<unsigned long long>(h),
                    h == reference ? "identical" : "DIFFERENT");
        CHECK(h == reference);
      }
    }
  }
}

void steppers_share_one_pool() {
  // Two steppers handed one pool, stepping two worlds in turn (the pool runs
  // one of them at a time), give the states of steppers with pools of their own.
  const std::uint64_t own = run(Integrator::kImplicitEuler, 2, PairSchedule::kPartitioned, 20);
  const std::uint64_t own_explicit = run(Integrator::kSymplecticEuler, 2, PairSchedule::kPartitioned, 200);
  WorkerPool pool(2);
  World a = load_default_scene(), b = load_default_scene();
  a.settings.integrator = Integrator::kImplicitEuler;
  b.settings.integrator = Integrator::kSymplecticEuler;
  Stepper first(pool), second(pool);
  CHECK(first.thread_count() == 2 && &first.pool() == &pool && &second.pool() == &pool);
  for (int s = 0; s < 200; ++s) {
    if (s < 20) CHECK(first.step(a) == StepStatus::kOk);
    CHECK(second.step(b) == StepStatus::kOk);
  }
  std::printf("  shared pool: implicit %s, symplectic %s\n", state_hash(a) == own ? "identical" : "DIFFERENT",
              state_hash(b) == own_explicit ? "identical" : "DIFFERENT");
  CHECK(state_hash(a) == own);
  CHECK(state_hash(b) == own_explicit);
}

}  // namespace

int main() {
  RUN_TEST(same_state_on_any_thread_count);
  RUN_TEST(steppers_share_one_pool);
  return check_exit_code();
}
