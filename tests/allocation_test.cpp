// A warmed-up step allocates nothing: every global operator new and delete
// is replaced by a counting version, a world with contacts forming and
// breaking is warmed up, and the next 500 steps must not allocate.
#include <sculpt/lattice.h>
#include <sculpt/stepper.h>
#include <sculpt/vtk_series.h>
#include <sculpt/world.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <new>

#include "check.h"

namespace {
std::atomic<long> g_new_calls{0};
std::atomic<long> g_delete_calls{0};

void* counted_alloc(std::size_t size) {
  g_new_calls.fetch_add(1, std::memory_order_relaxed);
  return std::malloc(size == 0 ? 1 : size);
}

void* counted_aligned_alloc(std::size_t size, std::align_val_t align) {
  g_new_calls.fetch_add(1, std::memory_order_relaxed);
  std::size_t a = static_cast<std::size_t>(align);
  if (a < sizeof(void*)) a = sizeof(void*);
  void* p = nullptr;
  if (posix_memalign(&p, a, size == 0 ? 1 : size) != 0) return nullptr;
  return p;
}

void counted_free(void* p) {
  if (p == nullptr) return;
  g_delete_calls.fetch_add(1, std::memory_order_relaxed);
  std::free(p);  // posix_memalign memory is released by free() as well
}
}  // namespace

