// The session's state between steps (SessionCore, session_core.h): keys and
// commands applied to the world and its tools, the undo and redo states, the
// step with the tools' readouts.
#include "session_core.h"

#include <sculpt/camera.h>
#include <sculpt/solids.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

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
  start();
}

SessionCore::SessionCore(World world, WorkerPool& pool, PairSchedule schedule)
    : m_world(std::move(world)), m_stepper(pool, schedule) {
  start();
}

void SessionCore::start() {
  m_manipulators = find_manipulators(m_world);
  find_box_groups(m_world, m_box_groups);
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

// Tools are kinematic, so nothing in the physics keeps them out of each
// other or the wall: a move that would make the selected tool's box overlap
// another tool's box or a solid's (solids.h: the wall) loses the components
// that would close the last gap between them (it slides along).
Vec3 SessionCore::allowed_velocity(const Vec3& wanted, double dt) const {
  Vec3 v = wanted;
  if (v.squaredNorm() == 0.0) return v;
  const Box box = tool_box(m_selected);
  const double margin = 0.5 * (box.max - box.min).minCoeff() * 0.05;
  m_obstacles.clear();
  for (int o = 0; o < static_cast<int>(m_manipulators.size()); ++o) {
    if (o != m_selected) m_obstacles.push_back(tool_box(o));
  }
  find_solids(m_world, m_box_groups, m_solids, m_solid_scratch);
  for (const Solid& solid : m_solids) {
    bool tool = false;
    for (const Manipulator& m : m_manipulators) tool = tool || m.group() == solid.group;
    if (!tool) m_obstacles.push_back(solid.box);
  }
  for (Box other : m_obstacles) {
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
  return m_manipulators[static_cast<std::size_t>(m)].contact_force(m_stepper);
}

Vec3 SessionCore::smoothed_force(int m) const { return m_smoothed[static_cast<std::size_t>(m)]; }

}  // namespace sculpt
