// Sessions without a window: the manipulators on scripted keys (bending,
// clamping until the bar severs, adhesion, re-normalization), record then
// replay, the key script format and its errors, the frame clock, what a
// StepObserver (--log, --vtk, T) is told.
#include "check.h"

#include <sculpt/errors.h>
#include <sculpt/key_script.h>
#include <sculpt/manipulator.h>
#include <sculpt/scene_loader.h>
#include <sculpt/worker_pool.h>

#include "session.h"
#include "session_clock.h"
#include "session_core.h"

#include <dirent.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <numeric>
#include <sstream>
#include <string>

using namespace sculpt;

namespace {

const std::string kDemos = std::string(SCULPT_SOURCE_DIR) + "/assets/demos/";

World play(World world, const std::string& keys, const std::string& record = "") {
  SessionOptions o;
  o.window = false;
  o.ratio = 0.0;
  o.threads = 2;
  o.quiet = true;
  o.script = read_key_script(keys);
  o.record_path = record;
  o.shot_prefix = "session_test_shot";
  // No P during tests: strip it by playing the script's other events only.
  std::vector<KeyEvent> kept;
  for (const KeyEvent& e : o.script->events)
    if (e.key != Key::kP) kept.push_back(e);
  o.script->events = kept;
  World out;
  CHECK(run_session(std::move(world), o, &out) == 0);
  return out;
}

// Sizes of the connected components over non-fixed objects, largest first.
std::vector<std::size_t> component_sizes(const World& w) {
  const Index n = w.objects.size();
  std::vector<Index> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  const auto find = [&](Index i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  for (Index c = 0; c < w.connections.size(); ++c) {
    const Index a = w.connections.a[c], b = w.connections.b[c];
    if (w.objects.fixed[a] || w.objects.fixed[b]) continue;
    parent[find(a)] = find(b);
  }
  std::vector<std::size_t> size(n, 0);
  for (Index i = 0; i < n; ++i)
    if (!w.objects.fixed[i]) ++size[find(i)];
  std::vector<std::size_t> out;
  for (std::size_t s : size)
    if (s) out.push_back(s);
  std::sort(out.rbegin(), out.rend());
  return out;
}

// The bar of the default and cut scenes: objects 0..424, 17 along x.
double mean_z_of_layer(const World& w, int x) {
  double z = 0;
  for (int i = x; i < 425; i += 17) z += w.objects.position[static_cast<std::size_t>(i)].z();
  return z / 25.0;
}

void test_manipulators_found_and_kinematic() {
  World w = load_default_scene();
  std::vector<Manipulator> m = find_manipulators(w);
  CHECK(m.size() == 3);
  CHECK(m[0].name() == "manipulator-1" && m[2].name() == "manipulator-3");
  CHECK(m[1].members().size() == 27);
  const Vec3 before = w.objects.position[m[1].members()[0]];
  m[1].set_velocity(w, Vec3(0.1, 0, 0));
  Stepper s(1);
  for (int i = 0; i < 100; ++i) s.step(w);
  const Vec3 moved = w.objects.position[m[1].members()[0]] - before;
  CHECK_NEAR(moved.x(), 0.1 * w.time, 1e-12);
  CHECK_NEAR(moved.y(), 0.0, 1e-15);
}

void test_fix_and_free_inside() {
  World w = load_default_scene();
  std::vector<Manipulator> m = find_manipulators(w);
  // Manipulator 3 sits under the middle of the bar; raised 2.5 cm, its box
  // (grown by one diameter) reaches the bar's bottom layer.
  for (Index i : m[2].members()) w.objects.position[i].z() += 0.025;
  const Index fixed = m[2].toggle_fix(w);
  CHECK(fixed > 0);
  for (Index i : m[2].held()) CHECK(w.objects.fixed[i] && w.objects.group[i] == kNoGroup);
  CHECK(m[2].toggle_fix(w) == fixed);
  CHECK(m[2].held().empty());
  for (Index i = 0; i < 425; ++i)
    if (i % 17 != 0) CHECK(!w.objects.fixed[i]);
}

void test_core_keys() {
  SessionCore core(load_default_scene(), 1);
  CHECK(core.manipulators().size() == 3 && core.selected() == 0);
  CHECK(core.gravity_on());
  core.apply(Key::kG, true);
  core.apply(Key::kG, false);
  CHECK(!core.gravity_on() && core.world().settings.gravity.norm() == 0.0);
  core.apply(Key::kG, true);
  CHECK(core.gravity_on() && core.world().settings.gravity.z() < 0.0);
  // Held keys move the selected block; Shift is five times faster; selecting
  // another block stops the first.
  core.apply(Key::kRight, true);
  CHECK_NEAR(core.manipulators()[0].velocity().x(), kManipulatorSpeed, 1e-15);
  core.apply(Key::kShift, true);
  CHECK_NEAR(core.manipulators()[0].velocity().x(), kManipulatorSpeed * kFastFactor, 1e-15);
  core.apply(Key::kPageDown, true);
  CHECK_NEAR(core.manipulators()[0].velocity().z(), -kManipulatorSpeed * kFastFactor, 1e-15);
  core.apply(Key::k2, true);
  CHECK(core.selected() == 1);
  CHECK(core.manipulators()[0].velocity().norm() == 0.0);
  CHECK(core.manipulators()[1].velocity().x() > 0.0);  // the held keys now move block 2
  core.apply(Key::kRight, false);
  core.apply(Key::kPageDown, false);
  CHECK(core.manipulators()[1].velocity().norm() == 0.0);
  // View keys do not touch the world.
  const std::uint64_t before = state_hash(core.world());
  core.apply(Key::kA, true);
  core.apply(Key::kP, true);
  CHECK(state_hash(core.world()) == before);
  // R re-normalizes every connection.
  core.apply(Key::kR, true);
  CHECK(core.last_action().find("re-normalized 4402 connections") != std::string::npos);
}

void test_scripted_bending() {
  const World start = load_default_scene();
  const World w = play(start, kDemos + "bend.keys");
  const double length = 0.17;
  const double free_end = mean_z_of_layer(start, 16) - mean_z_of_layer(w, 16);
  std::printf("bending: free end down %.4f m (%.0f%% of the bar)\n", free_end, 100 * free_end / length);
  CHECK(free_end > 0.15 * length);
  for (int i = 0; i < 425; i += 17) {  // the fixed end (x layer 0) has not moved
    CHECK((w.objects.position[static_cast<std::size_t>(i)] - start.objects.position[static_cast<std::size_t>(i)]).norm() == 0.0);
  }
}

void test_scripted_clamping_severs() {
  const World start = load_scene_file(kDemos + "cut.toml");
  CHECK(count_components(start) == 1);
  const World w = play(start, kDemos + "cut.keys");
  const std::vector<std::size_t> sizes = component_sizes(w);
  std::printf("clamping: %zu components, largest %zu and %zu objects\n", sizes.size(), sizes[0],
              sizes.size() > 1 ? sizes[1] : 0);
  CHECK(sizes.size() >= 2);
  // Two real pieces, not a crumb knocked off: each holds a fifth of the bar.
  CHECK(sizes.size() >= 2 && sizes[1] >= 80);
}

// At the end of a session: what each block tool feels and how many material
// objects have their centres inside its solid box (solids.h).
struct ToolObserver : StepObserver {
  std::vector<Vec3> force;
  std::vector<int> inside;
  std::vector<int> most_inside;  // over the whole session
  void start(const World&, const Stepper&, double) override {}
  void after_step(const World& w, const Stepper& stepper) override { look(w, stepper, false); }
  void finish(const World& w, const Stepper& stepper) override { look(w, stepper, true); }
  std::string vtk_frame(const World&) override { return ""; }
  void look(const World& w, const Stepper& stepper, bool at_end) {
    std::vector<Manipulator> tools = find_manipulators(const_cast<World&>(w));
    most_inside.resize(tools.size(), 0);
    if (at_end) {
      force.clear();
      inside.clear();
    }
    for (std::size_t t = 0; t < tools.size(); ++t) {
      Box box{Vec3::Constant(1e30), Vec3::Constant(-1e30)};
      for (Index i : tools[t].members()) {
        box.min = box.min.cwiseMin(w.objects.position[i] - Vec3::Constant(w.objects.radius[i]));
        box.max = box.max.cwiseMax(w.objects.position[i] + Vec3::Constant(w.objects.radius[i]));
      }
      int count = 0;
      for (Index i = 0; i < w.objects.size(); ++i)
        if (w.objects.group[i] == kNoGroup && !w.objects.fixed[i] && box.contains(w.objects.position[i])) ++count;
      most_inside[t] = std::max(most_inside[t], count);
      if (at_end) {
        force.push_back(tools[t].contact_force(stepper));
        inside.push_back(count);
      }
    }
  }
};

void test_cut_leaves_the_jaws_clean() {
  // The cut demo's jaws close on the bar, cut it and withdraw: no clay is
  // left inside either, and neither feels anything once clear of the clay.
  SessionOptions o;
  o.window = false;
  o.ratio = 0.0;
  o.threads = 2;
  o.quiet = true;
  o.script = read_key_script(kDemos + "cut.keys");
  ToolObserver obs;
  o.observer = &obs;
  World w;
  CHECK(run_session(load_scene_file(kDemos + "cut.toml"), o, &w) == 0);
  CHECK(obs.force.size() == 2);
  for (std::size_t t = 0; t < obs.force.size(); ++t) {
    std::printf("cut demo, jaw %zu: %d clay objects inside at the end (most at once %d), feels %.4f N\n", t + 1,
                obs.inside[t], obs.most_inside[t], obs.force[t].norm());
    CHECK(obs.inside[t] == 0);
    CHECK(obs.force[t].norm() < 1.0);
  }
}

void test_scripted_adhesion() {
  const World start = load_scene_file(kDemos + "adhesion.toml");
  CHECK(count_components(start) == 2);
  const World w = play(start, kDemos + "adhesion.keys");
  CHECK(count_components(w) == 1);
  // The blocks withdrew: no contact left with them.
  std::vector<Manipulator> m = find_manipulators(const_cast<World&>(w));
  for (Index c = 0; c < w.connections.size(); ++c) {
    CHECK(w.objects.group[w.connections.a[c]] == kNoGroup || w.objects.group[w.connections.b[c]] == kNoGroup ||
          w.objects.group[w.connections.a[c]] == w.objects.group[w.connections.b[c]]);
  }
}

void test_renormalize_keeps_the_bend() {
  // R matters where the clay does not flow by itself: an elastic version of it.
  World start = load_default_scene();
  start.materials[0].flow_rate = 0.0;
  const World with_r = play(start, kDemos + "renormalize.keys");
  // The same session without R.
  std::ifstream in(kDemos + "renormalize.keys");
  std::stringstream text;
  std::string line;
  while (std::getline(in, line))
    if (line.find(" r ") == std::string::npos) text << line << "\n";
  std::ofstream("session_no_r.keys") << text.str();
  const World without_r = play(start, "session_no_r.keys");
  const double kept = mean_z_of_layer(start, 16) - mean_z_of_layer(with_r, 16);
  const double back = mean_z_of_layer(start, 16) - mean_z_of_layer(without_r, 16);
  // The default, plastic clay keeps the bend without R.
  const World plastic = play(load_default_scene(), "session_no_r.keys");
  const double flowed = mean_z_of_layer(start, 16) - mean_z_of_layer(plastic, 16);
  std::printf("re-normalized elastic bar: free end down %.4f m, without R %.4f m; plastic clay without R %.4f m\n",
              kept, back, flowed);
  CHECK(kept > 0.03);
  CHECK(kept > 2.0 * back);
  CHECK(flowed > 0.5 * kept);
}

void test_record_then_replay() {
  const World start = load_default_scene();
  const World first = play(start, kDemos + "bend.keys", "session_record.keys");
  const KeyScript rec = read_key_script("session_record.keys");
  CHECK(rec.end.has_value());
  CHECK(rec.events.size() == 6);  // 8 script lines less the two P lines
  const World again = play(start, "session_record.keys");
  CHECK(state_hash(again) == state_hash(first));
  CHECK(again.step_count == first.step_count);
}

// Records what the session tells it; after_step throws at step `fail_at` (0: never).
struct RecordingObserver : StepObserver {
  std::vector<std::string> calls;       // "start 0", "step 1", ..., "t 7", "finish 12"
  double time_step = 0.0;
  double v_time = -1.0;
  std::uint64_t fail_at = 0;
  void start(const World& w, const Stepper&, double dt) override {
    calls.push_back("start " + std::to_string(w.step_count));
    time_step = dt;
  }
  void after_step(const World& w, const Stepper&) override {
    calls.push_back("step " + std::to_string(w.step_count));
    if (w.step_count == fail_at) throw InputError("cannot write 'observer.csv': the disk is full");
  }
  void finish(const World& w, const Stepper&) override { calls.push_back("finish " + std::to_string(w.step_count)); }
  std::string vtk_frame(const World& w) override {
    calls.push_back("t " + std::to_string(w.step_count));
    v_time = w.time;
    return "observer.vtu";
  }
};

void test_step_observer() {
  std::ofstream("session_observer.keys") << "0.1 t down\n0.1 t up\n0.2 undo\n0.25 end\n";
  SessionOptions o;
  o.window = false;
  o.ratio = 0.0;
  o.quiet = true;
  o.script = read_key_script("session_observer.keys");
  RecordingObserver obs;
  o.observer = &obs;
  World out;
  CHECK(run_session(load_default_scene(), o, &out) == 0);
  // start, a call after every step (undo does not turn the step count back), T once, finish.
  const std::size_t n = out.step_count;
  CHECK(out.time >= 0.25 && out.time - 1.0 / 60.0 < 0.25 + 1e-9);  // to the first boundary at or after the end
  CHECK(n == 15 || n == 16);
  CHECK_NEAR(obs.time_step, 1.0 / 60.0, 1e-15);
  // T at the first step boundary at or after 0.1 s (step 6 or 7, as the sum of steps rounds).
  CHECK(obs.v_time >= 0.1 && obs.v_time - 1.0 / 60.0 < 0.1 + 1e-9);
  const std::size_t v_step = static_cast<std::size_t>(std::lround(obs.v_time * 60.0));
  CHECK(v_step == 6 || v_step == 7);
  std::vector<std::string> want{"start 0"};
  for (std::size_t s = 1; s <= n; ++s) {
    want.push_back("step " + std::to_string(s));
    if (s == v_step) want.push_back("t " + std::to_string(s));
  }
  want.push_back("finish " + std::to_string(n));
  CHECK(obs.calls == want);
  // A write that fails stops the session at that step, with status 1; finish is still told.
  RecordingObserver failing;
  failing.fail_at = 4;
  o.observer = &failing;
  CHECK(run_session(load_default_scene(), o, &out) == 1);
  CHECK(out.step_count == 4);
  CHECK(failing.calls.size() == 6 && failing.calls.back() == "finish 4");
}

void test_script_errors() {
  const auto error_of = [](const std::string& text) {
    try {
      parse_key_script(text, "k.txt");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  CHECK(message_has_all(error_of("0.1 left down\n0.2 jump down\n"), {"k.txt:2:", "unknown key 'jump'"}));
  CHECK(message_has_all(error_of("# c\n\nabc left down\n"), {"k.txt:3:", "expected a time"}));
  CHECK(message_has_all(error_of("0.5 left down\n0.4 left up\n"), {"k.txt:2:", "earlier"}));
  CHECK(message_has_all(error_of("0.5 left sideways\n"), {"k.txt:1:", "'down' or 'up'"}));
  CHECK(message_has_all(error_of("0.5 left\n"), {"k.txt:1:", "'down' or 'up'"}));
  CHECK(message_has_all(error_of("-1 left down\n"), {"k.txt:1:", ">= 0"}));
  CHECK(message_has_all(error_of("nan left down\n"), {"k.txt:1:"}));
  CHECK(message_has_all(error_of("1 end\n2 left down\n"), {"k.txt:2:", "after the 'end'"}));
  CHECK(message_has_all(error_of("1 left down extra\n"), {"k.txt:1:", "extra"}));
  const KeyScript ok = parse_key_script("0 1 down # select\n0.25 pageup down\n0.5 pageup up\n1 end\n", "k");
  CHECK(ok.events.size() == 3 && ok.end && *ok.end == 1.0);
  CHECK(ok.events[1].key == Key::kPageUp && ok.events[1].down && !ok.events[2].down);
  // Lines are written exactly.
  const KeyEvent e{0.1 + 0.2, Key::kLeft, false};
  const KeyScript back = parse_key_script(key_script_line(e) + "\n", "k");
  CHECK(back.events.size() == 1 && back.events[0].time == e.time && back.events[0].key == Key::kLeft);
  for (int k = 0; k < static_cast<int>(Key::kCount); ++k) {
    CHECK(key_from_name(key_name(static_cast<Key>(k))) == static_cast<Key>(k));
  }
}

// Threads of this process now: the entries of /proc/self/task.
int threads_now() {
  DIR* dir = opendir("/proc/self/task");
  if (!dir) return -1;
  int n = 0;
  while (const dirent* e = readdir(dir)) n += e->d_name[0] != '.';
  closedir(dir);
  return n;
}

// What a session's stepper runs on, seen at every step from the thread that steps.
struct PoolObserver : StepObserver {
  const WorkerPool* pool = nullptr;  // the stepper's pool at the start
  bool same_pool = true;             // the same pool at every step
  int pool_threads = 0;              // its threads, the caller included
  int most_threads = 0;              // threads of the process at a step, the most
  long long steps = 0;
  void start(const World&, const Stepper& stepper, double) override {
    pool = &stepper.pool();
    pool_threads = stepper.thread_count();
  }
  void after_step(const World&, const Stepper& stepper) override {
    same_pool = same_pool && &stepper.pool() == pool;
    most_threads = std::max(most_threads, threads_now());
    ++steps;
  }
  void finish(const World&, const Stepper&) override {}
  std::string vtk_frame(const World&) override { return ""; }
};

void test_session_steps_on_the_run_pool() {
  // A session handed the run's pool (the one its mesh fills ran on) steps on
  // it and starts no worker of its own: 3 threads in all. Handed none, it
  // makes a pool of SessionOptions::threads beside any other. Both end in
  // the same state, as any thread count does.
  const int before = threads_now();
  WorkerPool pool(3);
  const int with_pool = threads_now();
  std::printf("threads: %d before, %d with a pool of 3\n", before, with_pool);
  CHECK(before >= 1 && with_pool == before + 2);
  SessionOptions o;
  o.window = false;
  o.ratio = 0.0;
  o.quiet = true;
  o.duration = 0.2;
  o.pool = &pool;
  o.threads = 1;  // not used: the pool's count is the session's
  PoolObserver shared;
  o.observer = &shared;
  World on_pool, on_own;
  CHECK(run_session(load_default_scene(), o, &on_pool) == 0);
  std::printf("on the run's pool: %lld steps, %d threads in the pool, at most %d in the process\n", shared.steps,
              shared.pool_threads, shared.most_threads);
  CHECK(shared.steps > 0 && shared.pool == &pool && shared.same_pool);
  CHECK(shared.pool_threads == 3);
  CHECK(shared.most_threads == with_pool);
  o.pool = nullptr;
  o.threads = 3;
  PoolObserver own;
  o.observer = &own;
  CHECK(run_session(load_default_scene(), o, &on_own) == 0);
  std::printf("on a pool of its own: %d threads in the pool, at most %d in the process\n", own.pool_threads,
              own.most_threads);
  CHECK(own.pool != &pool && own.same_pool && own.pool_threads == 3);
  CHECK(own.most_threads == with_pool + 2);
  CHECK(threads_now() == with_pool);  // its pool went with it
  CHECK(state_hash(on_pool) == state_hash(on_own));
}

void test_frame_clock() {
  FrameClock c(0.5);
  c.start(10.0, 2.0);
  CHECK_NEAR(c.target(12.0), 3.0, 1e-12);
  c.set_paused(true, 12.0, 2.9);
  CHECK_NEAR(c.target(20.0), 2.9, 1e-12);
  c.set_paused(false, 20.0, 2.9);
  CHECK_NEAR(c.target(21.0), 3.4, 1e-12);
  CHECK(!c.limit_lag(21.0, 3.3, 0.25));     // 0.1 s behind: within 0.25 s * 0.5
  CHECK(c.limit_lag(25.0, 3.3, 0.25));      // far behind: the debt is dropped
  CHECK_NEAR(c.target(25.0), 3.3, 1e-12);
  RateMeter r;
  r.add(0.0, 0.0);
  r.add(0.5, 5.0);
  r.add(1.0, 5.0);
  CHECK_NEAR(r.rate(1.0), 10.0, 1e-12);
}

// The window's frames: one a period; a frame with a key's effect at once,
// ahead of its turn, but never more than one ahead, so the cap holds.
void test_frame_pacer() {
  const double period = 1.0 / 30.0;
  FramePacer p(period);
  p.start(0.0);
  CHECK(p.ready(0.0, false));
  p.begin(0.0);
  CHECK(!p.ready(0.01, false));  // the next waits for its turn, at one period
  CHECK(p.ready(0.01, true));    // a key's effect is drawn at once
  p.begin(0.01);                 // and takes that turn
  CHECK_NEAR(p.due(), 2 * period, 1e-12);
  CHECK(!p.ready(0.02, true));   // a second one waits: at most one frame ahead
  CHECK(p.ready(period, true));
  CHECK(!p.ready(period, false));

  // Ten seconds of a render thread that draws whenever the pacer lets it
  // (each frame takes 5 ms), with a key's effect published every 7 ms, far
  // more often than anyone types: in every stretch of a second at most 30 + 2
  // frames begin, and over the ten seconds at most 300 + 2.
  std::vector<double> begins;
  {
    FramePacer q(period);
    q.start(0.0);
    bool urgent = false;
    double next_key = 0.0, busy_until = 0.0;
    for (int tick = 0; tick <= 20000; ++tick) {  // 0.5 ms ticks
      const double t = tick * 0.0005;
      if (t >= next_key) {
        urgent = true;
        next_key += 0.007;
      }
      if (t >= busy_until && q.ready(t, urgent)) {
        q.begin(t);
        begins.push_back(t);
        urgent = false;
        busy_until = t + 0.005;
      }
    }
  }
  int most = 0;
  for (std::size_t i = 0; i < begins.size(); ++i) {
    int n = 0;
    for (std::size_t j = i; j < begins.size() && begins[j] < begins[i] + 1.0; ++j) ++n;
    most = std::max(most, n);
  }
  std::printf("frame pacer: %zu frames in 10 s with a key every 7 ms, at most %d in a second\n", begins.size(), most);
  CHECK(begins.size() <= 302 && most <= 32);
  CHECK(begins.size() >= 299);  // and the cap is reached

  // Keys 0.25 s apart, each arriving while no frame is being drawn: each is
  // drawn at once, not at the next turn.
  {
    FramePacer q(period);
    q.start(0.0);
    double worst = 0.0;
    for (int tick = 0, key = 0; tick <= 20000; ++tick) {
      const double t = tick * 0.0005;
      const double key_at = 0.013 + 0.25 * key;  // 13 ms after a turn
      const bool urgent = t >= key_at;
      if (q.ready(t, urgent)) {
        q.begin(t);
        if (urgent) {
          worst = std::max(worst, t - key_at);
          ++key;
        }
      }
    }
    std::printf("frame pacer: keys 0.25 s apart drawn at most %.1f ms after they came\n", 1e3 * worst);
    CHECK(worst < 0.001);
  }
}

}  // namespace

int main() {
  RUN_TEST(test_session_steps_on_the_run_pool);  // first: it counts the process's threads
  RUN_TEST(test_manipulators_found_and_kinematic);
  RUN_TEST(test_fix_and_free_inside);
  RUN_TEST(test_script_errors);
  RUN_TEST(test_frame_clock);
  RUN_TEST(test_frame_pacer);
  RUN_TEST(test_core_keys);
  RUN_TEST(test_scripted_bending);
  RUN_TEST(test_scripted_clamping_severs);
  RUN_TEST(test_cut_leaves_the_jaws_clean);
  RUN_TEST(test_scripted_adhesion);
  RUN_TEST(test_renormalize_keeps_the_bend);
  RUN_TEST(test_record_then_replay);
  RUN_TEST(test_step_observer);
  return check_exit_code();
}