// Throwing forms.
void* operator new(std::size_t size) {
  if (void* p = counted_alloc(size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) {
  if (void* p = counted_alloc(size)) return p;
  throw std::bad_alloc();
}
void* operator new(std::size_t size, std::align_val_t align) {
  if (void* p = counted_aligned_alloc(size, align)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size, std::align_val_t align) {
  if (void* p = counted_aligned_alloc(size, align)) return p;
  throw std::bad_alloc();
}
// Non-throwing forms.
void* operator new(std::size_t size, const std::nothrow_t&) noexcept { return counted_alloc(size); }
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept { return counted_alloc(size); }
void* operator new(std::size_t size, std::align_val_t align, const std::nothrow_t&) noexcept {
  return counted_aligned_alloc(size, align);
}
void* operator new[](std::size_t size, std::align_val_t align, const std::nothrow_t&) noexcept {
  return counted_aligned_alloc(size, align);
}
// Every delete: plain, sized, aligned, sized aligned, nothrow.
void operator delete(void* p) noexcept { counted_free(p); }
void operator delete[](void* p) noexcept { counted_free(p); }
void operator delete(void* p, std::size_t) noexcept { counted_free(p); }
void operator delete[](void* p, std::size_t) noexcept { counted_free(p); }
void operator delete(void* p, std::align_val_t) noexcept { counted_free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { counted_free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { counted_free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { counted_free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { counted_free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { counted_free(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { counted_free(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { counted_free(p); }

using namespace sculpt;

namespace {

// Two blocks that meet head-on and bounce apart (tolerance-0 contacts), and a
// third one that bounces on a fixed floor under gravity, again and again, so
// contacts keep forming and breaking through the counted steps.
World bouncing_scene() {
  World w;
  w.settings.gravity = Vec3(0.0, 0.0, -9.81);
  w.settings.dt = 1e-4;
  Material bouncy;
  bouncy.name = "bouncy";
  bouncy.stiffness = 1000.0;
  bouncy.bond_damping = 0.005;
  bouncy.tolerance = 0.0;  // contacts let go as soon as they are stretched
  w.materials.push_back(bouncy);

  BlockDesc f;
  f.counts = {10, 10, 1};
  f.spacing = 0.01;
  f.radius = 0.0055;
  f.center = Vec3(0.0, 0.0, 0.0);
  f.fixed = true;
  f.connect = false;
  add_block(w, f);

  BlockDesc d;
  d.counts = {3, 3, 3};
  d.spacing = 0.01;
  d.radius = 0.0055;
  // Its bottom spheres sit over the gaps between four floor spheres, so they
  // touch those at a height of sqrt(0.011^2 - 2 * 0.005^2) = 9.8 mm: start
  // 0.2 mm above that.
  d.center = Vec3(0.0, 0.0, std::sqrt(0.011 * 0.011 - 2.0 * 0.005 * 0.005) + 0.0002 + 0.01);
  add_block(w, d);
  // The head-on pair, high above the floor.
  d.center = Vec3(-0.0165, 0.0, 0.2);
  d.velocity = Vec3(0.2, 0.0, 0.0);
  add_block(w, d);
  d.center = Vec3(0.0165, 0.0, 0.2);
  d.velocity = Vec3(-0.2, 0.0, 0.0);
  add_block(w, d);
  // Lattice bonds unbreakable; contacts (min of the two objects) stay at 0.
  for (Index c = 0; c < w.connections.size(); ++c) w.connections.tolerance[c] = 1e30;
  return w;
}

void count_steps(int threads) {
  World w = bouncing_scene();
  Stepper stepper(threads);

  const long first_before = g_new_calls.load();
  stepper.step(w);
  const long first_step_allocations = g_new_calls.load() - first_before;

  for (int n = 1; n < 200; ++n) stepper.step(w);
  const StepCounters warm = stepper.counters();

  const long new_before = g_new_calls.load();
  const long delete_before = g_delete_calls.load();
  for (int n = 0; n < 500; ++n) stepper.step(w);
  const long allocations = g_new_calls.load() - new_before;
  const long frees = g_delete_calls.load() - delete_before;
  const StepCounters end = stepper.counters();

  std::printf("  %d thread(s): first step %ld allocations; steps 200-699: %ld allocations, %ld frees; contacts made %llu and broken %llu in those steps\n",
              threads, first_step_allocations, allocations, frees,
              (unsigned long long)(end.created - warm.created),
              (unsigned long long)(end.broken - warm.broken));
  CHECK(first_step_allocations > 0);  // the counter counts
  CHECK(end.created > warm.created);  // contacts formed in the counted steps
  CHECK(end.broken > warm.broken);    // and broke
  CHECK(allocations == 0);
  CHECK(frees == 0);
}

// The implicit step at 1/60 s on the same scene: no allocation in a step
// after warm-up, except in a step that rebuilt the solve's coarse level
// (docs/model.md: a build allocates its factorization's workspace).
void count_implicit_steps(int threads) {
  World w = bouncing_scene();
  w.settings.integrator = Integrator::kImplicitEuler;
  w.settings.dt = 0.0;  // auto: 1/60 s
  Stepper stepper(threads);
  for (int n = 0; n < 60; ++n) stepper.step(w);
  long allocations = 0;
  int counted = 0, rebuilt = 0;
  for (int n = 0; n < 240; ++n) {
    const std::uint64_t builds = stepper.counters().coarse_builds;
    const long before = g_new_calls.load();
    stepper.step(w);
    const long made = g_new_calls.load() - before;
    if (stepper.counters().coarse_builds != builds) {
      ++rebuilt;
      continue;
    }
    allocations += made;
    ++counted;
  }
  const StepCounters c = stepper.counters();
  std::printf("  implicit, %d thread(s): %d steps counted, %ld allocations; %d steps rebuilt the coarse level; %llu CG iterations in %llu substeps\n",
              threads, counted, allocations, rebuilt, (unsigned long long)c.cg_iterations,
              (unsigned long long)c.substeps);
  CHECK(c.coarse_builds >= 1);     // the coarse level is in use
  CHECK(c.cg_iterations > 0);      // and the solver iterates
  CHECK(counted >= 200);           // most steps are counted
  CHECK(allocations == 0);
}

// A VTK frame's text, made at its step on the run's pool (--vtk with two
// threads or more), allocates nothing once its buffers have a frame's size:
// the frames between steps keep the step's promise.
void count_vtk_frames(int threads) {
  World w = bouncing_scene();
  Stepper stepper(threads);
  VtuScratch scratch;
  for (int n = 0; n < 200; ++n) stepper.step(w);
  make_vtu_text(w, scratch, &stepper.pool());
  const std::size_t first_size = scratch.text_size;
  long allocations = 0;
  for (int frame = 0; frame < 10; ++frame) {
    for (int n = 0; n < 20; ++n) stepper.step(w);
    const long before = g_new_calls.load();
    make_vtu_text(w, scratch, &stepper.pool());
    allocations += g_new_calls.load() - before;
  }
  std::printf("  vtk frames, %d thread(s): %zu characters each, 10 frames after the first: %ld allocations\n", threads,
              scratch.text_size, allocations);
  CHECK(first_size > 1000 * w.objects.size() / 100);  // the frame has its arrays' text
  CHECK(allocations == 0);
}

void test_no_allocation_one_thread() { count_steps(1); }
void test_no_allocation_three_threads() { count_steps(3); }
void test_no_allocation_implicit_one_thread() { count_implicit_steps(1); }
void test_no_allocation_implicit_two_threads() { count_implicit_steps(2); }
void test_no_allocation_vtk_frames() {
  count_vtk_frames(1);
  count_vtk_frames(2);
}

}  // namespace

int main() {
  RUN_TEST(test_no_allocation_one_thread);
  RUN_TEST(test_no_allocation_three_threads);
  RUN_TEST(test_no_allocation_implicit_one_thread);
  RUN_TEST(test_no_allocation_implicit_two_threads);
  RUN_TEST(test_no_allocation_vtk_frames);
  return check_exit_code();
}
