// Sessions (src/app/session.h): the core on the keys, the clock, the
// simulation thread, the view and the window loop.
#include "session.h"

#include "window.h"

#include <sculpt/draw_surface.h>
#include <sculpt/mesh_export.h>
#include <sculpt/png_file.h>
#include <sculpt/errors.h>
#include <sculpt/sphere_file.h>
#include <sculpt/state_file.h>
#include <sculpt/statistics.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <fstream>
#include <thread>

namespace sculpt {

bool is_simulation_key(Key key) {
  switch (key) {
    case Key::k1: case Key::k2: case Key::k3:
    case Key::kLeft: case Key::kRight: case Key::kUp: case Key::kDown:
    case Key::kPageUp: case Key::kPageDown: case Key::kShift:
    case Key::kR: case Key::kF: case Key::kG:
      return true;
    default:
      return false;
  }
}

// --- SessionCore ----------------------------------------------------------------

SessionCore::SessionCore(World world, int thread_count, PairSchedule schedule)
    : m_world(std::move(world)), m_stepper(thread_count, schedule) {
  m_manipulators = find_manipulators(m_world);
  m_scene_gravity = m_world.settings.gravity;
  m_gravity_on = m_scene_gravity.squaredNorm() > 0.0;
}

void SessionCore::apply(Key key, bool down) {
  if (!is_simulation_key(key)) return;
  m_held[static_cast<std::size_t>(key)] = down;
  if (!down) {
    update_velocity();
    return;
  }
  char line[128];
  switch (key) {
    case Key::k1: case Key::k2: case Key::k3: {
      const int m = static_cast<int>(key) - static_cast<int>(Key::k1);
      if (m < static_cast<int>(m_manipulators.size()) && m != m_selected) {
        m_manipulators[static_cast<std::size_t>(m_selected)].set_velocity(m_world, Vec3::Zero());
        m_selected = m;
      }
      break;
    }
    case Key::kR: {
      const Index n = renormalize(m_world);
      std::snprintf(line, sizeof line, "re-normalized %u connections at t %.3f s", n, m_world.time);
      m_last_action = line;
      break;
    }
    case Key::kF:
      if (!m_manipulators.empty()) {
        Manipulator& m = m_manipulators[static_cast<std::size_t>(m_selected)];
        const bool freeing = !m.held().empty();
        const Index n = m.toggle_fix(m_world);
        std::snprintf(line, sizeof line, "%s %u objects at %s", freeing ? "freed" : "fixed", n,
                      m.name().c_str());
        m_last_action = line;
      }
      break;
    case Key::kG: {
      m_gravity_on = !m_gravity_on;
      const Vec3 on = m_scene_gravity.squaredNorm() > 0.0 ? m_scene_gravity : Vec3(0.0, 0.0, -9.81);
      m_world.settings.gravity = m_gravity_on ? on : Vec3::Zero();
      m_last_action = m_gravity_on ? "gravity on" : "gravity off";
      break;
    }
    default:
      break;
  }
  update_velocity();
}

void SessionCore::update_velocity() {
  if (m_manipulators.empty()) return;
  const auto held = [&](Key k) { return m_held[static_cast<std::size_t>(k)] ? 1.0 : 0.0; };
  const Vec3 dir(held(Key::kRight) - held(Key::kLeft), held(Key::kUp) - held(Key::kDown),
                 held(Key::kPageUp) - held(Key::kPageDown));
  const double speed = kManipulatorSpeed * (held(Key::kShift) > 0.0 ? kFastFactor : 1.0);
  m_manipulators[static_cast<std::size_t>(m_selected)].set_velocity(m_world, speed * dir);
}

StepStatus SessionCore::step() { return m_stepper.step(m_world); }

Vec3 SessionCore::force(int m) const {
  return m_manipulators[static_cast<std::size_t>(m)].contact_force(m_stepper.contact_forces());
}

// --- FrameClock, RateMeter ------------------------------------------------------

void FrameClock::start(double wall, double sim) {
  m_wall0 = wall;
  m_sim0 = sim;
}

double FrameClock::target(double wall) const {
  return m_paused ? m_sim0 : m_sim0 + m_ratio * (wall - m_wall0);
}

void FrameClock::set_paused(bool paused, double wall, double sim) {
  m_paused = paused;
  start(wall, sim);
}

bool FrameClock::limit_lag(double wall, double sim, double max_lag) {
  if (m_paused || target(wall) - sim <= m_ratio * max_lag) return false;
  start(wall, sim);
  return true;
}

void RateMeter::add(double wall, double amount) {
  m_total += amount;
  m_samples.push_back({wall, m_total});
  // Keep one sample older than the window, to span all of it.
  std::size_t drop = 0;
  while (drop + 1 < m_samples.size() && m_samples[drop + 1].wall < wall - window) ++drop;
  if (drop > 0) m_samples.erase(m_samples.begin(), m_samples.begin() + static_cast<std::ptrdiff_t>(drop));
}

double RateMeter::rate(double wall) const {
  if (m_samples.size() < 2) return std::numeric_limits<double>::quiet_NaN();
  const Sample& a = m_samples.front();
  const double span = std::max(wall, m_samples.back().wall) - a.wall;
  return span > 0.0 ? (m_samples.back().total - a.total) / span : std::numeric_limits<double>::quiet_NaN();
}

// --- View -------------------------------------------------------------------------

View::View(int width, int height) : m_width(width), m_height(height) {}
View::~View() = default;

std::vector<std::string> View::key_map() {
  return {
      "1 2 3          select manipulator 1, 2, 3",
      "Left Right     move it along -x / +x",
      "Up Down        along +y / -y",
      "PgUp PgDn      along +z / -z",
      "Shift (held)   five times faster",
      "R              re-normalize: rest lengths := current lengths",
      "F              fix / free the material inside the selected block",
      "G              gravity on / off",
      "Space          pause / resume",
      "P              save the frame as PNG",
      "E              export the deformed surface (.obj; the objects as .ply)",
      "K              save the whole state (.state; continue with --load)",
      "mouse drag     orbit the camera; wheel: zoom",
      "A D W S        orbit the camera; + - zoom; C reset the view",
      "H              show / hide this key map",
      "Esc            quit",
  };
}

bool View::handle_key(Key key, bool down) {
  if (!down) return key == Key::kA || key == Key::kD || key == Key::kW || key == Key::kS ||
                    key == Key::kPlus || key == Key::kMinus || key == Key::kC || key == Key::kH;
  constexpr double kStep = 0.1745329;  // 10 degrees
  switch (key) {
    case Key::kA: m_camera.orbit(-kStep, 0.0); return true;
    case Key::kD: m_camera.orbit(kStep, 0.0); return true;
    case Key::kW: m_camera.orbit(0.0, kStep); return true;
    case Key::kS: m_camera.orbit(0.0, -kStep); return true;
    case Key::kPlus: m_camera.zoom(1.2); return true;
    case Key::kMinus: m_camera.zoom(1.0 / 1.2); return true;
    case Key::kC: m_fitted = false; return true;
    case Key::kH: m_help = !m_help; return true;
    default: return false;
  }
}

void View::drag(double dx, double dy) { m_camera.orbit(-0.01 * dx, 0.01 * dy); }

void View::wheel(double clicks) { m_camera.zoom(std::pow(1.1, clicks)); }

void View::resize(int width, int height) {
  m_width = std::clamp(width, 1, kMaxImageSize);
  m_height = std::clamp(height, 1, kMaxImageSize);
  if (m_renderer) m_renderer->resize(m_width, m_height);
}

const Image& View::render(const SessionFrame& f, double update_hz) {
  const auto t0 = std::chrono::steady_clock::now();
  if (!m_renderer) m_renderer = std::make_unique<Renderer>(m_width, m_height);
  SceneOptions options;
  OverlayInfo info;
  info.real_time = f.real_time;
  info.sim_real_ratio = f.ratio;
  info.steps_per_second = f.steps_per_second;
  info.frames_per_second = update_hz;
  m_builder.build(f.world, options, &info, m_scene, m_fitted);
  // Imported meshes' surfaces, deformed with the material.
  const std::size_t surface_count = m_surfaces ? m_surfaces->size() : 0;
  m_scene.meshes.resize(surface_count);
  for (std::size_t i = 0; i < surface_count; ++i) {
    surface_draw_mesh(f.world, (*m_surfaces)[i], m_deformer, m_scene.meshes[i]);
  }
  if (!m_fitted) {
    m_camera = fit_camera(m_scene.bounds, static_cast<double>(m_width) / m_height);
    m_fitted = true;
  }
  // The selected manipulator in yellow; each manipulator's felt force as an
  // arrow from its centre.
  char line[200];
  std::vector<std::string> lines;
  if (f.ratio_target > 0.0) {
    std::snprintf(line, sizeof line, "ratio %.3g (asked %.3g)   update rate %.1f Hz   %s%s",
                  f.ratio, f.ratio_target, update_hz, f.paused ? "PAUSED   " : "",
                  f.gravity ? "gravity on" : "gravity off");
  } else {
    std::snprintf(line, sizeof line, "as fast as possible   %s%s", f.paused ? "PAUSED   " : "",
                  f.gravity ? "gravity on" : "gravity off");
  }
  lines.emplace_back(line);
  if (f.ratio_target > 0.0 && !f.paused &&
      ((std::isfinite(f.ratio) && f.ratio < kMinRatio) || (std::isfinite(update_hz) && update_hz < kMinUpdateHz))) {
    std::snprintf(line, sizeof line, "WARNING: below the paper's bounds (ratio %.2g, %.0f Hz)", kMinRatio,
                  kMinUpdateHz);
    lines.emplace_back(line);
  }
  for (std::size_t m = 0; m < f.forces.size(); ++m) {
    const Vec3& F = f.forces[m];
    std::snprintf(line, sizeof line, "%c %zu: force %7.3f %7.3f %7.3f N  |F| %.3f N%s", 
                  static_cast<int>(m) == f.selected ? '>' : ' ', m + 1, F.x(), F.y(), F.z(), F.norm(),
                  f.held[m] ? "  (holds material)" : "");
    lines.emplace_back(line);
  }
  if (!f.action.empty()) lines.push_back(f.action);
  if (m_help) {
    lines.emplace_back("keys:");
    for (const std::string& k : key_map()) lines.push_back("  " + k);
  } else {
    lines.emplace_back("H: keys");
  }
  m_scene.text.insert(m_scene.text.end(), lines.begin(), lines.end());

  // Manipulator boxes: highlight the selected one, draw the force arrows.
  // Manipulators are numbered in name order (find_manipulators).
  const std::size_t prefix = std::string(kManipulatorPrefix).size();
  std::vector<std::string> sorted;
  for (const std::string& g : f.world.group_names) {
    if (g.compare(0, prefix, kManipulatorPrefix) == 0) sorted.push_back(g);
  }
  std::sort(sorted.begin(), sorted.end());
  for (DrawBox& box : m_scene.boxes) {
    if (box.group >= f.world.group_names.size()) continue;
    const std::string& name = f.world.group_names[box.group];
    if (name.compare(0, prefix, kManipulatorPrefix) != 0) continue;
    const std::size_t m = static_cast<std::size_t>(std::find(sorted.begin(), sorted.end(), name) - sorted.begin());
    if (static_cast<int>(m) == f.selected) box.color = Eigen::Vector3f(0.95f, 0.8f, 0.2f);
    if (m < f.forces.size()) {
      const Vec3 d = f.forces[m] * 0.002;  // 2 mm per newton, at most 6 cm
      const double len = d.norm();
      const Vec3 arrow = len > 0.06 ? Vec3(d * (0.06 / len)) : d;
      if (len > 1e-4) {
        const Eigen::Vector3f a = box.center;
        const Eigen::Vector3f b = a + arrow.cast<float>();
        const std::array<std::uint8_t, 4> red{255, 40, 40, 255};
        m_scene.lines.push_back(DrawLineVertex{a, red});
        m_scene.lines.push_back(DrawLineVertex{b, red});
      }
    }
  }
  const Image& image = m_renderer->render(m_scene, m_camera);
  m_frame_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return image;
}

// --- LiveSession ------------------------------------------------------------------

namespace {

using Clock = std::chrono::steady_clock;

class LiveSession {
 public:
  LiveSession(World world, const SessionOptions& options)
      : m_options(options), m_core(std::move(world), options.threads), m_clock(options.ratio > 0 ? options.ratio : 1.0) {
    m_start = Clock::now();
    if (m_options.script) m_script = *m_options.script;
    m_end = m_options.duration;
    if (m_script.end) m_end = m_script.end;
    if (!m_end && !m_options.window) {
      m_end = m_options.script ? m_script.last_time() : m_core.world().settings.duration;
    }
  }

