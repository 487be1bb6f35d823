// A sculpting session: the world, its manipulators on the keyboard, the
// pacing against the wall clock, the key log, and the view.
//
// Three parts, so that the simulation stays deterministic whatever the clock
// and the window do:
// - SessionCore: the world, the stepper and the manipulators. Key events are
//   applied only between steps; given the same events at the same steps it
//   gives bit-identical results (no clock inside).
// - FrameClock: wall time to the simulated time that should be reached (the
//   ratio), with pauses and a bound on how far behind it lets the
//   simulation fall.
// - LiveSession: runs the core on a thread of its own, stamps each key event
//   with the simulated time of the step boundary where it is applied (the
//   recorded time), hands the view a snapshot of the world through a triple
//   buffer, and draws it (in an SDL window, src/app/window.cpp, or headless).
#pragma once

#include <sculpt/camera.h>
#include <sculpt/draw_scene.h>
#include <sculpt/key_script.h>
#include <sculpt/manipulator.h>
#include <sculpt/renderer.h>
#include <sculpt/stepper.h>
#include <sculpt/surface_binding.h>
#include <sculpt/world.h>

#include <array>
#include <atomic>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

namespace sculpt {

/// Speed of a manipulator while a move key is held, m/s.
inline constexpr double kManipulatorSpeed = 0.02;
/// Speed factor while Shift is held.
inline constexpr double kFastFactor = 5.0;
/// The paper's bounds: simulated/real ratio and update rate below which the overlay warns.
inline constexpr double kMinRatio = 0.1;
inline constexpr double kMinUpdateHz = 10.0;  ///< updates per wall second

/// True for the keys that change the world (select, move, Shift, R, F, G);
/// the others only change the view or the session (pause, PNG, help, quit, camera).
bool is_simulation_key(Key key);

/// The simulation side of a session: deterministic given its key events.
class SessionCore {
 public:
  /// Takes the world; finds its manipulators (find_manipulators); thread_count workers.
  SessionCore(World world, int thread_count = 1, PairSchedule schedule = PairSchedule::kBalanced);

  /// Applies a simulation key event now, between steps (other keys are ignored).
  void apply(Key key, bool down);
  /// One step of the world.
  StepStatus step();

  /// The world.
  World& world() { return m_world; }
  /// The world.
  const World& world() const { return m_world; }
  /// The stepper.
  const Stepper& stepper() const { return m_stepper; }
  /// Manipulators, in key order.
  const std::vector<Manipulator>& manipulators() const { return m_manipulators; }
  /// Index of the selected manipulator (0 for key 1); -1 when there is none.
  int selected() const { return m_manipulators.empty() ? -1 : m_selected; }
  /// Sum of the contact forces on manipulator m over the last step, N.
  Vec3 force(int m) const;
  /// True while gravity is on.
  bool gravity_on() const { return m_gravity_on; }
  /// What the last R, F or G did, for the overlay ("" when nothing yet).
  const std::string& last_action() const { return m_last_action; }

 private:
  void update_velocity();

  World m_world;
  Stepper m_stepper;
  std::vector<Manipulator> m_manipulators;
  int m_selected = 0;
  std::array<bool, static_cast<std::size_t>(Key::kCount)> m_held{};
  Vec3 m_scene_gravity = Vec3::Zero();
  bool m_gravity_on = true;
  std::string m_last_action;
};

/// Paces simulated time against wall time at a fixed ratio.
class FrameClock {
 public:
  /// ratio > 0: simulated seconds per wall second.
  explicit FrameClock(double ratio = 1.0) : m_ratio(ratio) {}
  /// Starts at wall time `wall` (s) with the simulation at `sim` (s).
  void start(double wall, double sim);
  /// Simulated time that should have been reached at wall time `wall`.
  double target(double wall) const;
  /// Pauses or resumes at wall time `wall`, the simulation being at `sim`.
  void set_paused(bool paused, double wall, double sim);
  /// True while paused.
  bool paused() const { return m_paused; }
  /// When the simulation at `sim` lags the target by more than `max_lag` wall
  /// seconds' worth, forgets the debt (re-anchors at `sim`) and returns true:
  /// a slow stretch then lowers the ratio achieved instead of making the
  /// simulation race afterwards.
  bool limit_lag(double wall, double sim, double max_lag);
  /// The ratio asked for.
  double ratio() const { return m_ratio; }

