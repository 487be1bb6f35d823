// Sessions (src/app/session.h): the core on the keys, the clock, the
// simulation thread, the view and the window loop.
#include "session.h"

#include "window.h"

#include <sculpt/draw_surface.h>
#include <sculpt/frame_recorder.h>
#include <sculpt/mesh_export.h>
#include <sculpt/output_file.h>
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
#include <sstream>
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
      return is_command(key);
  }
}

MoveFrame MoveFrame::of_view(double azimuth, double elevation) {
  Camera c;
  c.azimuth = azimuth;
  c.elevation = elevation;
  return MoveFrame{c.right(), c.up(), -c.forward()};
}

// --- SessionCore ----------------------------------------------------------------

namespace {

bool is_move_key(Key k) {
  return k == Key::kLeft || k == Key::kRight || k == Key::kUp || k == Key::kDown || k == Key::kPageUp ||
         k == Key::kPageDown;
}

// Rough bytes of a world's copy, for the undo budget.
std::size_t world_bytes(const World& w) {
  return std::size_t(w.objects.size()) * 160 + std::size_t(w.connections.size()) * 64 + 4096;
}

Box shifted(Box b, const Vec3& d) {
  b.min += d;
  b.max += d;
  return b;
}

// Gap between two boxes along axis a (negative: they overlap on that axis), m.
double gap(const Box& p, const Box& q, int a) {
  return std::max(q.min[a] - p.max[a], p.min[a] - q.max[a]);
}

bool overlap(const Box& p, const Box& q) { return gap(p, q, 0) < 0 && gap(p, q, 1) < 0 && gap(p, q, 2) < 0; }

}  // namespace

SessionCore::SessionCore(World world, int thread_count, PairSchedule schedule)
    : m_world(std::move(world)), m_stepper(thread_count, schedule) {
  m_manipulators = find_manipulators(m_world);
  m_scene_gravity = m_world.settings.gravity;
  m_gravity_on = m_scene_gravity.squaredNorm() > 0.0;
  m_smoothed.assign(m_manipulators.size(), Vec3::Zero());
  m_start = save();
}

SessionCore::Saved SessionCore::save() const { return Saved{m_world, m_manipulators, m_gravity_on}; }

void SessionCore::restore(Saved& saved) {
  // The clock runs on: time and step count stay, so a record's times never
  // go back; the state (what the hash covers) is the saved one.
  const double time = m_world.time;
  const std::uint64_t steps = m_world.step_count;
  m_world = saved.world;
  m_world.time = time;
  m_world.step_count = steps;
  m_world.point_springs.clear();
  m_manipulators = saved.manipulators;
  m_gravity_on = saved.gravity_on;
  m_grab_object = kNoIndex;
  m_grab_tool = -1;
  m_stepper.reset();
  std::fill(m_smoothed.begin(), m_smoothed.end(), Vec3::Zero());
  update_velocity();
}

void SessionCore::push_undo() {
  m_undo.push_back(save());
  m_redo.clear();
  std::size_t bytes = 0;
  for (const Saved& s : m_undo) bytes += world_bytes(s.world);
  std::size_t drop = 0;
  while (m_undo.size() - drop > 1 && (m_undo.size() - drop > kUndoLevels || bytes > kUndoBytes)) {
    bytes -= world_bytes(m_undo[drop].world);
    ++drop;
  }
  m_undo.erase(m_undo.begin(), m_undo.begin() + static_cast<std::ptrdiff_t>(drop));
}