  int run();
  const World& world() const { return m_core.world(); }

 private:
  double wall() const { return std::chrono::duration<double>(Clock::now() - m_start).count(); }
  void boundary();
  void deliver(KeyEvent e);
  bool step_once();
  void sim_loop();
  void publish();
  void fill(SessionFrame& f);
  void window_loop(Window& window);
  void save_shot(const Image& image);
  // E and K: write the deformed surface (or the objects) and the state.
  void export_now(const World& world);
  void save_now(const World& world, double time_step);
  int m_exports = 0;
  int m_saves = 0;
  int finish(int status);

  SessionOptions m_options;
  SessionCore m_core;
  FrameClock m_clock;
  KeyScript m_script;
  std::size_t m_next_event = 0;
  std::optional<double> m_end;
  Clock::time_point m_start;
  std::vector<KeyEvent> m_log;
  std::atomic<bool> m_quit{false};
  bool m_paused = false;
  int m_status = 0;
  std::string m_error;

  // Live key events from the window to the simulation thread.
  std::mutex m_in_mutex;
  std::vector<KeyEvent> m_in;
  std::vector<KeyEvent> m_in_taken;
  std::atomic<bool> m_has_in{false};
  // View events from the simulation thread (stamped) to the window thread.
  std::vector<KeyEvent> m_view_out;
  // Snapshots: the simulation fills m_back, swaps it with m_middle under the
  // mutex; the window swaps m_middle with m_front. No copy under the lock.
  std::mutex m_frame_mutex;
  SessionFrame m_back, m_middle;
  bool m_fresh = false;
  RateMeter m_sim_rate, m_step_rate;
  std::uint64_t m_serial = 0;
  // Headless view (P in a headless session renders on the simulation thread).
  std::unique_ptr<View> m_headless_view;
  int m_shots = 0;
  // Window statistics, written by the window thread, read after it ends.
  long long m_frames_drawn = 0;
  long long m_updates_shown = 0;
  double m_frame_seconds = 0.0;
  double m_window_start = 0.0, m_window_end = 0.0;
  std::vector<double> m_frame_times;
};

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
    m_core.apply(e.key, e.down);
    return;
  }
  if (m_options.window) {
    std::lock_guard<std::mutex> lock(m_frame_mutex);
    m_view_out.push_back(e);
    return;
  }
  // Headless: camera keys and P act here, at this step.
  if (!m_headless_view) {
    m_headless_view = std::make_unique<View>(m_options.width, m_options.height);
    m_headless_view->set_surfaces(&m_options.surfaces);
  }
  if (e.key == Key::kP && e.down) {
    SessionFrame f;
    fill(f);
    save_shot(m_headless_view->render(f, std::numeric_limits<double>::quiet_NaN()));
  } else if (e.key == Key::kE && e.down) {
    export_now(m_core.world());
  } else if (e.key == Key::kK && e.down) {
    save_now(m_core.world(), m_core.stepper().last_time_step());
  } else {
    m_headless_view->handle_key(e.key, e.down);
  }
}

