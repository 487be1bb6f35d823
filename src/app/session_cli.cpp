// Session options on the command line (src/app/session_cli.h).
#include "session_cli.h"

#include "cli_checks.h"
#include "progress.h"

#include "session.h"

#include <sculpt/key_script.h>
#include <sculpt/renderer.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <optional>
#include <string>

namespace sculpt {

void add_session_options(CLI::App& cmd, SessionCli& o, bool top_level) {
  cmd.add_option("--script", o.script,
                 "Play timed key events from KEYS.txt ('TIME KEY down|up', TIME in simulated s; docs/sessions.md)")
      ->check(CLI::ExistingFile);
  cmd.add_option("--record", o.record, "Write the session's key events to KEYS.txt in the --script format");
  cmd.add_option("--ratio", o.ratio,
                 "Simulated seconds per real second (default 1 with a window and for bare --headless; run without a window: as fast as possible)")
      ->check(finite_range(1e-6, 1e6));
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
      ->check(finite_range(1.0, 1000.0));
  cmd.add_option("--wall-limit", o.wall_limit,
                 "End a paced session after this many real seconds (for benchmarks; not reproducible)")
      ->check(finite_positive());
}

bool session_requested(const SessionCli& o) {
  return !o.script.empty() || !o.record.empty() || o.ratio || o.headless || o.window;
}

std::string session_only_option_given(const CLI::App& cmd) {
  for (const char* name : {"--shots", "--window-size", "--max-fps", "--wall-limit"}) {
    if (cmd.count(name) > 0) return name;
  }
  return "";
}

namespace {

// A headless session's progress on a terminal (as `run`'s, progress.h): the
// observer of --log and --vtk with a progress line around it.
class SessionProgress : public StepObserver {
 public:
  SessionProgress(StepObserver& outputs, std::optional<double> end) : m_outputs(outputs), m_end(end) {}
  void start(const World& world, const Stepper& stepper, double time_step) override {
    m_outputs.start(world, stepper, time_step);
  }
  void after_step(const World& world, const Stepper& stepper) override {
    m_outputs.after_step(world, stepper);
    if ((++m_steps & 63) != 0 || !m_line.due()) return;
    if (m_end && *m_end > 0.0) {
      m_line.show("t = %.6g / %.6g s (%.0f%%), %lld steps", world.time, *m_end, 100.0 * world.time / *m_end, m_steps);
    } else {
      m_line.show("t = %.6g s, %lld steps", world.time, m_steps);
    }
  }
  void finish(const World& world, const Stepper& stepper) override {
    m_line.clear();
    m_outputs.finish(world, stepper);
  }
  std::string vtk_frame(const World& world) override { return m_outputs.vtk_frame(world); }

 private:
  StepObserver& m_outputs;
  std::optional<double> m_end;
  ProgressLine m_line;  // quiet unless stderr is a terminal
  long long m_steps = 0;
};

}  // namespace

int command_session(World world, const SessionCli& o, SessionRun run) {
  SessionOptions s;
  s.surfaces = std::move(run.surfaces);
  s.draw = material_draw_options(run.outputs);  // --draw, --surface (mesh_cli.cpp)
  s.window = (run.window_default || o.window) && !o.headless;
  s.ratio = o.ratio ? *o.ratio : (s.window || run.window_default ? 1.0 : 0.0);
  s.threads = run.threads;
  s.pool = run.pool;
  s.schedule = run.schedule;
  if (!o.script.empty()) {
    s.script = read_key_script(o.script);
    s.script_name = o.script;
  }
  s.record_path = o.record;
  s.duration = run.duration;
  s.shot_prefix = o.shots;
  parse_image_size(o.size, s.width, s.height);
  s.quiet = o.quiet;
  s.wall_limit = o.wall_limit;
  s.max_frames_per_second = o.max_fps;
  s.state_out = run.state_out;
  s.frames_dir = run.frames;
  s.frames_every = run.every ? *run.every : 0;
  parse_image_size(run.frame_size, s.frame_width, s.frame_height);
  s.color_mode = run.color_by;
  RunOutputs analysis(run.analysis);  // --log, --vtk and T (analysis_cli.cpp); throws InputError
  s.observer = &analysis;
  std::optional<SessionProgress> progress;  // headless: the window shows its own
  if (!s.window) {
    progress.emplace(analysis, session_end_time(s, world));
    s.observer = &*progress;
  }
  const MeshCliOptions outputs = run.outputs;
  const bool quiet = o.quiet;
  s.at_end = [outputs, quiet](const World& w, const std::vector<Surface>& surfaces, double time_step) {
    finish_run(w, outputs, surfaces, time_step, quiet);  // mesh_cli.cpp
  };
  if (!o.quiet) {
    std::printf("session: %s, %s, %u objects\n", s.window ? "window" : "headless",
                s.ratio > 0 ? ("ratio " + std::to_string(s.ratio)).c_str() : "as fast as possible",
                world.objects.size());
  }
  const int status = run_session(std::move(world), s);
  if (!o.quiet && status != 3) analysis.print_summary(stdout);  // 3: no window, nothing ran
  return status;
}

}  // namespace sculpt