void SessionCore::apply(const KeyEvent& e) {
  const Key key = e.key;
  if (!is_simulation_key(key)) return;
  char line[160];
  switch (key) {
    case Key::kUndo:
    case Key::kRedo: {
      std::vector<Saved>& from = key == Key::kUndo ? m_undo : m_redo;
      std::vector<Saved>& to = key == Key::kUndo ? m_redo : m_undo;
      if (from.empty()) {
        m_last_action = key == Key::kUndo ? "nothing to undo" : "nothing to redo";
        return;
      }
      to.push_back(save());
      Saved s = std::move(from.back());
      from.pop_back();
      restore(s);
      std::snprintf(line, sizeof line, "%s at t %.3f s (%zu undo, %zu redo left)",
                    key == Key::kUndo ? "undone" : "redone", m_world.time, m_undo.size(), m_redo.size());
      m_last_action = line;
      return;
    }
    case Key::kReset:
      push_undo();
      restore(m_start);
      std::snprintf(line, sizeof line, "reset to the scene's start at t %.3f s (undo goes back)", m_world.time);
      m_last_action = line;
      return;
    case Key::kView:
      m_frame = MoveFrame::of_view(e.values[0], e.values[1]);
      update_velocity();
      return;
    case Key::kSpeed:
      m_speed = e.values[0];
      update_velocity();
      return;
    case Key::kGrab: {
      const double object = e.values[0];
      if (object < 0.0 || object >= m_world.objects.size()) return;
      push_undo();
      m_grab_object = static_cast<Index>(object);
      m_grab_target = Vec3(e.values[1], e.values[2], e.values[3]);
      m_grab_tool = -1;
      const Index group = m_world.objects.group[m_grab_object];
      for (std::size_t m = 0; m < m_manipulators.size(); ++m) {
        if (m_manipulators[m].group() == group && group != kNoGroup) m_grab_tool = static_cast<int>(m);
      }
      if (m_grab_tool >= 0 && m_grab_tool != m_selected) {
        m_manipulators[static_cast<std::size_t>(m_selected)].set_velocity(m_world, Vec3::Zero());
        m_selected = m_grab_tool;
      }
      set_pick_springs();
      return;
    }
    case Key::kPull:
      if (m_grab_object == kNoIndex) return;
      m_grab_target = Vec3(e.values[0], e.values[1], e.values[2]);
      set_pick_springs();
      return;
    case Key::kRelease:
      m_grab_object = kNoIndex;
      m_grab_tool = -1;
      m_world.point_springs.clear();
      update_velocity();
      return;
    default:
      break;
  }
  const auto idx = static_cast<std::size_t>(key);
  if (e.down && is_move_key(key) && move_direction().squaredNorm() == 0.0) push_undo();  // a move begins
  if (e.down && (key == Key::kR || key == Key::kF || key == Key::kG)) push_undo();
  m_held[idx] = e.down;
  if (!e.down) {
    update_velocity();
    return;
  }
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

// The mouse spring: the grabbed object and the objects connected to it, each
// pulled toward the target plus its offset from the grabbed one, so the pull
// spreads over a small patch instead of tearing one sphere out. Stiffness and
// damping are bounded for the step in use (explicit forces).
void SessionCore::set_pick_springs() {
  m_world.point_springs.clear();
  if (m_grab_object == kNoIndex || m_grab_tool >= 0) return;  // a tool is moved, not pulled
  const ObjectStore& obj = m_world.objects;
  const ConnectionStore& con = m_world.connections;
  const Index o = m_grab_object;
  std::vector<Index> patch{o};
  double k_sum = 0.0;
  for (Index c = 0; c < con.size(); ++c) {
    if (con.a[c] != o && con.b[c] != o) continue;
    const Index other = con.a[c] == o ? con.b[c] : con.a[c];
    if (obj.inv_mass[other] > 0.0 && obj.group[other] == kNoGroup) patch.push_back(other);
    k_sum += con.stiffness[c];
  }
  const double dt = std::max(m_stepper.last_time_step(), 1e-6);
  for (const Index i : patch) {
    if (obj.inv_mass[i] <= 0.0) continue;
    const double m = 1.0 / obj.inv_mass[i];
    const double k = std::min(0.5 * k_sum / static_cast<double>(patch.size()), 0.5 * m / (dt * dt));
    const double c = std::min(2.0 * std::sqrt(k * m), 0.5 * m / dt);
    m_world.point_springs.push_back(PointSpring{i, m_grab_target + (obj.position[i] - obj.position[o]), k, c});
  }
}

Vec3 SessionCore::move_direction() const {
  const auto held = [&](Key k) { return m_held[static_cast<std::size_t>(k)] ? 1.0 : 0.0; };
  const Vec3 d = (held(Key::kRight) - held(Key::kLeft)) * m_frame.right +
                 (held(Key::kUp) - held(Key::kDown)) * m_frame.up +
                 (held(Key::kPageUp) - held(Key::kPageDown)) * m_frame.toward;
  return d;
}

double SessionCore::move_speed() const { return m_speed * (fast() ? kFastFactor : 1.0); }

void SessionCore::update_velocity() {
  if (m_manipulators.empty() || m_grab_tool >= 0) return;
  m_manipulators[static_cast<std::size_t>(m_selected)].set_velocity(m_world, move_speed() * move_direction());
}

Box SessionCore::tool_box(int m) const {
  Box b{Vec3::Constant(std::numeric_limits<double>::infinity()), Vec3::Constant(-std::numeric_limits<double>::infinity())};
  for (const Index i : m_manipulators[static_cast<std::size_t>(m)].members()) {
    const Vec3 r = Vec3::Constant(m_world.objects.radius[i]);
    b.min = b.min.cwiseMin(m_world.objects.position[i] - r);
    b.max = b.max.cwiseMax(m_world.objects.position[i] + r);
  }
  return b;
}

Vec3 SessionCore::tool_center(int m) const {
  const Box b = tool_box(m);
  return 0.5 * (b.min + b.max);
}

// Tools are kinematic, so nothing in the physics keeps two of them apart: a
// move that would make the selected tool's box overlap another's loses the
// components that would close the last gap between them (it slides along).
Vec3 SessionCore::allowed_velocity(const Vec3& wanted, double dt) const {
  Vec3 v = wanted;
  if (v.squaredNorm() == 0.0) return v;
  const Box box = tool_box(m_selected);
  const double margin = 0.5 * (box.max - box.min).minCoeff() * 0.05;
  for (int o = 0; o < static_cast<int>(m_manipulators.size()); ++o) {
    if (o == m_selected) continue;
    Box other = tool_box(o);
    other.min -= Vec3::Constant(margin);
    other.max += Vec3::Constant(margin);
    if (overlap(box, other) || !overlap(shifted(box, v * dt), other)) continue;
    for (int a = 0; a < 3; ++a) {
      Vec3 along = Vec3::Zero();
      along[a] = v[a] * dt;
      if (gap(box, other, a) >= 0.0 && gap(shifted(box, along), other, a) < 0.0) v[a] = 0.0;
    }
  }
  return v;
}

StepStatus SessionCore::step() {
  const double dt = m_stepper.time_step(m_world);
  if (!m_manipulators.empty()) {
    Manipulator& tool = m_manipulators[static_cast<std::size_t>(m_selected)];
    Vec3 wanted = Vec3::Zero();
    if (m_grab_tool >= 0) {
      // Dragged by the mouse: toward the cursor in 0.1 s, at most 0.5 m/s.
      wanted = (m_grab_target - m_world.objects.position[m_grab_object]) / 0.1;
      if (wanted.norm() > 0.5) wanted *= 0.5 / wanted.norm();
    } else {
      wanted = move_speed() * move_direction();
    }
    const Vec3 v = allowed_velocity(wanted, dt);
    m_blocked = v != wanted;
    if (v != tool.velocity()) tool.set_velocity(m_world, v);
  }
  // Tools stop on the floor (the material is held by it through the stepper).
  for (const Manipulator& m : m_manipulators) m.keep_above_floor(m_world, dt);
  const StepStatus status = m_stepper.step(m_world);
  const double alpha = dt / (kForceSmoothing + dt);
  for (std::size_t m = 0; m < m_smoothed.size(); ++m) {
    m_smoothed[m] += alpha * (force(static_cast<int>(m)) - m_smoothed[m]);
  }
  return status;
}

Vec3 SessionCore::force(int m) const {
  return m_manipulators[static_cast<std::size_t>(m)].contact_force(m_stepper.contact_forces());
}

Vec3 SessionCore::smoothed_force(int m) const { return m_smoothed[static_cast<std::size_t>(m)]; }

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
      "1 2 3          select tool 1, 2, 3 (or click a tool)",
      "Left Right     move it left / right on screen",
      "Up Down        up / down on screen",
      "PgUp PgDn      toward / away from the camera",
      "Shift (held)   five times faster",
      "Ctrl+Z         undo; Ctrl+Y or Ctrl+Shift+Z redo; Home: back to the start",
      "R              re-normalize: rest lengths := current lengths",
      "F              fix / free the material inside the selected block",
      "G              gravity on / off",
      "M              colouring: material, strain, load",
      "Space          pause / resume",
      "P              save the frame as PNG",
      "E              export the surface (.obj: the skin, or the imported mesh's)",
      "V              draw the material as skin, spheres or both, in turn",
      "K              save the whole state (.state; continue with --load)",
      "T              write a VTK frame (ParaView; into --vtk DIR or sculpt-vtk/)",
      "left drag      on material or a tool: pull it; elsewhere: orbit",
      "right drag     orbit the camera; wheel: zoom",
      "A D W S        orbit the camera; + - zoom; C reset the view",
      "H              show / hide this key map",
      "Esc            quit",
  };
}