void LiveSession::boundary() {
  const double now = m_core.world().time;
  while (m_next_event < m_script.events.size() && m_script.events[m_next_event].time <= now) {
    deliver(m_script.events[m_next_event++]);
  }
  if (m_has_in.load(std::memory_order_acquire)) {
    {
      std::lock_guard<std::mutex> lock(m_in_mutex);
      m_in_taken.swap(m_in);
      m_has_in = false;
    }
    for (const KeyEvent& e : m_in_taken) deliver(e);
    m_in_taken.clear();
  }
  if (m_end && now >= *m_end) m_quit = true;
}

bool LiveSession::step_once() {
  if (m_core.step() == StepStatus::kOk) return true;
  char line[256];
  std::snprintf(line, sizeof line,
                "error: the simulation diverged at t = %.6g s (object %u got a non-finite state)",
                m_core.world().time, m_core.stepper().diverged_object());
  m_error = line;
  m_status = 1;
  m_quit = true;
  return false;
}

void LiveSession::fill(SessionFrame& f) {
  f.world = m_core.world();  // copy-assign: reuses the snapshot's buffers
  f.time_step = m_core.stepper().last_time_step();
  const std::size_t n = m_core.manipulators().size();
  f.forces.resize(n);
  f.held.resize(n);
  for (std::size_t m = 0; m < n; ++m) {
    f.forces[m] = m_core.force(static_cast<int>(m));
    f.held[m] = m_core.manipulators()[m].held().size();
  }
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
}

