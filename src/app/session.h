// A sculpting session, live in a window or headless, paced by the wall clock
// or as fast as possible, played from a key script or recorded: its options
// and run_session, the one entry point the command line calls.
//
// Three parts, so that the simulation stays deterministic whatever the clock
// and the window do:
// - SessionCore (session_core.h): the world, the stepper and the
//   manipulators. Key events are applied only between steps; given the same
//   events at the same steps it gives bit-identical results (no clock inside).
// - FrameClock (session_clock.h): wall time to the simulated time that should
//   be reached (the ratio), with pauses and a bound on how far behind it lets
//   the simulation fall.
// - LiveSession (live_session.h, internal): runs the core on a thread of its
//   own, stamps each key event with the simulated time of the step boundary
//   where it is applied (the recorded time), hands the View (session_view.h)
//   a snapshot of the world through a triple buffer, and draws it (in an SDL
//   window, src/app/window.cpp, or headless). What it writes is
//   SessionOutputs' (session_outputs.h); --log and --vtk follow its steps as
//   a StepObserver (step_observer.h).
//
// The stepper runs on the run's WorkerPool when one is handed in
// (SessionOptions::pool), so the mesh fills before the session and its steps
// share one set of --threads workers.
#pragma once

#include "step_observer.h"

#include <sculpt/draw_scene.h>
#include <sculpt/draw_surface.h>
#include <sculpt/key_script.h>
#include <sculpt/pair_search.h>
#include <sculpt/surface_binding.h>
#include <sculpt/world.h>

#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace sculpt {

class WorkerPool;

/// Options of a live or scripted session.
struct SessionOptions {
  bool window = true;                  ///< an SDL window; false: headless
  double ratio = 1.0;                  ///< simulated/real; 0: as fast as possible (headless only)
  int threads = 1;                     ///< stepper workers when `pool` is null (>= 1)
  /// The run's pool, which the stepper runs on (null: a pool of `threads` of
  /// the session's own). It must outlive the session and run nothing else
  /// while the session steps; its thread count is the session's.
  WorkerPool* pool = nullptr;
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