bool View::handle_key(Key key, bool down) {
  if (!down) return key == Key::kA || key == Key::kD || key == Key::kW || key == Key::kS ||
                    key == Key::kPlus || key == Key::kMinus || key == Key::kC || key == Key::kH ||
                    key == Key::kM || key == Key::kV;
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
    case Key::kM:
      m_color_mode = m_color_mode == ColorMode::kMaterial ? ColorMode::kStrain
                     : m_color_mode == ColorMode::kStrain ? ColorMode::kLoad
                                                          : ColorMode::kMaterial;
      return true;
    case Key::kV:
      m_draw.look = m_draw.look == MaterialLook::kSkin      ? MaterialLook::kSpheres
                    : m_draw.look == MaterialLook::kSpheres ? MaterialLook::kBoth
                                                            : MaterialLook::kSkin;
      return true;
    default: return false;
  }
}

void View::set_draw(const MaterialDrawOptions& draw, bool async) {
  m_draw = draw;
  m_async_skin = async;
}

void View::drag(double dx, double dy) { m_camera.orbit(-0.01 * dx, 0.01 * dy); }

void View::wheel(double clicks) { m_camera.zoom(std::pow(1.1, clicks)); }

void View::resize(int width, int height) {
  m_width = std::clamp(width, 1, kMaxImageSize);
  m_height = std::clamp(height, 1, kMaxImageSize);
  if (m_renderer) m_renderer->resize(m_width, m_height);
}

Index View::pick(const World& world, double x, double y, Vec3& hit) const {
  const Vec3 eye = m_camera.eye();
  const Vec3 dir = m_camera.pixel_ray(x, y, m_width, m_height);
  const ObjectStore& o = world.objects;
  Index best = kNoIndex;
  double best_t = std::numeric_limits<double>::infinity();
  for (Index i = 0; i < o.size(); ++i) {
    const Vec3 c = o.position[i] - eye;
    const double along = c.dot(dir);
    const double h = o.radius[i] * o.radius[i] - (c - along * dir).squaredNorm();
    if (h < 0.0) continue;
    const double t = along - std::sqrt(h);
    if (t > 0.0 && t < best_t) {
      best_t = t;
      best = i;
    }
  }
  if (best != kNoIndex) hit = eye + best_t * dir;
  return best;
}

Vec3 View::point_on_view_plane(double x, double y, const Vec3& through) const {
  const Vec3 eye = m_camera.eye();
  const Vec3 dir = m_camera.pixel_ray(x, y, m_width, m_height);
  const Vec3 n = m_camera.forward();
  const double denom = dir.dot(n);
  if (std::abs(denom) < 1e-9) return through;
  return eye + ((through - eye).dot(n) / denom) * dir;
}

