// The simulation side of a session (session_core.cpp): the world, its
// stepper and the manipulators on the keyboard. Key events and commands are
// applied only between steps and no clock is read here, so the same events
// at the same steps give bit-identical results on any number of threads.
#pragma once

#include <sculpt/key_script.h>
#include <sculpt/manipulator.h>
#include <sculpt/pair_search.h>
#include <sculpt/solids.h>
#include <sculpt/stepper.h>
#include <sculpt/types.h>
#include <sculpt/world.h>
#include <sculpt/worker_pool.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace sculpt {

/// Speed of a manipulator while a move key is held, m per real second (what
/// the user sees); in a script without `speed` lines, m per simulated second.
inline constexpr double kManipulatorSpeed = 0.02;
/// Speed factor while Shift is held.
inline constexpr double kFastFactor = 5.0;
/// Time over which the felt force is averaged, simulated s.
inline constexpr double kForceSmoothing = 0.1;
/// Undo keeps at most this many states, and at most kUndoBytes of them.
inline constexpr std::size_t kUndoLevels = 64;
inline constexpr std::size_t kUndoBytes = std::size_t(512) << 20;  ///< bytes

/// True for the keys and commands that change the world (select, move, Shift,
/// R, F, G, undo, redo, reset, view, speed, grab, pull, release); the others
/// only change the view or the session (pause, PNG, help, quit, camera, colours).
bool is_simulation_key(Key key);

/// The directions the arrow keys move a tool in for a view at these angles
/// (radians, as Camera): right on screen, up on screen, toward the eye.
struct MoveFrame {
  Vec3 right = Vec3::UnitX(), up = Vec3::UnitY(), toward = Vec3::UnitZ();  ///< unit vectors
  /// The frame of a camera at azimuth, elevation (rad).
  static MoveFrame of_view(double azimuth, double elevation);
};

/// The simulation side of a session: deterministic given its key events.
class SessionCore {
 public:
  /// Takes the world; finds its manipulators (find_manipulators); thread_count workers.
  SessionCore(World world, int thread_count = 1, PairSchedule schedule = PairSchedule::kPartitioned);
  /// The same with the stepper on `pool`, which the caller owns (it must
  /// outlive the core and run nothing else while the core steps).
  SessionCore(World world, WorkerPool& pool, PairSchedule schedule = PairSchedule::kPartitioned);

  /// Applies a key event or command now, between steps (view keys are ignored).
  void apply(const KeyEvent& event);
  /// Applies a key going down or up (a command when `key` is one, with no numbers).
  void apply(Key key, bool down) { apply(KeyEvent{0.0, key, down}); }
  /// One step of the world.
  StepStatus step();
  /// The step length in use, s.
  double time_step() { return m_stepper.time_step(m_world); }

  /// The world.
  World& world() { return m_world; }
  /// The world.
  const World& world() const { return m_world; }
  /// The stepper.
  const Stepper& stepper() const { return m_stepper; }
  /// The pool the stepper runs on (its own, or the one handed in).
  const WorkerPool& pool() const { return m_stepper.pool(); }
  /// Manipulators, in key order.
  const std::vector<Manipulator>& manipulators() const { return m_manipulators; }
  /// Index of the selected manipulator (0 for key 1); -1 when there is none.
  int selected() const { return m_manipulators.empty() ? -1 : m_selected; }
  /// Sum of the contact forces on manipulator m over the last step, N.
  Vec3 force(int m) const;
  /// The same averaged over about kForceSmoothing simulated seconds, N.
  Vec3 smoothed_force(int m) const;
  /// Centre of manipulator m's objects, m.
  Vec3 tool_center(int m) const;
  /// True while gravity is on.
  bool gravity_on() const { return m_gravity_on; }
  /// What the last R, F, G, undo, redo or reset did, for the overlay ("" when nothing yet).
  const std::string& last_action() const { return m_last_action; }
  /// World direction of the held move keys in the current frame: the sum of
  /// their unit directions (zero when none; two keys at right angles: sqrt 2 long).
  Vec3 move_direction() const;
  /// Speed of a held move, m per simulated second, Shift included.
  double move_speed() const;
  /// The speed before Shift, m per simulated second (the last `speed` command).
  double base_speed() const { return m_speed; }
  /// True while Shift is held.
  bool fast() const { return m_held[static_cast<std::size_t>(Key::kShift)]; }
  /// The frame the arrow keys move in (world axes until a `view` command).
  const MoveFrame& move_frame() const { return m_frame; }
  /// States undo and redo can go back to / forward to.
  std::size_t undo_levels() const { return m_undo.size(); }
  std::size_t redo_levels() const { return m_redo.size(); }
  /// The object the mouse holds (grab), or kNoIndex.
  Index grabbed() const { return m_grab_object; }
  /// Where the mouse spring pulls it, m.
  const Vec3& grab_target() const { return m_grab_target; }
  /// True when the last step's move of the selected tool was stopped by another tool.
  bool blocked() const { return m_blocked; }

 private:
  struct Saved {
    World world;
    std::vector<Manipulator> manipulators;
    bool gravity_on = true;
  };
  void start();  // what both constructors do once the stepper is made
  void update_velocity();
  void push_undo();
  Saved save() const;
  void restore(Saved& saved);
  void set_pick_springs();
  Vec3 allowed_velocity(const Vec3& wanted, double dt) const;
  Box tool_box(int m) const;
  // allowed_velocity's scratch: the solids and other boxes in the way now.
  mutable std::vector<Solid> m_solids;
  mutable std::vector<std::uint8_t> m_solid_scratch;
  mutable std::vector<Box> m_obstacles;
  std::vector<std::uint8_t> m_box_groups;  // (groups) box-shaped, found when the core is made

  World m_world;
  Stepper m_stepper;
  std::vector<Manipulator> m_manipulators;
  int m_selected = 0;
  std::array<bool, static_cast<std::size_t>(Key::kCount)> m_held{};
  Vec3 m_scene_gravity = Vec3::Zero();
  bool m_gravity_on = true;
  std::string m_last_action;
  double m_speed = kManipulatorSpeed;
  MoveFrame m_frame;
  std::vector<Vec3> m_smoothed;
  Saved m_start;
  std::vector<Saved> m_undo, m_redo;
  Index m_grab_object = kNoIndex;
  Vec3 m_grab_target = Vec3::Zero();
  int m_grab_tool = -1;   // manipulator dragged by the mouse, -1 none
  bool m_blocked = false;
};

}  // namespace sculpt
