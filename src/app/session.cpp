// Sessions (session.h): the simulation thread of a live session, which
// steps the world paced by the clock and applies keys and commands only
// between steps; the run of a session, headless or in a window, from its
// start to its summary.
#include "live_session.h"
#include "window.h"

#include <sculpt/errors.h>
#include <sculpt/statistics.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <thread>

namespace sculpt {

std::optional<double> session_end_time(const SessionOptions& options, const World& world) {
  if (options.script && options.script->end) return options.script->end;
  if (options.duration) return options.duration;
  if (options.window) return std::nullopt;
  return options.script ? options.script->last_time() : world.settings.duration;
}

void LiveSession::deliver(KeyEvent e) {
  e.time = m_core.world().time;
  e.step = m_core.world().step_count;
  if (e.key == Key::kEscape) {
    if (e.down) m_quit = true;
    return;
  }
  if (e.key == Key::kSpace) {  // wall clock only: not recorded, not in scripts
    if (e.down) {
      m_paused = !m_paused;
      m_clock.set_paused(m_paused, wall(), m_core.world().time);
    }
    return;
  }
  m_log.push_back(e);
  if (is_simulation_key(e.key)) {
    const bool was_moving = m_core.move_direction().squaredNorm() > 0.0;
    m_core.apply(e);
    if (!was_moving && m_core.move_direction().squaredNorm() > 0.0 && !m_options.script) {
      // A move begins at this boundary: count the real time and the distance from here.
      m_moving = true;
      m_move_wall = wall();
      m_asked = m_moved = 0.0;
      m_move_from = m_core.tool_center(m_core.selected());
    }
    return;
  }
  if (e.key == Key::kT) {  // the world at this step boundary, here, in a window too: a replay writes the same frame
    if (e.down) vtk_frame_now();
    return;
  }
  if (m_options.window) {
    std::lock_guard<std::mutex> lock(m_frame_mutex);
    m_view_out.push_back(e);
    return;
  }
  // Headless: camera keys, P, E and K act here, at this step.
  if (!m_headless_view) {
    m_headless_view = std::make_unique<View>(m_options.width, m_options.height);
    set_up(*m_headless_view, false);
  }
  if (e.key == Key::kP && e.down) {
    SessionFrame f;
    fill(f);
    m_outputs.save_shot(m_headless_view->render(f, std::numeric_limits<double>::quiet_NaN()), f.world.time);
  } else if (SessionOutputs::writes_file(e)) {
    m_outputs.write_file(e, m_core.world(), m_core.stepper().last_time_step());
  } else {
    m_headless_view->handle_key(e.key, e.down);
  }
}

bool LiveSession::boundary() {
  const double now = m_core.world().time;
  bool keyboard = false;
  while (m_next_event < m_script.events.size() && m_script.events[m_next_event].time <= now) {
    deliver(m_script.events[m_next_event++]);
  }
  if (m_has_in.load(std::memory_order_acquire)) {
    {
      std::lock_guard<std::mutex> lock(m_in_mutex);
      m_in_taken.swap(m_in);
      m_has_in = false;
      m_in_keyboard = false;
    }
    for (const LiveInput& in : m_in_taken) {
      if (in.keyboard) {
        ++m_keys_applied;
        m_trace.event("apply", m_keys_applied, m_core.world().step_count);
        keyboard = true;
      }
      deliver(in.event);
    }
    m_in_taken.clear();
  }
  if (m_end && now >= *m_end) m_quit = true;
  return keyboard;
}

void LiveSession::set_up(View& view, bool async) const {
  view.set_surfaces(&m_options.surfaces);
  view.set_color_mode(m_options.color_mode);
  view.set_draw(m_options.draw, async);
}

void LiveSession::fail(const std::string& what) {
  m_error = "error: " + what;
  m_status = 1;
  m_quit = true;
}

bool LiveSession::step_once() {
  const bool traced = m_keys_stepped < m_keys_applied;  // the first step with a key's effect
  if (traced) m_trace.event("step", m_keys_applied, m_core.world().step_count);
  const StepStatus status = m_core.step();
  if (traced) {
    m_trace.event("stepped", m_keys_applied, m_core.world().step_count);
    m_keys_stepped = m_keys_applied;
  }
  if (status == StepStatus::kOk) {
    if (m_outputs.frame_due(m_core.world())) record_frame();
    if (m_options.observer) {
      try {
        m_options.observer->after_step(m_core.world(), m_core.stepper());
      } catch (const InputError& e) {
        fail(e.what());
        return false;
      }
    }
    return true;
  }
  char line[256];
  std::snprintf(line, sizeof line, "the simulation diverged at t = %.6g s (object %u got a non-finite state)",
                m_core.world().time, m_core.stepper().diverged_object());
  fail(line);
  return false;
}

void LiveSession::record_frame() {
  OverlayInfo info;
  info.real_time = wall();
  info.sim_real_ratio = m_sim_rate.rate(info.real_time);
  info.steps_per_second = m_step_rate.rate(info.real_time);
  try {
    m_outputs.record_frame(m_core.world(), info);
  } catch (const InputError& e) {
    fail(e.what());
  }
}

void LiveSession::fill(SessionFrame& f) {
  f.world = m_core.world();  // copy-assign: reuses the snapshot's buffers
  f.time_step = m_core.stepper().last_time_step();
  const std::size_t n = m_core.manipulators().size();
  f.forces.resize(n);
  f.held.resize(n);
  f.smoothed.resize(n);
  f.centers.resize(n);
  for (std::size_t m = 0; m < n; ++m) {
    f.forces[m] = m_core.force(static_cast<int>(m));
    f.smoothed[m] = m_core.smoothed_force(static_cast<int>(m));
    f.centers[m] = m_core.tool_center(static_cast<int>(m));
    f.held[m] = m_core.manipulators()[m].held().size();
  }
  f.move_direction = m_core.move_direction();
  f.move_speed = m_options.script ? m_core.move_speed() : kManipulatorSpeed * (m_core.fast() ? kFastFactor : 1.0);
  f.blocked = m_core.blocked();
  f.grabbed = m_core.grabbed();
  f.grab_target = m_core.grab_target();
  f.undo_levels = m_core.undo_levels();
  f.redo_levels = m_core.redo_levels();
  f.selected = m_core.selected();
  f.paused = m_paused;
  f.gravity = m_core.gravity_on();
  f.ratio_target = m_options.ratio;
  const double w = wall();
  f.ratio = m_sim_rate.rate(w);
  f.steps_per_second = m_step_rate.rate(w);
  f.real_time = w;
  f.action = m_core.last_action();
  f.serial = ++m_serial;
  f.keys = m_keys_applied;
}

void LiveSession::publish(bool urgent) {
  fill(m_back);
  {
    std::lock_guard<std::mutex> lock(m_frame_mutex);
    std::swap(m_back, m_middle);
    m_fresh = true;
    m_urgent = m_urgent || urgent;
    m_trace.event("publish", m_middle.serial, m_middle.keys);
  }
  if (urgent) m_frame_wake.notify_one();
}

void LiveSession::sim_loop() {
  m_clock.start(wall(), m_core.world().time);
  const double frame_period = 1.0 / std::max(1.0, m_options.max_frames_per_second);
  double last_publish = -1.0;
  while (!m_quit) {
    double now = wall();
    const double target = m_clock.target(now);
    const double batch_end = now + frame_period;
    std::uint64_t steps = 0;
    pace_tools(now);
    const double sim_before = m_core.world().time;
    // A key from the window is stepped with at once and its state handed
    // over at once (the render thread is woken for it): when the simulation
    // is ahead of the clock, by less than a step (it stops as soon as it
    // has reached the clock), it takes that step now instead of when the
    // clock catches up, so it leads by at most two steps and the ratio holds
    // on average. The key still applies at a step boundary, recorded with
    // its step, so a replay is unchanged.
    bool urgent = false, key_step = false;
    while (!m_quit) {
      if (boundary()) urgent = key_step = true;
      if (m_quit || m_paused) break;
      if (m_core.world().time >= target + (key_step ? m_core.time_step() : 0.0)) break;
      if (!step_once()) break;
      ++steps;
      if (key_step) break;  // hand the key's first step over now
      if ((steps & 7) == 0 && wall() > batch_end) break;
    }
    now = wall();
    if (m_options.wall_limit > 0.0 && now >= m_options.wall_limit) m_quit = true;
    m_sim_rate.add(now, m_core.world().time - sim_before);
    m_recent_ratio.add(now, m_core.world().time - sim_before);
    m_step_rate.add(now, static_cast<double>(steps));
    m_clock.limit_lag(now, m_core.world().time, 0.25);
    if (urgent || now - last_publish >= 0.5 * frame_period || m_quit) {
      publish(urgent);
      last_publish = now;
    }
    if (!m_quit && (m_paused || m_core.world().time >= m_clock.target(wall()))) {
      // Ahead of the clock: sleep until the next step is due (at most 2 ms),
      // or until a key comes from the window.
      const double due = m_paused ? 0.002
                                  : std::min(0.002, (m_core.world().time - m_clock.target(wall())) /
                                                        m_clock.ratio());
      std::unique_lock<std::mutex> lock(m_in_mutex);
      m_in_wake.wait_for(lock, std::chrono::duration<double>(std::max(due, 0.0002)),
                         [this] { return m_in_keyboard || m_quit; });
    }
  }
}

// A held key moves the selected tool at kManipulatorSpeed metres per *real*
// second, whatever ratio the machine achieves: before each batch of steps the
// simulation thread sets the speed in simulated time to the real speed over
// the ratio achieved lately, corrected by what the tool is behind or ahead
// since the move began. The speed goes in as a `speed` command, applied and
// recorded at this step boundary like a key, so a replay moves the same.
void LiveSession::pace_tools(double now) {
  if (m_options.script || m_core.manipulators().empty()) return;
  const int sel = m_core.selected();
  const Vec3 dir = m_core.move_direction();
  const Vec3 at = m_core.tool_center(sel);
  const double factor = (m_core.fast() ? kFastFactor : 1.0) * std::max(dir.norm(), 1e-9);
  if (dir.squaredNorm() == 0.0 || m_paused) {
    m_moving = false;
  } else if (!m_moving) {  // after a pause
    m_moving = true;
    m_move_wall = now;
    m_asked = m_moved = 0.0;
  } else {
    m_asked += kManipulatorSpeed * factor * (now - m_move_wall);
    m_moved += (at - m_move_from).norm();
    m_move_wall = now;
  }
  m_move_from = at;
  double ratio = m_recent_ratio.rate(now);
  if (!std::isfinite(ratio) || ratio <= 0.0) ratio = m_options.ratio > 0.0 ? m_options.ratio : 1.0;
  double real = kManipulatorSpeed;
  if (m_moving) {
    // Catch up a lag (or give back a lead) over 0.15 s, within -0.8 and +1 times the speed.
    const double catch_up = (m_asked - m_moved) / (0.15 * factor);
    real += std::clamp(catch_up, -0.8 * kManipulatorSpeed, kManipulatorSpeed);
    if (m_core.blocked()) m_asked = m_moved;  // no debt while another tool stops it
  }
  const double sim_speed = real / ratio;
  const double current = m_core.base_speed();
  const double change = std::abs(sim_speed - current) / std::max(current, 1e-12);
  // Every command is recorded (--record), so they are few: while a tool
  // moves, one at most every kSpeedPeriodMoving of real time unless the
  // speed is far off (a move starting, the ratio falling); at rest, one at
  // most every kSpeedPeriodResting, for the next move's first steps.
  const bool far_off = change > 0.25;
  const double period = m_moving ? kSpeedPeriodMoving : kSpeedPeriodResting;
  const bool due = now - m_speed_sent_wall >= period;
  if (change > (m_moving ? 0.01 : 0.1) && (far_off || due)) {
    KeyEvent e{0.0, Key::kSpeed, true};
    e.values[0] = sim_speed;
    deliver(e);
    m_speed_sent_wall = now;
  }
}

int LiveSession::run() {
  if (!m_options.frames_dir.empty()) {
    m_outputs.start_frames(m_core.world(), m_core.time_step());  // throws InputError, RenderError
    record_frame();
  }
  if (!m_options.window) {
    if (!observe_start()) return finish(m_status);
    if (m_options.ratio <= 0.0) {
      // As fast as possible: the same boundaries and steps, no clock, no thread.
      while (!m_quit) {
        boundary();
        if (m_quit) break;
        if (!step_once()) break;
      }
      return finish(m_status);
    }
    sim_loop();
    return finish(m_status);
  }
  std::unique_ptr<Window> window;
  try {
    window = std::make_unique<Window>(m_options.width, m_options.height, "sculpt");
  } catch (const WindowError& e) {
    std::fprintf(stderr, "error: %s (use --headless to run without a window)\n", e.what());
    return 3;
  }
  if (!m_options.quiet) {
    std::printf("window: %dx%d, video driver %s", m_options.width, m_options.height, window->driver().c_str());
    if (window->x11_id() != 0) std::printf(", X window 0x%lx", window->x11_id());
    std::printf("\n");
  }
  std::fflush(stdout);
  if (!observe_start()) return finish(m_status);
  std::thread sim([this] { sim_loop(); });
  window_loop(*window);
  m_quit = true;
  sim.join();
  window.reset();
  return finish(m_status);
}

bool LiveSession::observe_start() {
  if (!m_options.observer) return true;
  try {
    m_options.observer->start(m_core.world(), m_core.stepper(), m_core.time_step());
    return true;
  } catch (const InputError& e) {
    fail(e.what());
    return false;
  }
}

void LiveSession::vtk_frame_now() {
  const World& world = m_core.world();
  if (!m_options.observer) {
    if (!m_options.quiet) std::printf("T: this session writes no VTK frames\n");
    return;
  }
  try {
    const std::string path = m_options.observer->vtk_frame(world);
    if (!m_options.quiet) {
      std::printf("vtk frame written: %s (t %.4f s, step %llu)\n", path.c_str(), world.time,
                  static_cast<unsigned long long>(world.step_count));
    }
  } catch (const InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());  // as P, E and K: the session goes on
  }
}