namespace {

using Rgba = std::array<std::uint8_t, 4>;
constexpr Rgba kSelect{250, 215, 60, 255};     // sRGB, the selected tool
constexpr Rgba kArrow{255, 70, 60, 255};
constexpr Rgba kContact{255, 140, 0, 255};

Eigen::Vector2f pixel_of(const Camera& camera, const Vec3& p, int w, int h, bool& ok) {
  const std::optional<PixelPoint> q = camera.project(p, w, h);
  ok = q.has_value();
  return q ? Eigen::Vector2f(static_cast<float>(q->x), static_cast<float>(q->y)) : Eigen::Vector2f::Zero();
}

}  // namespace

// The tools' cues, over everything: the selected tool's outline (seen through
// the material), its drop line to the ground, the contact patches, each
// tool's smoothed force as an arrow with its value, the mouse spring, and the
// axis gizmo.
void View::draw_tools(const SessionFrame& f) {
  const int w = m_width, h = m_height;
  const float px = std::max(1.0f, std::round(h / 360.0f));  // line width unit
  std::vector<DrawOverlayVertex>& ov = m_scene.overlay;
  const World& world = f.world;
  const std::size_t prefix = std::string(kManipulatorPrefix).size();
  std::vector<std::string> sorted;
  for (const std::string& g : world.group_names) {
    if (g.compare(0, prefix, kManipulatorPrefix) == 0) sorted.push_back(g);
  }
  std::sort(sorted.begin(), sorted.end());
  std::vector<Index> tool_of_group(world.group_names.size(), kNoIndex);
  for (std::size_t g = 0; g < world.group_names.size(); ++g) {
    const auto it = std::find(sorted.begin(), sorted.end(), world.group_names[g]);
    if (it != sorted.end()) tool_of_group[g] = static_cast<Index>(it - sorted.begin());
  }
  bool ok = false, ok2 = false;
  for (DrawBox& box : m_scene.boxes) {
    if (box.group >= tool_of_group.size() || tool_of_group[box.group] == kNoIndex) continue;
    const std::size_t m = tool_of_group[box.group];
    const bool selected = static_cast<int>(m) == f.selected;
    if (selected) {
      box.color = Eigen::Vector3f(0.95f, 0.72f, 0.1f);
      // Outline: the 12 edges, drawn over the material so a hidden tool shows.
      Vec3 corner[8];
      Eigen::Vector2f q[8];
      bool all = true;
      for (int k = 0; k < 8; ++k) {
        Eigen::Vector3f c = box.center;
        for (int a = 0; a < 3; ++a) c += box.axes.col(a) * (((k >> a) & 1) ? box.half_extent[a] : -box.half_extent[a]);
        corner[k] = c.cast<double>();
        q[k] = pixel_of(m_camera, corner[k], w, h, ok);
        all = all && ok;
      }
      if (all) {
        for (int k = 0; k < 8; ++k) {
          for (int a = 0; a < 3; ++a) {
            const int j = k | (1 << a);
            if (j != k) overlay_line(ov, q[k], q[j], 2.0f * px, kSelect);
          }
        }
      }
      // Drop line to the ground under the tool's centre.
      const Vec3 c = box.center.cast<double>();
      const Vec3 ground(c.x(), c.y(), m_scene.ground.z);
      const Eigen::Vector2f a = pixel_of(m_camera, c, w, h, ok), b = pixel_of(m_camera, ground, w, h, ok2);
      if (ok && ok2) {
        const Eigen::Vector2f d = b - a;
        const int dashes = 12;
        for (int k = 0; k < dashes; k += 2) {
          overlay_line(ov, a + d * (float(k) / dashes), a + d * (float(k + 1) / dashes), px, Rgba{250, 215, 60, 160});
        }
        overlay_rect(ov, b - Eigen::Vector2f(3 * px, 1 * px), b + Eigen::Vector2f(3 * px, 1 * px), Rgba{250, 215, 60, 200});
      }
    }
    // The felt force: an arrow whose length grows with the square root of |F|
    // (0.1 N and 10 N both readable), the value at its tip.
    if (m < f.smoothed.size()) {
      const Vec3 F = f.smoothed[m];
      const double n = F.norm();
      if (n > 0.005) {
        const Eigen::Vector2f a = pixel_of(m_camera, box.center.cast<double>(), w, h, ok);
        const Eigen::Vector2f b = pixel_of(m_camera, box.center.cast<double>() + 0.01 * F / n, w, h, ok2);
        if (ok && ok2 && (b - a).norm() > 0.5f) {
          const float len = std::min(45.0f * px * static_cast<float>(std::sqrt(n)), 160.0f * px);
          const Eigen::Vector2f tip = a + (b - a).normalized() * std::max(len, 12.0f * px);
          overlay_arrow(ov, a, tip, 2.5f * px, 9.0f * px, kArrow);
          char text[32];
          std::snprintf(text, sizeof text, "%.2f N", n);
          m_scene.labels.push_back(DrawLabel{tip + Eigen::Vector2f(4 * px, -4 * px), text, Rgba{255, 235, 225, 255}});
        }
      }
    }
  }
  // Contact patches: where a tool's sphere touches the material.
  const ConnectionStore& con = world.connections;
  const ObjectStore& obj = world.objects;
  for (Index c = 0; c < con.size(); ++c) {
    if (con.kind[c] != ConnectionKind::kContact) continue;
    const Index ga = obj.group[con.a[c]], gb = obj.group[con.b[c]];
    const bool ta = ga < tool_of_group.size() && tool_of_group[ga] != kNoIndex;
    const bool tb = gb < tool_of_group.size() && tool_of_group[gb] != kNoIndex;
    if (ta == tb) continue;
    const Index material = ta ? con.b[c] : con.a[c], tool = ta ? con.a[c] : con.b[c];
    const Vec3 d = (obj.position[tool] - obj.position[material]).normalized();
    const Eigen::Vector2f p = pixel_of(m_camera, obj.position[material] + obj.radius[material] * d, w, h, ok);
    if (ok) overlay_rect(ov, p - Eigen::Vector2f(2 * px, 2 * px), p + Eigen::Vector2f(2 * px, 2 * px), kContact);
  }
  // The mouse spring.
  if (f.grabbed != kNoIndex && f.grabbed < obj.size()) {
    const Eigen::Vector2f a = pixel_of(m_camera, obj.position[f.grabbed], w, h, ok);
    const Eigen::Vector2f b = pixel_of(m_camera, f.grab_target, w, h, ok2);
    if (ok && ok2) {
      overlay_line(ov, a, b, 1.5f * px, Rgba{120, 220, 255, 255});
      overlay_rect(ov, b - Eigen::Vector2f(3 * px, 3 * px), b + Eigen::Vector2f(3 * px, 3 * px), Rgba{120, 220, 255, 255});
    }
  }
  // Axis gizmo, bottom left: the world axes as seen from here.
  const Eigen::Vector2f origin(40.0f * px, h - 40.0f * px);
  const Rgba axis_color[3] = {{235, 80, 70, 255}, {90, 210, 90, 255}, {90, 140, 255, 255}};
  const char* axis_name[3] = {"x", "y", "z"};
  for (int a = 0; a < 3; ++a) {
    const Vec3 e = Vec3::Unit(a);
    const Eigen::Vector2f d(static_cast<float>(e.dot(m_camera.right())), static_cast<float>(-e.dot(m_camera.up())));
    const Eigen::Vector2f tip = origin + 28.0f * px * d;
    overlay_arrow(ov, origin, tip, 2.0f * px, 6.0f * px, axis_color[a]);
    m_scene.labels.push_back(DrawLabel{tip + 4.0f * px * d + Eigen::Vector2f(-2 * px, -4 * px), axis_name[a], axis_color[a]});
  }
  append_color_legend(m_scene, SceneOptions{m_color_mode}, w, h);
}