void LiveSession::publish() {
  fill(m_back);
  std::lock_guard<std::mutex> lock(m_frame_mutex);
  std::swap(m_back, m_middle);
  m_fresh = true;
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
    const double sim_before = m_core.world().time;
    while (!m_quit) {
      boundary();
      if (m_quit || m_paused || m_core.world().time >= target) break;
      if (!step_once()) break;
      ++steps;
      if ((steps & 7) == 0 && wall() > batch_end) break;
    }
    now = wall();
    if (m_options.wall_limit > 0.0 && now >= m_options.wall_limit) m_quit = true;
    m_sim_rate.add(now, m_core.world().time - sim_before);
    m_step_rate.add(now, static_cast<double>(steps));
    m_clock.limit_lag(now, m_core.world().time, 0.25);
    if (now - last_publish >= 0.5 * frame_period || m_quit) {
      publish();
      last_publish = now;
    }
    if (!m_quit && (m_paused || m_core.world().time >= m_clock.target(wall()))) {
      // Ahead of the clock: sleep until the next step is due (at most 2 ms).
      const double due = m_paused ? 0.002
                                  : std::min(0.002, (m_core.world().time - m_clock.target(wall())) /
                                                        m_clock.ratio());
      std::this_thread::sleep_for(std::chrono::duration<double>(std::max(due, 0.0002)));
    }
  }
}