int LiveSession::finish(int status) {
  const World& w = m_core.world();
  if (m_options.observer) {  // the log's last row and the series' last frame, of the final world
    try {
      m_options.observer->finish(w, m_core.stepper());
    } catch (const InputError& e) {
      if (m_error.empty()) m_error = std::string("error: ") + e.what();
      status = 1;
    }
  }
  if (!m_error.empty()) std::fprintf(stderr, "%s\n", m_error.c_str());
  if (!m_outputs.write_key_record(m_log, w)) status = 1;
  if (!m_options.quiet) print_summary();
  // The run's outputs: frames, the end state CSV, --export/--export-points/--save.
  try {
    m_outputs.finish(w, m_core.stepper().last_time_step());
  } catch (const InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    status = 1;
  }
  return status;
}

void LiveSession::print_summary() const {
  const World& w = m_core.world();
  const double real = wall();
  std::printf("steps: %llu\n", static_cast<unsigned long long>(w.step_count));
  std::printf("simulated time: %.6g s\n", w.time);
  std::printf("wall time: %.6g s\n", real);
  std::printf("ratio simulated/real: %.6g\n", real > 0 ? w.time / real : 0.0);
  std::printf("key events applied: %zu\n", m_log.size());
  if (m_frames_drawn > 0) {
    const double span = m_window_end - m_window_start;
    std::printf("frames drawn: %lld (%.1f a second; median frame %.1f ms)  updates shown: %.1f a second\n",
                m_frames_drawn, span > 0 ? m_frames_drawn / span : 0.0, 1e3 * median(m_frame_times),
                span > 0 ? m_updates_shown / span : 0.0);
    if (m_pass_times) {
      // The frames' phases: the median over the frames that had each, and how many had it.
      std::printf("frame phases ms (median; frames):");
      m_phases.print(stdout, " ", ", ");
      std::printf("\n");
    }
  }
  for (std::size_t m = 0; m < m_core.manipulators().size(); ++m) {
    const Manipulator& man = m_core.manipulators()[m];
    const Vec3 p = man.box(w).min + 0.5 * (man.box(w).max - man.box(w).min);
    const Vec3 f = m_core.force(static_cast<int>(m));
    const Vec3 fs = m_core.smoothed_force(static_cast<int>(m));
    std::printf("%s: centre %.5f %.5f %.5f m  force %.4f %.4f %.4f N (last step; over %.1f s: %.4f %.4f %.4f N)\n",
                man.name().c_str(), p.x(), p.y(), p.z(), f.x(), f.y(), f.z(), kForceSmoothing, fs.x(), fs.y(),
                fs.z());
  }
  std::printf("connections: %u  components: %u\n", w.connections.size(), count_components(w));
  const Stepper& stepper = m_core.stepper();
  std::printf("%s", step_report(stepper.profile(), stepper.counters(),
                                w.settings.integrator == Integrator::kImplicitEuler).c_str());
  std::printf("state hash: %016llx\n", static_cast<unsigned long long>(state_hash(w)));
}

int run_session(World world, const SessionOptions& options, World* final_world) {
  LiveSession session(std::move(world), options);
  const int status = session.run();
  if (final_world) *final_world = session.world();
  return status;
}

}  // namespace sculpt
