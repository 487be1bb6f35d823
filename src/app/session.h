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
//
// Sources, one job each: session_core.cpp (SessionCore), session_clock.cpp
// (FrameClock, RateMeter), session_view.cpp (View), and LiveSession
// (live_session.h): session.cpp (the simulation thread, run_session),
// session_outputs.cpp (what a session writes), session_window.cpp (the
// window and render threads).
#pragma once

#include <sculpt/camera.h>
#include <sculpt/draw_scene.h>
#include <sculpt/draw_surface.h>
#include <sculpt/key_script.h>
#include <sculpt/manipulator.h>
#include <sculpt/solids.h>
#include <sculpt/renderer.h>
#include <sculpt/stepper.h>
#include <sculpt/surface_binding.h>
#include <sculpt/world.h>

#include <array>
#include <atomic>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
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
/// The paper's bounds: simulated/real ratio and update rate below which the overlay warns.
inline constexpr double kMinRatio = 0.1;
inline constexpr double kMinUpdateHz = 10.0;  ///< updates per wall second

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
  std::vector<Vec3> forces;       ///< per manipulator, N, the last step's (raw)
  std::vector<Vec3> smoothed;     ///< per manipulator, N, averaged over kForceSmoothing
  Vec3 move_direction = Vec3::Zero();  ///< the selected tool's held move keys (SessionCore::move_direction)
  double move_speed = 0.0;        ///< m per real second asked for the held move
  bool blocked = false;           ///< the move is stopped by another tool
  Index grabbed = kNoIndex;       ///< object held by the mouse spring
  Vec3 grab_target = Vec3::Zero();///< where it is pulled, m
  std::size_t undo_levels = 0, redo_levels = 0;
  std::vector<std::size_t> held;  ///< per manipulator, objects it holds fixed
  std::vector<Vec3> centers;      ///< per manipulator, centre of its objects, m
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
  /// Applies a view key (camera, H, M); returns false for other keys.
  bool handle_key(Key key, bool down);
  /// The nearest object under pixel (x, y) of `world` as drawn last, or kNoIndex;
  /// `hit` receives the point hit, m.
  Index pick(const World& world, double x, double y, Vec3& hit) const;
  /// The point under pixel (x, y) on the plane through `through` facing the eye, m.
  Vec3 point_on_view_plane(double x, double y, const Vec3& through) const;
  /// The colouring in use (M cycles material, strain, load).
  ColorMode color_mode() const { return m_color_mode; }
  /// Sets the colouring.
  void set_color_mode(ColorMode mode) { m_color_mode = mode; }
  /// Image size, pixels.
  int width() const { return m_width; }
  int height() const { return m_height; }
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
  /// How the material is drawn (V cycles the look); `async`: the skin is
  /// rebuilt on a thread of its own and a frame shows the latest finished one
  /// (the window), else each frame waits for its own (reproducible shots).
  void set_draw(const MaterialDrawOptions& draw, bool async);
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
  ColorMode m_color_mode = ColorMode::kMaterial;
  void draw_tools(const SessionFrame& frame);
  const std::vector<Surface>* m_surfaces = nullptr;
  SurfaceDeformer m_deformer;
  MaterialDrawOptions m_draw;
  bool m_async_skin = false;
  std::unique_ptr<SkinWorker> m_skin;  // the skin's own thread (async)
  std::vector<DrawMesh> m_skin_meshes; // the latest finished skin
  double m_frame_seconds = 0.0;
};

/// Told of the world on the simulation thread, at step boundaries: at the
/// start, after every step, at the end, and when T asks for a VTK frame (the
/// run log and VTK series of --log and --vtk: RunOutputs, src/app/analysis_cli.h).
class StepObserver {
 public:
  virtual ~StepObserver() = default;
  /// Before the first step; `time_step` is the step the session will take, s. Throws InputError.
  virtual void start(const World& world, const Stepper& stepper, double time_step) = 0;
  /// After each step; throws InputError when an output cannot be written (the session stops).
  virtual void after_step(const World& world, const Stepper& stepper) = 0;
  /// At the end (also after a divergence or a failed write); throws InputError when an output failed.
  virtual void finish(const World& world, const Stepper& stepper) = 0;
  /// T: a VTK frame of `world` now; returns the file it goes to. Throws InputError.
  virtual std::string vtk_frame(const World& world) = 0;
};

/// Options of a live or scripted session.
struct SessionOptions {
  bool window = true;                  ///< an SDL window; false: headless
  double ratio = 1.0;                  ///< simulated/real; 0: as fast as possible (headless only)
  int threads = 1;                     ///< stepper workers
  PairSchedule schedule = PairSchedule::kPartitioned;  ///< how the workers share the pair search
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
  MaterialDrawOptions draw;            ///< how the material is drawn and what E exports (skin or bound surface)
  std::string export_prefix = "sculpt-export";   ///< E writes PREFIX-NNN.obj (or .ply points)
  std::string save_prefix = "sculpt-session";    ///< K writes PREFIX-NNN.state
  std::string frames_dir;              ///< PNG frames DIR/frame_NNNNNN.png of the run ("" none)
  long long frames_every = 0;          ///< steps between frames; 0: about 30 a simulated second
  int frame_width = 1280, frame_height = 720;  ///< frame size, pixels
  ColorMode color_mode = ColorMode::kMaterial; ///< the frames' colouring and the window's first one
  /// Writes the run's end outputs (--export, --export-points, --save) from the
  /// final world, the surfaces and the step in use (s); throws InputError. May be empty.
  std::function<void(const World&, const std::vector<Surface>&, double)> at_end;
  StepObserver* observer = nullptr;    ///< --log, --vtk and T (null: none, T does nothing); must outlive the session
};

/// The simulated time at which a session of `options` on `world` ends: the
/// script's end line, else --duration, else (headless) the script's last
/// event or the scene's duration; none for a window without them.
std::optional<double> session_end_time(const SessionOptions& options, const World& world);

/// Runs a session; returns the exit status (0, or 1 on divergence or bad output).
/// `final_world` (may be null) receives the world at the end.
int run_session(World world, const SessionOptions& options, World* final_world = nullptr);

}  // namespace sculpt