void LiveSession::save_shot(const Image& image) {
  char path[1024];
  std::snprintf(path, sizeof path, "%s-%03d.png", m_options.shot_prefix.c_str(), m_shots++);
  try {
    write_png(path, image, 6);
    if (!m_options.quiet) std::printf("frame saved: %s (t %.4f s)\n", path, m_core.world().time);
  } catch (const InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
  }
}

void LiveSession::export_now(const World& world) {
  char path[1024];
  const bool surface = !m_options.surfaces.empty();
  std::snprintf(path, sizeof path, "%s-%03d.%s", m_options.export_prefix.c_str(), m_exports++,
                surface ? "obj" : "ply");
  try {
    if (surface) {
      export_surface(world, m_options.surfaces.front(), path);
    } else {
      export_point_cloud(world, path);
    }
    if (!m_options.quiet) {
      std::printf("%s written: %s (t %.4f s)\n", surface ? "surface" : "objects", path, world.time);
    }
  } catch (const InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
  }
}

void LiveSession::save_now(const World& world, double time_step) {
  char path[1024];
  std::snprintf(path, sizeof path, "%s-%03d.state", m_options.save_prefix.c_str(), m_saves++);
  try {
    save_state(path, world, m_options.surfaces, time_step);
    if (!m_options.quiet) std::printf("state saved: %s (t %.4f s)\n", path, world.time);
  } catch (const InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
  }
}

