// Command-line options of sessions: `sculpt` with no command (the window on
// the default scene) and `sculpt run SCENE --script/--record/--window/--ratio`.
#pragma once

#include <sculpt/surface_binding.h>
#include <sculpt/world.h>

#include <optional>
#include <string>
#include <vector>

namespace CLI {
class App;
}

namespace sculpt {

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

/// Adds the session options to `cmd`; `top_level` for the bare `sculpt` (a window by default).
void add_session_options(CLI::App& cmd, SessionCli& options, bool top_level);

/// True when a `run` command asked for a session (script, record, window, ratio, headless).
bool session_requested(const SessionCli& options);

/// Runs the session; `window_default`: open a window unless --headless.
/// threads: stepper workers; duration: simulated seconds (none: the script's
/// end, or the scene's duration when headless); surfaces: of imported meshes,
/// drawn deformed and written by E. Returns the exit status.
int command_session(World world, const SessionCli& options, bool window_default, int threads,
                    std::optional<double> duration, const std::string& state_out,
                    std::vector<Surface> surfaces = {});

}  // namespace sculpt