const Image& View::render(const SessionFrame& f, double update_hz) {
  const auto t0 = std::chrono::steady_clock::now();
  if (!m_renderer) m_renderer = std::make_unique<Renderer>(m_width, m_height);
  SceneOptions options;
  options.color_mode = m_color_mode;
  options.material_spheres = draws_material_spheres(m_draw);
  options.supersample = window_supersample(m_draw);
  OverlayInfo info;
  info.real_time = f.real_time;
  info.sim_real_ratio = f.ratio;
  info.steps_per_second = f.steps_per_second;
  info.frames_per_second = update_hz;
  // The material's surface: imported meshes' own, deformed with it, or the skin.
  const std::vector<Surface> none;
  const std::vector<Surface>& surfaces = m_surfaces ? *m_surfaces : none;
  if (m_draw.look == MaterialLook::kSpheres) {
    m_scene.meshes.clear();
  } else if (!uses_skin(m_draw, surfaces)) {
    m_scene.meshes.resize(surfaces.size());
    for (std::size_t i = 0; i < surfaces.size(); ++i) surface_draw_mesh(f.world, surfaces[i], m_deformer, m_scene.meshes[i]);
  } else if (!m_async_skin) {
    skin_draw_meshes(f.world, build_skin(f.world, m_draw.skin), m_scene.meshes);
  } else {
    // The skin's thread builds from the newest state while this frame shows
    // the last one finished; until the first is, the spheres stand in.
    if (!m_skin) m_skin = std::make_unique<SkinWorker>();
    m_skin->take(m_skin_meshes);
    m_skin->submit(f.world, m_draw.skin);
    m_scene.meshes = m_skin_meshes;
    if (m_skin_meshes.empty()) options.material_spheres = true;
  }
  m_builder.build(f.world, options, &info, m_scene, m_fitted);
  if (!m_fitted) {
    m_camera = fit_camera(m_scene.bounds, static_cast<double>(m_width) / m_height);
    m_fitted = true;
  }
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
  // The selected tool: where it is and how it moves.
  for (std::size_t m = 0; m < f.forces.size(); ++m) {
    const Vec3 F = m < f.smoothed.size() ? f.smoothed[m] : f.forces[m];
    std::snprintf(line, sizeof line, "%c %zu: force %.3f N  (%.2f %.2f %.2f)%s",
                  static_cast<int>(m) == f.selected ? '>' : ' ', m + 1, F.norm(), F.x(), F.y(), F.z(),
                  f.held[m] ? "  holds material" : "");
    lines.emplace_back(line);
  }
  if (f.selected >= 0 && static_cast<std::size_t>(f.selected) < f.centers.size()) {
    const Vec3& c = f.centers[static_cast<std::size_t>(f.selected)];
    if (f.move_direction.squaredNorm() > 0.0) {
      std::snprintf(line, sizeof line, "tool %d at %.4f %.4f %.4f m   moving %.1f cm/s%s", f.selected + 1, c.x(),
                    c.y(), c.z(), 100.0 * f.move_speed * f.move_direction.norm(), f.blocked ? "  BLOCKED by a tool" : "");
    } else {
      std::snprintf(line, sizeof line, "tool %d at %.4f %.4f %.4f m", f.selected + 1, c.x(), c.y(), c.z());
    }
    lines.emplace_back(line);
  }
  std::snprintf(line, sizeof line, "colour: %s (M)   undo %zu  redo %zu",
                m_color_mode == ColorMode::kMaterial ? "material" : m_color_mode == ColorMode::kStrain ? "strain" : "load",
                f.undo_levels, f.redo_levels);
  lines.emplace_back(line);
  if (!f.action.empty()) lines.push_back(f.action);
  if (m_help) {
    lines.emplace_back("keys:");
    for (const std::string& k : key_map()) lines.push_back("  " + k);
  } else {
    lines.emplace_back("H: keys");
  }
  m_scene.text.insert(m_scene.text.end(), lines.begin(), lines.end());
  draw_tools(f);
  const Image& image = m_renderer->render(m_scene, m_camera);
  m_frame_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return image;
}