void LiveSession::window_loop(Window& window) {
  View view(m_options.width, m_options.height);
  view.set_surfaces(&m_options.surfaces);
  SessionFrame front;
  std::vector<WindowEvent> events;
  std::vector<KeyEvent> view_events;
  RateMeter updates;
  std::uint64_t shown_serial = 0;
  bool shot_pending = false;
  bool have_frame = false;
  const double period = 1.0 / std::max(1.0, m_options.max_frames_per_second);
  m_window_start = wall();
  while (!m_quit) {
    const double t0 = wall();
    events.clear();
    window.poll(events);
    for (const WindowEvent& e : events) {
      switch (e.type) {
        case WindowEvent::Type::kQuit:
          m_quit = true;
          break;
        case WindowEvent::Type::kKey: {
          std::lock_guard<std::mutex> lock(m_in_mutex);
          m_in.push_back(KeyEvent{0.0, e.key, e.down});
          m_has_in = true;
          break;
        }
        case WindowEvent::Type::kDrag:
          view.drag(e.dx, e.dy);
          break;
        case WindowEvent::Type::kWheel:
          view.wheel(e.dx);
          break;
        case WindowEvent::Type::kResize:
          break;
      }
    }
    {
      std::lock_guard<std::mutex> lock(m_frame_mutex);
      if (m_fresh) {
        std::swap(front, m_middle);
        m_fresh = false;
        have_frame = true;
      }
      view_events.swap(m_view_out);
    }
    for (const KeyEvent& e : view_events) {
      if (e.key == Key::kP && e.down) {
        shot_pending = true;
      } else if (e.key == Key::kE && e.down) {
        if (have_frame) export_now(front.world);
      } else if (e.key == Key::kK && e.down) {
        if (have_frame) save_now(front.world, front.time_step);
      } else {
        view.handle_key(e.key, e.down);
      }
    }
    view_events.clear();
    if (have_frame) {
      if (front.serial != shown_serial) {
        updates.add(wall(), 1.0);
        shown_serial = front.serial;
        ++m_updates_shown;
      }
      try {
        const double f0 = wall();
        const Image& image = view.render(front, updates.rate(wall()));
        window.present(image);
        m_frame_times.push_back(wall() - f0);
        ++m_frames_drawn;
        if (shot_pending) save_shot(image);
        shot_pending = false;
      } catch (const RenderError& e) {
        m_error = std::string("error: ") + e.what();
        m_status = 1;
        m_quit = true;
      }
    }
    const double spent = wall() - t0;
    if (spent < period) std::this_thread::sleep_for(std::chrono::duration<double>(period - spent));
  }
  m_window_end = wall();
}

int LiveSession::finish(int status) {
  const World& w = m_core.world();
  if (!m_error.empty()) std::fprintf(stderr, "%s\n", m_error.c_str());
  if (!m_options.record_path.empty()) {
    std::ofstream out(m_options.record_path);
    out << "# sculpt key script: TIME KEY down|up (TIME in simulated seconds); TIME end\n";
    out << "# recorded over " << w.step_count << " steps\n";
    for (const KeyEvent& e : m_log) out << key_script_line(e) << "  # step " << e.step << "\n";
    out << key_script_end_line(w.time) << "\n";
    if (!out) {
      std::fprintf(stderr, "error: cannot write the key record '%s'\n", m_options.record_path.c_str());
      status = 1;
    } else if (!m_options.quiet) {
      std::printf("keys recorded: %s (%zu events)\n", m_options.record_path.c_str(), m_log.size());
    }
  }
  if (!m_options.quiet) {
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
    }
    for (std::size_t m = 0; m < m_core.manipulators().size(); ++m) {
      const Manipulator& man = m_core.manipulators()[m];
      const Vec3 p = man.box(w).min + 0.5 * (man.box(w).max - man.box(w).min);
      const Vec3 f = m_core.force(static_cast<int>(m));
      std::printf("%s: centre %.5f %.5f %.5f m  force %.4f %.4f %.4f N\n", man.name().c_str(), p.x(),
                  p.y(), p.z(), f.x(), f.y(), f.z());
    }
    std::printf("connections: %u  components: %u\n", w.connections.size(), count_components(w));
    std::printf("state hash: %016llx\n", static_cast<unsigned long long>(state_hash(w)));
  }
  if (!m_options.state_out.empty()) {
    write_state_csv(w, m_options.state_out);
    if (!m_options.quiet) std::printf("state written to %s\n", m_options.state_out.c_str());
  }
  return status;
}

int LiveSession::run() {
  if (!m_options.window) {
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
  if (!m_options.quiet) std::printf("window: %dx%d, video driver %s\n", m_options.width, m_options.height,
                                    window->driver().c_str());
  std::fflush(stdout);
  std::thread sim([this] { sim_loop(); });
  window_loop(*window);
  m_quit = true;
  sim.join();
  window.reset();
  return finish(m_status);
}

}  // namespace

int run_session(World world, const SessionOptions& options, World* final_world) {
  LiveSession session(std::move(world), options);
  const int status = session.run();
  if (final_world) *final_world = session.world();
  return status;
}

}  // namespace sculpt
