// Session options on the command line (src/app/session_cli.h).
#include "session_cli.h"

#include "session.h"

#include <sculpt/key_script.h>
#include <sculpt/renderer.h>

#include <CLI/CLI.hpp>
#include <cstdio>

namespace sculpt {

void add_session_options(CLI::App& cmd, SessionCli& o, bool top_level) {
  cmd.add_option("--script", o.script,
                 "Play timed key events from KEYS.txt ('TIME KEY down|up', TIME in simulated s; docs/sessions.md)")
      ->check(CLI::ExistingFile);
  cmd.add_option("--record", o.record, "Write the session's key events to KEYS.txt in the --script format");
  cmd.add_option("--ratio", o.ratio,
                 "Simulated seconds per real second (default 1 with a window and for bare --headless; run without a window: as fast as possible)")
      ->check(CLI::Range(1e-6, 1e6));
  cmd.add_option("--shots", o.shots, "P saves the frame as PREFIX-NNN.png (default sculpt-shot)");
  cmd.add_option("--window-size", o.size, "Window and shot size in pixels (default 1280x720)")
      ->check([](const std::string& s) {
        int w = 0, h = 0;
        return parse_image_size(s, w, h);
      });
  CLI::Option* headless = cmd.add_flag("--headless", o.headless, "Run the session with no window");
  if (!top_level) {
    cmd.add_flag("--window", o.window, "Show the session in a window (paced at --ratio, default 1)")
        ->excludes(headless);
  }
  cmd.add_flag("--quiet", o.quiet, "No summary on stdout");
  cmd.add_option("--max-fps", o.max_fps,
                 "The window draws at most this many frames a second (default 30; the rest of the CPU steps)")
      ->check(CLI::Range(1.0, 1000.0));
  cmd.add_option("--wall-limit", o.wall_limit,
                 "End a paced session after this many real seconds (for benchmarks; not reproducible)")
      ->check(CLI::PositiveNumber);
}

bool session_requested(const SessionCli& o) {
  return !o.script.empty() || !o.record.empty() || o.ratio || o.headless || o.window;
}

int command_session(World world, const SessionCli& o, bool window_default, int threads,
                    std::optional<double> duration, const std::string& state_out,
                    std::vector<Surface> surfaces) {
  SessionOptions s;
  s.surfaces = std::move(surfaces);
  s.window = (window_default || o.window) && !o.headless;
  s.ratio = o.ratio ? *o.ratio : (s.window || window_default ? 1.0 : 0.0);
  s.threads = threads;
  if (!o.script.empty()) {
    s.script = read_key_script(o.script);
    s.script_name = o.script;
  }
  s.record_path = o.record;
  s.duration = duration;
  s.shot_prefix = o.shots;
  parse_image_size(o.size, s.width, s.height);
  s.quiet = o.quiet;
  s.wall_limit = o.wall_limit;
  s.max_frames_per_second = o.max_fps;
  s.state_out = state_out;
  if (!o.quiet) {
    std::printf("session: %s, %s, %u objects\n", s.window ? "window" : "headless",
                s.ratio > 0 ? ("ratio " + std::to_string(s.ratio)).c_str() : "as fast as possible",
                world.objects.size());
  }
  return run_session(std::move(world), s);
}

}  // namespace sculpt