 private:
  double m_ratio;
  double m_wall0 = 0.0, m_sim0 = 0.0;
  bool m_paused = false;
};

/// A rate over a sliding window of wall time: events (or simulated seconds) per wall second.
class RateMeter {
 public:
  /// Adds `amount` at wall time `wall` (s, non-decreasing).
  void add(double wall, double amount);
  /// amount per wall second over about the last `window` seconds; NaN before two samples.
  double rate(double wall) const;
  /// Width of the window, s.
  double window = 1.0;

 private:
  struct Sample {
    double wall, total;
  };
  std::vector<Sample> m_samples;
  double m_total = 0.0;
};

/// What the view draws: a copy of the world and the session's numbers.
struct SessionFrame {
  World world;
  std::vector<Vec3> forces;       ///< per manipulator, N
  std::vector<std::size_t> held;  ///< per manipulator, objects it holds fixed
  int selected = -1;
  bool paused = false;
  bool gravity = true;
  double ratio_target = 1.0;      ///< 0: as fast as possible
  double ratio = std::numeric_limits<double>::quiet_NaN();         ///< achieved
  double steps_per_second = std::numeric_limits<double>::quiet_NaN();
  double real_time = 0.0;
  std::string action;
  double time_step = 0.0;         ///< step length in use, s (for saving the state)
  std::uint64_t serial = 0;       ///< counts the snapshots
};

/// The camera and what is drawn; used by the window and by headless shots.
class View {
 public:
  /// Images of width x height pixels.
  View(int width, int height);
  ~View();
  /// Applies a view key (camera, H); returns false for other keys.
  bool handle_key(Key key, bool down);
  /// Orbits the camera by a mouse drag of (dx, dy) pixels.
  void drag(double dx, double dy);
  /// Zooms by wheel clicks (> 0 closer).
  void wheel(double clicks);
  /// Draws `frame` (creates the renderer on first use, on the calling thread).
  /// update_hz: new states shown per wall second (NaN: unknown), for the overlay.
  const Image& render(const SessionFrame& frame, double update_hz);
  /// Changes the image size.
  void resize(int width, int height);
  /// Surfaces drawn deformed with every frame (null: none); must outlive the view.
  void set_surfaces(const std::vector<Surface>* surfaces) { m_surfaces = surfaces; }
  /// The key map, one line a key (the H overlay and --help-keys).
  static std::vector<std::string> key_map();
  /// The camera in use.
  const Camera& camera() const { return m_camera; }
  /// Time to build and draw the last frame, s.
  double last_frame_seconds() const { return m_frame_seconds; }

 private:
  int m_width, m_height;
  std::unique_ptr<Renderer> m_renderer;
  SceneBuilder m_builder;
  DrawScene m_scene;
  Camera m_camera;
  bool m_fitted = false;
  bool m_help = false;
  const std::vector<Surface>* m_surfaces = nullptr;
  SurfaceDeformer m_deformer;
  double m_frame_seconds = 0.0;
};

/// Options of a live or scripted session.
struct SessionOptions {
  bool window = true;                  ///< an SDL window; false: headless
  double ratio = 1.0;                  ///< simulated/real; 0: as fast as possible (headless only)
  int threads = 1;                     ///< stepper workers
  std::optional<KeyScript> script;     ///< timed key events to play
  std::string script_name;             ///< for messages
  std::string record_path;             ///< write the session's keys here ("" none)
  std::optional<double> duration;      ///< simulated seconds, then the session ends
  std::string shot_prefix = "sculpt-shot";  ///< P writes PREFIX-NNN.png
  int width = 1280, height = 720;      ///< window / frame size
  bool quiet = false;                  ///< no summary on stdout
  std::string state_out;               ///< final state CSV ("" none)
  double max_frames_per_second = 30.0; ///< the window draws at most this often (the simulation thread hands over snapshots at twice this rate)
  double wall_limit = 0.0;             ///< > 0: a paced session ends after this many wall seconds (benchmarks)
  std::vector<Surface> surfaces;       ///< surfaces of imported meshes, drawn deformed, exported by E
  std::string export_prefix = "sculpt-export";   ///< E writes PREFIX-NNN.obj (or .ply points)
  std::string save_prefix = "sculpt-session";    ///< K writes PREFIX-NNN.state
};

/// Runs a session; returns the exit status (0, or 1 on divergence or bad output).
/// `final_world` (may be null) receives the world at the end.
int run_session(World world, const SessionOptions& options, World* final_world = nullptr);

}  // namespace sculpt
