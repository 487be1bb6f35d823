// Command-line options of sessions: `sculpt` with no command (the window on
// the default scene) and `sculpt run SCENE --script/--record/--window/--ratio`.
#pragma once

#include "analysis_cli.h"
#include "mesh_cli.h"

#include <sculpt/draw_scene.h>
#include <sculpt/pair_search.h>
#include <sculpt/draw_surface.h>
#include <sculpt/surface_binding.h>
#include <sculpt/world.h>

#include <optional>
#include <string>
#include <vector>

namespace CLI {
class App;
}

namespace sculpt {

class WorkerPool;

/// Session options as given on the command line.
struct SessionCli {
  std::string script;                ///< --script KEYS.txt
  std::string record;                ///< --record KEYS.txt
  std::string shots = "sculpt-shot"; ///< --shots PREFIX (P writes PREFIX-NNN.png)
  std::optional<double> ratio;       ///< --ratio R
  bool headless = false;             ///< --headless
  bool window = false;               ///< --window
  std::string size = "1280x720";     ///< --window-size WxH
  bool quiet = false;                ///< --quiet
  double wall_limit = 0.0;           ///< --wall-limit S (paced sessions; benchmarks)
  double max_fps = 30.0;             ///< --max-fps: the window draws at most this often
};

/// What the command around a session decides: the run's options that are
/// not session options (threads, schedule, duration, outputs).
struct SessionRun {
  bool window_default = false;       ///< open a window unless --headless (the bare `sculpt`)
  int threads = 1;                   ///< stepper workers when `pool` is null
  WorkerPool* pool = nullptr;        ///< the run's pool (--threads), which the session's stepper runs on; null: one of `threads` of its own
  PairSchedule schedule = PairSchedule::kPartitioned;  ///< --schedule
  std::optional<double> duration;    ///< simulated s; none: the script's end (or the scene's, headless)
  std::string state_out;             ///< --state-out CSV at the end ("" none)
  std::vector<Surface> surfaces;     ///< of imported meshes: drawn deformed, written by E and --export
  MeshCliOptions outputs;            ///< --export, --export-points, --save: written at the end
  std::string frames;                ///< --frames DIR ("" none)
  std::optional<long long> every;    ///< --every: steps between frames (none: about 30 a simulated second)
  std::string frame_size = "1280x720";  ///< --size of the frames
  ColorMode color_by = ColorMode::kMaterial;  ///< --color-by: frames, and the window's first colouring
  AnalysisCliOptions analysis;       ///< --log, --vtk (and their --log-every, --vtk-every); T's frames without --vtk go to sculpt-vtk/
};

/// Adds the session options to `cmd`; `top_level` for the bare `sculpt` (a window by default).
void add_session_options(CLI::App& cmd, SessionCli& options, bool top_level);

/// True when a `run` command asked for a session (script, record, window, ratio, headless).
bool session_requested(const SessionCli& options);

/// The first session-only option given to `cmd` (--shots, --window-size,
/// --max-fps, --wall-limit, --quiet is not one), or "" when none was.
std::string session_only_option_given(const CLI::App& cmd);

/// Runs the session; returns the exit status (0; 1 bad input, divergence or a failed write; 3 no window).
int command_session(World world, const SessionCli& options, SessionRun run);

}  // namespace sculpt