// --- LiveSession ------------------------------------------------------------------

namespace {

using Clock = std::chrono::steady_clock;

// Key order of the manipulator of rigid group `group` (find_manipulators: by name), or -1.
int tool_of(const World& world, Index group) {
  if (group >= world.group_names.size()) return -1;
  std::vector<std::string> tools;
  for (const std::string& n : world.group_names) {
    if (n.rfind(kManipulatorPrefix, 0) == 0) tools.push_back(n);
  }
  std::sort(tools.begin(), tools.end());
  const auto it = std::find(tools.begin(), tools.end(), world.group_names[group]);
  return it == tools.end() ? -1 : static_cast<int>(it - tools.begin());
}

class LiveSession {
 public:
  LiveSession(World world, const SessionOptions& options)
      : m_options(options), m_core(std::move(world), options.threads, options.schedule), m_clock(options.ratio > 0 ? options.ratio : 1.0) {
    m_start = Clock::now();
    m_recent_ratio.window = 0.3;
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
  void pace_tools(double now);
  void fill(SessionFrame& f);
  void window_loop(Window& window);
  void render_loop(View& view);
  void save_shot(const Image& image);
  // --frames: a frame every m_frame_every steps, rendered on the simulation thread.
  void record_frame();
  std::unique_ptr<FrameRecorder> m_recorder;
  long long m_frame_every = 1;
  std::uint64_t m_first_step = 0;
  SurfaceDeformer m_frame_deformer;
  // E and K: write the deformed surface (or the objects) and the state.
  void export_now(const World& world);
  void save_now(const World& world, double time_step);
  // --log, --vtk and T (SessionOptions::observer), always on the simulation thread.
  bool observe_start();
  void vtk_frame_now();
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
  // The render thread's snapshot and view, and the image it hands the window.
  std::mutex m_view_mutex;
  SessionFrame m_front;
  bool m_have_frame = false;
  std::mutex m_present_mutex;
  Image m_present;
  bool m_present_fresh = false;
  // Tool speed in real seconds (pace_tools): the distance asked for and moved
  // since the move began, and the ratio achieved lately.
  bool m_moving = false;
  double m_move_wall = 0.0, m_move_sim = 0.0;
  double m_asked = 0.0, m_moved = 0.0;
  Vec3 m_move_from = Vec3::Zero();
  RateMeter m_recent_ratio;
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
  // Headless: camera keys and P act here, at this step.
  if (!m_headless_view) {
    m_headless_view = std::make_unique<View>(m_options.width, m_options.height);
    m_headless_view->set_surfaces(&m_options.surfaces);
    m_headless_view->set_color_mode(m_options.color_mode);
    m_headless_view->set_draw(m_options.draw, false);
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
  if (m_core.step() == StepStatus::kOk) {
    if (m_recorder && (m_core.world().step_count - m_first_step) % m_frame_every == 0) record_frame();
    if (m_options.observer) {
      try {
        m_options.observer->after_step(m_core.world(), m_core.stepper());
      } catch (const InputError& e) {
        m_error = std::string("error: ") + e.what();
        m_status = 1;
        m_quit = true;
        return false;
      }
    }
    return true;
  }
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
    pace_tools(now);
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
    m_recent_ratio.add(now, m_core.world().time - sim_before);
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
  if (change > (m_moving ? 0.01 : 0.1)) {
    KeyEvent e{0.0, Key::kSpeed, true};
    e.values[0] = sim_speed;
    deliver(e);
  }
}

void LiveSession::record_frame() {
  OverlayInfo info;
  info.real_time = wall();
  info.sim_real_ratio = m_sim_rate.rate(info.real_time);
  info.steps_per_second = m_step_rate.rate(info.real_time);
  if (!m_options.surfaces.empty()) {
    std::vector<DrawMesh> meshes(m_options.surfaces.size());
    for (std::size_t i = 0; i < meshes.size(); ++i) {
      surface_draw_mesh(m_core.world(), m_options.surfaces[i], m_frame_deformer, meshes[i]);
    }
    m_recorder->set_meshes(std::move(meshes));
  }
  try {
    m_recorder->record(m_core.world(), info);
  } catch (const InputError& e) {
    m_error = std::string("error: ") + e.what();
    m_status = 1;
    m_quit = true;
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
  const bool skin = uses_skin(m_options.draw, m_options.surfaces);
  std::snprintf(path, sizeof path, "%s-%03d.obj", m_options.export_prefix.c_str(), m_exports++);
  try {
    if (skin) {
      export_mesh(build_skin(world, m_options.draw.skin).mesh, path);
    } else {
      export_surface(world, m_options.surfaces.front(), path);
    }
    if (!m_options.quiet) {
      std::printf("%s written: %s (t %.4f s)\n", skin ? "skin" : "surface", path, world.time);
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

bool LiveSession::observe_start() {
  if (!m_options.observer) return true;
  try {
    m_options.observer->start(m_core.world(), m_core.stepper(), m_core.time_step());
    return true;
  } catch (const InputError& e) {
    m_error = std::string("error: ") + e.what();
    m_status = 1;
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

// The window thread only polls input and presents finished images, so a key
// reaches the simulation within a few milliseconds however long a frame
// takes to draw; a render thread of its own (with its own OSMesa context)
// draws the newest snapshot. The view (camera, colouring) and the snapshot
// it drew are shared under m_view_mutex: the render thread holds it while
// drawing, the window thread while the mouse picks or orbits.
void LiveSession::render_loop(View& view) {
  SessionFrame front_local;
  std::vector<KeyEvent> view_events;
  RateMeter updates;
  std::uint64_t shown_serial = 0;
  bool shot_pending = false;
  const double period = 1.0 / std::max(1.0, m_options.max_frames_per_second);
  while (!m_quit) {
    const double t0 = wall();
    {
      std::lock_guard<std::mutex> view_lock(m_view_mutex);
      {
        std::lock_guard<std::mutex> lock(m_frame_mutex);
        if (m_fresh) {
          std::swap(m_front, m_middle);
          m_fresh = false;
          m_have_frame = true;
        }
        view_events.swap(m_view_out);
      }
      for (const KeyEvent& e : view_events) {
        if (e.key == Key::kP && e.down) {
          shot_pending = true;
        } else if (e.key == Key::kE && e.down) {
          if (m_have_frame) export_now(m_front.world);
        } else if (e.key == Key::kK && e.down) {
          if (m_have_frame) save_now(m_front.world, m_front.time_step);
        } else {
          view.handle_key(e.key, e.down);
        }
      }
      view_events.clear();
      if (m_have_frame) {
        if (m_front.serial != shown_serial) {
          updates.add(wall(), 1.0);
          shown_serial = m_front.serial;
          ++m_updates_shown;
        }
        try {
          const double f0 = wall();
          const Image& image = view.render(m_front, updates.rate(wall()));
          {
            std::lock_guard<std::mutex> lock(m_present_mutex);
            m_present = image;
            m_present_fresh = true;
          }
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
    }
    const double spent = wall() - t0;
    if (spent < period) std::this_thread::sleep_for(std::chrono::duration<double>(period - spent));
  }
}

void LiveSession::window_loop(Window& window) {
  View view(m_options.width, m_options.height);
  view.set_surfaces(&m_options.surfaces);
  view.set_color_mode(m_options.color_mode);
  view.set_draw(m_options.draw, true);
  std::vector<WindowEvent> events;
  const auto send = [this](const KeyEvent& e) {
    std::lock_guard<std::mutex> lock(m_in_mutex);
    m_in.push_back(e);
    m_has_in = true;
  };
  // The mouse: a left press on an object picks it; dragged more than a few
  // pixels it becomes a grab (a spring to the cursor, or the tool follows);
  // released without a drag on a tool, it selects the tool. A left press on
  // nothing, or a right drag, orbits the camera. Live sessions only: a
  // script plays its own grabs.
  enum class Drag { kNone, kCamera, kPending, kGrab } drag = Drag::kNone;
  Index picked = kNoIndex;
  Vec3 hit = Vec3::Zero(), picked_center = Vec3::Zero();
  double press_x = 0.0, press_y = 0.0;
  const auto mouse = [&](const WindowEvent& e) {
    std::lock_guard<std::mutex> view_lock(m_view_mutex);
    const SessionFrame& front = m_front;
    const double sx = e.width > 0 ? static_cast<double>(view.width()) / e.width : 1.0;
    const double sy = e.height > 0 ? static_cast<double>(view.height()) / e.height : 1.0;
    const double x = e.x * sx, y = e.y * sy;
    if (e.type == WindowEvent::Type::kMouseDown) {
      drag = Drag::kCamera;
      if (e.button == 1 && m_have_frame && !m_options.script) {
        picked = view.pick(front.world, x, y, hit);
        const bool movable = picked != kNoIndex && (front.world.objects.inv_mass[picked] > 0.0 ||
                                                    front.world.objects.group[picked] != kNoGroup);
        if (movable) {
          drag = Drag::kPending;
          picked_center = front.world.objects.position[picked];
          press_x = x;
          press_y = y;
        }
      }
    } else if (e.type == WindowEvent::Type::kMouseUp) {
      if (drag == Drag::kGrab) send(KeyEvent{0.0, Key::kRelease, true});
      if (drag == Drag::kPending) {
        // A click on a tool selects it.
        const int m = tool_of(front.world, front.world.objects.group[picked]);
        if (m >= 0 && m < 3) {
          const Key k = static_cast<Key>(static_cast<int>(Key::k1) + m);
          send(KeyEvent{0.0, k, true});
          send(KeyEvent{0.0, k, false});
        }
      }
      drag = Drag::kNone;
    } else if (drag == Drag::kCamera || (e.button & 4)) {
      view.drag(e.dx, e.dy);
    } else if (drag == Drag::kPending && std::hypot(x - press_x, y - press_y) > 3.0) {
      KeyEvent g{0.0, Key::kGrab, true};
      g.values = {static_cast<double>(picked), picked_center.x(), picked_center.y(), picked_center.z()};
      send(g);
      drag = Drag::kGrab;
    }
    if (drag == Drag::kGrab && e.type == WindowEvent::Type::kMouseMove) {
      const Vec3 target = picked_center + (view.point_on_view_plane(x, y, hit) - hit);
      KeyEvent p{0.0, Key::kPull, true};
      p.values = {target.x(), target.y(), target.z(), 0.0};
      send(p);
    }
  };
  // The arrows move in the view: the camera's angles go to the simulation as
  // `view` commands (recorded) whenever they change. Not while a script plays.
  double sent_azimuth = std::numeric_limits<double>::quiet_NaN(), sent_elevation = sent_azimuth;
  m_window_start = wall();
  std::thread render([&] { render_loop(view); });
  while (!m_quit) {
    events.clear();
    window.poll(events);
    for (const WindowEvent& e : events) {
      switch (e.type) {
        case WindowEvent::Type::kQuit:
          m_quit = true;
          break;
        case WindowEvent::Type::kKey:
          send(KeyEvent{0.0, e.key, e.down});
          break;
        case WindowEvent::Type::kMouseDown:
        case WindowEvent::Type::kMouseUp:
        case WindowEvent::Type::kMouseMove:
          mouse(e);
          break;
        case WindowEvent::Type::kWheel: {
          std::lock_guard<std::mutex> view_lock(m_view_mutex);
          view.wheel(e.dx);
          break;
        }
        case WindowEvent::Type::kResize:
          break;
      }
    }
    if (!m_options.script) {
      double azimuth, elevation;
      {
        std::lock_guard<std::mutex> view_lock(m_view_mutex);
        azimuth = view.camera().azimuth;
        elevation = view.camera().elevation;
      }
      if (azimuth != sent_azimuth || elevation != sent_elevation) {
        sent_azimuth = azimuth;
        sent_elevation = elevation;
        KeyEvent v{0.0, Key::kView, true};
        v.values = {azimuth, elevation, 0.0, 0.0};
        send(v);
      }
    }
    {
      std::lock_guard<std::mutex> lock(m_present_mutex);
      if (m_present_fresh) {
        window.present(m_present);
        m_present_fresh = false;
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  render.join();
  m_window_end = wall();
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
  if (!m_options.record_path.empty()) {
    std::ostringstream out;
    out << "# sculpt key script: TIME KEY down|up (TIME in simulated seconds); TIME end\n";
    out << "# recorded over " << w.step_count << " steps\n";
    for (const KeyEvent& e : m_log) out << key_script_line(e) << "  # step " << e.step << "\n";
    out << key_script_end_line(w.time) << "\n";
    try {
      write_output_file(m_options.record_path, out.str(), "key record");  // checked after close
      if (!m_options.quiet) {
        std::printf("keys recorded: %s (%zu events)\n", m_options.record_path.c_str(), m_log.size());
      }
    } catch (const InputError& e) {
      std::fprintf(stderr, "error: %s\n", e.what());
      status = 1;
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
      const Vec3 fs = m_core.smoothed_force(static_cast<int>(m));
      std::printf("%s: centre %.5f %.5f %.5f m  force %.4f %.4f %.4f N (last step; over %.1f s: %.4f %.4f %.4f N)\n",
                  man.name().c_str(), p.x(), p.y(), p.z(), f.x(), f.y(), f.z(), kForceSmoothing, fs.x(), fs.y(),
                  fs.z());
    }
    std::printf("connections: %u  components: %u\n", w.connections.size(), count_components(w));
    std::printf("state hash: %016llx\n", static_cast<unsigned long long>(state_hash(w)));
  }
  // The run's outputs: frames, the end state CSV, --export/--export-points/--save.
  try {
    if (m_recorder) {
      m_recorder->finish();
      if (!m_options.quiet) {
        std::printf("frames: %lld written to %s (every %lld steps, %dx%d)\n", m_recorder->frames(),
                    m_options.frames_dir.c_str(), m_frame_every, m_options.frame_width, m_options.frame_height);
      }
    }
    if (!m_options.state_out.empty()) {
      write_state_csv(w, m_options.state_out);
      if (!m_options.quiet) std::printf("state written to %s\n", m_options.state_out.c_str());
    }
    if (m_options.at_end) m_options.at_end(w, m_options.surfaces, m_core.stepper().last_time_step());
  } catch (const InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    status = 1;
  }
  return status;
}

int LiveSession::run() {
  if (!m_options.frames_dir.empty()) {
    FrameRecorderOptions fo;
    fo.directory = m_options.frames_dir;
    fo.width = m_options.frame_width;
    fo.height = m_options.frame_height;
    fo.scene.color_mode = m_options.color_mode;
    fo.scene.supersample = picture_supersample(m_options.draw);
    m_recorder = std::make_unique<FrameRecorder>(fo);  // throws InputError, RenderError
    m_frame_every = m_options.frames_every > 0
                        ? m_options.frames_every
                        : std::max<long long>(1, std::llround(1.0 / (30.0 * m_core.time_step())));
    m_first_step = m_core.world().step_count;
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
  if (!m_options.quiet) std::printf("window: %dx%d, video driver %s\n", m_options.width, m_options.height,
                                    window->driver().c_str());
  std::fflush(stdout);
  if (!observe_start()) return finish(m_status);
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
