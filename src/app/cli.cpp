// Commands: `run` (headless simulation with a summary, optionally writing PNG
// frames), `render` (one image of a scene), `pairs` (the vicinity search on a
// sphere file, timed). Argument parsing is CLI11's.
#include "cli.h"
#include "cli_checks.h"

#include "analysis_cli.h"
#include "bench.h"
#include "data_file_check.h"
#include "mesh_cli.h"
#include "progress.h"
#include "session_cli.h"

#include <sculpt/names.h>
#include <sculpt/pair_search.h>
#include <sculpt/scene_loader.h>
#include <sculpt/sphere_file.h>
#include <sculpt/sphere_tree.h>
#include <sculpt/statistics.h>
#include <sculpt/stepper.h>
#include <sculpt/frame_every.h>
#include <sculpt/frame_recorder.h>
#include <sculpt/png_file.h>
#include <sculpt/renderer.h>
#include <sculpt/world_check.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <unistd.h>
#include <vector>
#include <numbers>

namespace sculpt {
namespace {

using Clock = std::chrono::steady_clock;

// A CLI11 validator for "a positive finite number of seconds, or auto".
struct TimeStepValidator : CLI::Validator {
  TimeStepValidator() {
    name_ = "SECONDS|auto";
    func_ = [](const std::string& s) -> std::string {
      if (s == "auto") return {};
      try {
        std::size_t used = 0;
        const double v = std::stod(s, &used);
        if (used == s.size() && std::isfinite(v) && v > 0.0) return {};
      } catch (const std::exception&) {
      }
      return "expected a positive number of seconds or 'auto', got '" + s + "'";
    };
  }
};

struct RunOptions {
  std::string scene;
  std::optional<long long> steps;
  std::optional<double> duration;
  int threads = WorkerPool::hardware_threads();
  std::optional<std::string> vicinity;
  std::optional<std::string> integrator;
  std::optional<std::string> dt;
  std::string state_out;
  std::string schedule = "partitioned";
  std::string frames;               // directory of PNG frames; none when empty
  std::optional<long long> every;   // steps between frames
  std::string size = "1280x720";    // frame size
  std::string color_by = "material";  // frame colouring
  MeshCliOptions mesh;              // --mesh, --export, --save, --load (mesh_cli.cpp)
  AnalysisCliOptions analysis;      // --log, --vtk (analysis_cli.cpp)
};

struct PairsOptions {
  std::string file;
  std::string vicinity = "half";
  int leaf_size = 32;
  int repeat = 5;
  int threads = WorkerPool::hardware_threads();
  std::string schedule = "partitioned";
  bool list = false;
};

// --- render and frames (sculpt_render) ---------------------------------------

// A CLI11 validator for an image size "WxH".
struct ImageSizeValidator : CLI::Validator {
  ImageSizeValidator() {
    name_ = "WxH";
    func_ = [](const std::string& s) {
      int w = 0, h = 0;
      return parse_image_size(s, w, h);
    };
  }
};

const std::map<std::string, ColorMode> kColorModeNames{
    {"material", ColorMode::kMaterial}, {"strain", ColorMode::kStrain}, {"load", ColorMode::kLoad}};

struct RenderCommandOptions {
  std::string scene;
  std::string out;
  std::string size = "1280x720";
  int repeat = 1;
  bool pass_times = false;  // print each pass's median time (glFinish after each)
  bool reuse = false;       // build the surface once, as the window does while the material stays put
  double orbit = 0.0;       // degrees the camera turns about +z each repeat
  std::string color_by = "material";
  bool connections = false;
  double azimuth = kDefaultAzimuth * 180.0 / std::numbers::pi;
  double elevation = kDefaultElevation * 180.0 / std::numbers::pi;
  double zoom = 1.0;
  MeshCliOptions mesh;  // the file to draw: scene, mesh or --load state; --draw, --surface (mesh_cli.cpp)
};

int command_render(const RenderCommandOptions& opt) {
  std::vector<Surface> surfaces;  // of imported meshes (mesh_cli.cpp)
  std::string scene_name;
  World world = load_run_world(opt.scene, opt.mesh, surfaces, scene_name);
  int width = 0, height = 0;
  parse_image_size(opt.size, width, height);
  SceneOptions scene_options;
  scene_options.color_mode = kColorModeNames.at(opt.color_by);
  scene_options.connections = opt.connections;
  scene_options.material_spheres = draws_material_spheres(material_draw_options(opt.mesh)) || opt.connections;
  set_picture_antialias(scene_options, material_draw_options(opt.mesh));
  Renderer renderer(width, height);
  SceneBuilder builder;
  DrawScene scene;
  Camera camera;
  std::vector<double> build_ms, skin_ms, draw_ms, total_ms;
  PassTimeTable passes;
  renderer.set_pass_timing(opt.pass_times);
  const Image* image = nullptr;
  for (int r = 0; r < opt.repeat; ++r) {
    const Clock::time_point t0 = Clock::now();
    builder.build(world, scene_options, nullptr, scene);
    const Clock::time_point ts = Clock::now();
    if (!opt.reuse || r == 0) {
      scene.meshes = surface_meshes(world, surfaces, opt.mesh);  // the skin or the imported surfaces
      if (opt.reuse) {
        for (DrawMesh& m : scene.meshes) m.version = next_mesh_version();
      }
    }
    const Clock::time_point t1 = Clock::now();
    if (r > 0 && opt.orbit != 0.0) camera.orbit(opt.orbit * std::numbers::pi / 180.0, 0.0);
    skin_ms.push_back(1e3 * std::chrono::duration<double>(t1 - ts).count());
    if (r == 0) {
      const double deg = std::numbers::pi / 180.0;
      camera = fit_camera(scene.bounds, static_cast<double>(width) / height, opt.azimuth * deg,
                          opt.elevation * deg);
      camera.zoom(opt.zoom);
    }
    image = &renderer.render(scene, camera);
    const Clock::time_point t2 = Clock::now();
    passes.add(renderer.pass_times());
    build_ms.push_back(1e3 * std::chrono::duration<double>(ts - t0).count());
    draw_ms.push_back(1e3 * std::chrono::duration<double>(t2 - t1).count());
    total_ms.push_back(1e3 * std::chrono::duration<double>(t2 - t0).count());
  }
  const Clock::time_point w0 = Clock::now();
  write_png(opt.out, *image, 6);
  const double png_ms = 1e3 * std::chrono::duration<double>(Clock::now() - w0).count();
  std::printf("scene: %s\n", scene_name.c_str());
  std::printf("renderer: %s\n", renderer.description().c_str());
  std::printf("objects: %u  connections: %u\n", world.objects.size(), world.connections.size());
  std::size_t triangles = 0;
  for (const DrawMesh& m : scene.meshes) triangles += m.indices.size() / 3;
  std::printf("drawn: %zu spheres (%u hidden objects skipped), %zu boxes, %zu lines, %zu surface triangles (%s)\n",
              scene.spheres.size(), scene.culled, scene.boxes.size(), scene.lines.size() / 2, triangles,
              opt.mesh.draw == "spheres" ? "--draw spheres"
              : uses_skin(material_draw_options(opt.mesh), surfaces) ? "skin" : "bound surface");
  std::printf("image: %s (%dx%d)\n", opt.out.c_str(), width, height);
  std::printf("frame ms (median of %d): build %.2f  surface %.2f  draw %.2f  total %.2f\n", opt.repeat,
              median(build_ms), median(skin_ms), median(draw_ms), median(total_ms));
  if (opt.pass_times) {
    std::printf("pass ms (median over the frames that ran it; GL finished after each):");
    passes.print(stdout, "  ", "  ");
    std::printf("\n");
  }
  std::printf("png write ms (level 6): %.1f\n", png_ms);
  return 0;
}

/// Runs of more steps are refused (the --steps limit too).
constexpr double kMaxRunSteps = 1e12;
/// Runs of more steps say so before they start.
constexpr long long kLongRunSteps = 10'000'000;

// The step the world will use must be a positive finite number: an overflowed
// mass or stiffness (a huge spacing or radius) gives 0, inf or NaN.
void check_time_step(double dt) {
  if (!(std::isfinite(dt) && dt > 0.0)) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%g", dt);
    throw InputError(std::string("the time step is ") + buf +
                     " s, not a positive finite number: the scene's masses, radii or stiffness are out of range "
                     "(an object's mass or a spring's stiffness overflows or is 0)");
  }
}

// Steps to simulate `duration` s at `dt` s, computed in floating point so a
// huge duration cannot overflow; refused beyond kMaxRunSteps.
long long steps_for_duration(double duration, double dt, const char* source) {
  const double steps = std::round(duration / dt);
  if (!(steps <= kMaxRunSteps)) {
    char buf[256];
    std::snprintf(buf, sizeof buf, "%s %.6g s at a time step of %.6g s needs %.3g steps, more than the limit of %.0e; "
                  "give a shorter --duration, --steps N or a longer --dt", source, duration, dt, steps, kMaxRunSteps);
    throw InputError(buf);
  }
  return std::max<long long>(1, static_cast<long long>(steps));
}

// A run of more than kLongRunSteps says so before it starts.
void note_long_run(long long steps, double dt) {
  if (steps <= kLongRunSteps) return;
  std::fprintf(stderr, "note: this run takes %lld steps of %.3g s (%.3g s simulated); it may run for hours "
               "(Ctrl-C stops it; --duration or --steps shortens it)\n", steps, dt, steps * dt);
}

int command_run(const RunOptions& opt, const SessionCli* session = nullptr, bool threads_given = true,
                bool quiet = false) {
  // --quiet: nothing on stdout (errors still go to stderr).
  const auto say = [quiet](const char* format, auto... args) {
    if (!quiet) std::printf(format, args...);
  };
  std::vector<Surface> surfaces;  // of imported meshes (mesh_cli.cpp)
  std::string scene_name;
  // One pool of --threads workers for the run: the mesh fills, then the
  // stepper of a plain run or of a session, so --threads N is N threads in all.
  std::optional<WorkerPool> pool(std::in_place, std::max(1, opt.threads));
  MeshCliOptions mesh_options = opt.mesh;
  mesh_options.pool = &*pool;
  World world = load_run_world(opt.scene, mesh_options, surfaces, scene_name);
  if (opt.vicinity) world.settings.vicinity = *parse_name<VicinityMethod>(*opt.vicinity);
  if (opt.integrator) world.settings.integrator = *parse_name<Integrator>(*opt.integrator);
  if (opt.dt) world.settings.dt = *opt.dt == "auto" ? 0.0 : std::stod(*opt.dt);
  if (session) {  // a keyboard session (session_cli.cpp): one stepper thread unless told
    if (opt.steps) {
      std::fprintf(stderr, "error: --steps does not apply to a session (--script, --record, --window, "
                           "--ratio, --headless); give --duration in simulated seconds\n");
      return 2;
    }
    if (opt.duration) {  // the session steps until --duration: the same bounds as a plain run
      const double dt = effective_time_step(world);
      check_time_step(dt);
      note_long_run(steps_for_duration(*opt.duration, dt, "--duration"), dt);
    }
    // A session steps on one thread unless --threads says otherwise (the
    // window and render threads want the other cores): the fills are done,
    // so the pool shrinks to the caller alone.
    if (!threads_given) pool.emplace(1);
    SessionRun run;  // the run's options that sessions take too (session_cli.h)
    run.pool = &*pool;
    run.threads = pool->thread_count();
    run.schedule = *parse_name<PairSchedule>(opt.schedule);
    run.duration = opt.duration;
    run.state_out = opt.state_out;
    run.surfaces = std::move(surfaces);
    run.outputs = opt.mesh;
    run.frames = opt.frames;
    run.every = opt.every;
    run.frame_size = opt.size;
    run.color_by = kColorModeNames.at(opt.color_by);
    run.analysis = opt.analysis;
    return command_session(std::move(world), *session, std::move(run));
  }

  Stepper stepper(*pool, *parse_name<PairSchedule>(opt.schedule));
  const double dt = stepper.time_step(world);
  check_time_step(dt);
  const long long steps =
      opt.steps ? *opt.steps : steps_for_duration(opt.duration ? *opt.duration : world.settings.duration, dt,
                                                  opt.duration ? "--duration" : "the scene's duration");
  note_long_run(steps, dt);

  Index fixed = 0;
  for (std::uint8_t f : world.objects.fixed) fixed += f;
  say("scene: %s\n", scene_name.c_str());
  say("objects: %u (%u free, %u fixed)\n", world.objects.size(),
              world.objects.size() - fixed, fixed);
  say("connections: %u\n", world.connections.size());
  const bool implicit = world.settings.integrator == Integrator::kImplicitEuler;
  say("dt: %.6g s (%s)  integrator: %s  vicinity: %s  threads: %d\n", dt,
              world.settings.dt > 0.0 ? "fixed" : (implicit ? "auto: one 60 Hz frame" : "auto"),
              name_of(world.settings.integrator), name_of(world.settings.vicinity), stepper.thread_count());
  std::fflush(stdout);
  if (!implicit && world.settings.dt > 0.0) {
    // A fixed explicit step above the bound is likely to blow up: say so with the bound.
    const double limit = explicit_stability_limit(world);
    if (dt > limit) {
      std::fprintf(stderr,
                   "warning: the time step %.6g s is above the stability bound %.6g s of the %s "
                   "integrator for this scene (x%.3g); the run will likely diverge. Use --dt auto "
                   "(%.6g s), a smaller --dt, or --integrator implicit.\n",
                   dt, limit, name_of(world.settings.integrator), dt / limit,
                   world.settings.dt_safety * limit);
    }
  }

  ProgressLine progress(ProgressLine::Piped::kLines);  // a log gets a line every 10 s (progress.h)
  const Clock::time_point start = Clock::now();
  // Frames: every `every` steps (default about 30 a simulated second), frame 0 at the start.
  std::unique_ptr<FrameRecorder> recorder;
  long long every = 0;
  const auto record_frame = [&](long long steps_done) {
    OverlayInfo info;
    info.real_time = std::chrono::duration<double>(Clock::now() - start).count();
    if (info.real_time > 0.0 && steps_done > 0) {
      info.sim_real_ratio = world.time / info.real_time;
      info.steps_per_second = steps_done / info.real_time;
      info.frames_per_second = recorder->frames() / info.real_time;
    }
    recorder->set_meshes(surface_meshes(world, surfaces, opt.mesh));  // the skin or imported surfaces (mesh_cli.cpp)
    recorder->record(world, info);
  };
  if (!opt.frames.empty()) {
    FrameRecorderOptions fo;
    fo.directory = opt.frames;
    fo.scene.color_mode = kColorModeNames.at(opt.color_by);
    fo.scene.material_spheres = draws_material_spheres(material_draw_options(opt.mesh));
    set_picture_antialias(fo.scene, material_draw_options(opt.mesh));
    parse_image_size(opt.size, fo.width, fo.height);
    recorder = std::make_unique<FrameRecorder>(fo);
    every = opt.every ? *opt.every : default_frame_every(dt);
    record_frame(0);
  }
  RunOutputs outputs(opt.analysis);  // --log, --vtk (analysis_cli.cpp)
  outputs.start(world, stepper, dt);
  for (long long s = 0; s < steps; ++s) {
    if (stepper.step(world) != StepStatus::kOk) {
      const Index bad = stepper.diverged_object();
      std::string where;
      if (bad != kNoIndex) where = " (object " + std::to_string(bad) + ")";
      std::fprintf(stderr,
                   "error: the simulation diverged at step %lld (t = %.6g s): %s%s.\n",
                   s + 1, world.time, stepper.diverged_reason().c_str(), where.c_str());
      if (world.settings.dt > 0.0) {
        std::fprintf(stderr, "  The time step %.6g s is too long for the scene's stiffness and masses; use "
                             "--dt auto, a smaller --dt, or --integrator implicit.\n", stepper.last_time_step());
      } else {  // already the automatic step: the scene's values are the trouble
        std::fprintf(stderr, "  The automatic time step %.6g s did not keep it stable: check the scene's "
                             "stiffness, masses and sizes for extreme values, give a smaller --dt, or use "
                             "--integrator implicit.\n", stepper.last_time_step());
      }
      outputs.finish(world, stepper);  // the log's last row shows the state before the blow-up
      return 1;
    }
    if (recorder && (s + 1) % every == 0) record_frame(s + 1);
    outputs.after_step(world, stepper);
    if ((s & 255) == 0 && progress.due()) {
      if (progress.terminal()) {
        char frames[48] = "";
        if (recorder) std::snprintf(frames, sizeof frames, "  frames: %lld", recorder->frames());
        progress.show("step %lld / %lld (%.0f%%)%s", s + 1, steps, 100.0 * (s + 1) / steps, frames);
      } else {
        progress.show("step %lld / %lld (%.1f%%), t = %.6g s, %.0f s elapsed", s + 1, steps,
                      100.0 * (s + 1) / steps, world.time, progress.elapsed());
      }
    }
  }
  const double wall = std::chrono::duration<double>(Clock::now() - start).count();
  progress.clear();

  const StepCounters& c = stepper.counters();
  const StepProfile& p = stepper.profile();
  say("steps: %lld\n", steps);
  say("simulated time: %.6g s\n", world.time);
  say("wall time: %.6g s\n", wall);
  say("steps per second: %.6g\n", wall > 0 ? steps / wall : 0.0);
  say("ratio simulated/real: %.6g\n", wall > 0 ? world.time / wall : 0.0);
  say("connections created: %llu  broken: %llu  final: %u\n",
              static_cast<unsigned long long>(c.created), static_cast<unsigned long long>(c.broken),
              world.connections.size());
  say("components: %u\n", count_components(world));
  say("%s", step_report(p, c, implicit).c_str());
  if (c.flowed) say("plastic flow: %llu connection updates\n", static_cast<unsigned long long>(c.flowed));
  outputs.finish(world, stepper);
  if (!quiet) outputs.print_summary(stdout);
  if (recorder) {
    recorder->finish();
    say("frames: %lld written to %s (every %lld steps, %s)\n", recorder->frames(),
                opt.frames.c_str(), every, opt.size.c_str());
  }
  finish_run(world, opt.mesh, surfaces, dt, quiet);
  if (!opt.state_out.empty()) {
    write_state_csv(world, opt.state_out);
    say("state written to %s\n", opt.state_out.c_str());
  }
  return 0;
}

int command_pairs(const PairsOptions& opt) {
  const SphereSet set = read_sphere_file(opt.file);
  const VicinityMethod method = *parse_name<VicinityMethod>(opt.vicinity);
  WorkerPool pool(opt.threads);
  PairSearch search(pool);
  PairSearchSettings settings;
  settings.tree = SphereTreeParams{split_rule_of(method), opt.leaf_size, 64};
  settings.brute = method == VicinityMethod::kBrute;
  settings.schedule = *parse_name<PairSchedule>(opt.schedule);
  search.set_settings(settings);
  std::vector<double> times;
  for (int r = 0; r < opt.repeat; ++r) {
    const Clock::time_point t = Clock::now();
    search.find(set.centers, set.radii);
    times.push_back(std::chrono::duration<double>(Clock::now() - t).count());
  }
  const double median_time = median(times);
  std::printf("n: %zu\n", set.centers.size());
  std::printf("pairs: %zu\n", search.pair_count());
  std::printf("vicinity: %s  leaf size: %d  threads: %d  schedule: %s  repeats: %d\n",
              opt.vicinity.c_str(), opt.leaf_size, opt.threads, opt.schedule.c_str(), opt.repeat);
  std::printf("median: %.6g s\n", median_time);
  std::printf("min: %.6g s\n", *std::min_element(times.begin(), times.end()));
  if (opt.list) {
    for (const SpherePair& p : search.sorted_pairs()) std::printf("%u %u\n", p.first, p.second);
  }
  return 0;
}

}  // namespace

int run_cli(int argc, char** argv) {
  CLI::App app{"sculpt: sculpting with physics (a mass-spring material of spheres)", "sculpt"};
  app.set_version_flag("--version", std::string("sculpt ") + SCULPT_VERSION);
  app.require_subcommand(0, 1);

  RunOptions run;
  CLI::App* run_cmd = app.add_subcommand("run", "Simulate a scene and print a summary (a keyboard session with --window, --script, --record)");
  run_cmd->add_option("scene", run.scene, "Scene file (TOML) or mesh file (.obj, .stl, ...); the embedded default scene when omitted")
      ->transform(ExistingDataFile());
  CLI::Option* steps_opt = run_cmd->add_option("--steps", run.steps, "Number of steps")
                               ->check(CLI::Range(1LL, 1000000000000LL));
  CLI::Option* duration_opt =
      run_cmd->add_option("--duration", run.duration, "Simulated time in seconds (default: the scene's)")
          ->check(finite_positive());
  steps_opt->excludes(duration_opt);
  run_cmd->add_option("--threads", run.threads, "Worker threads (default: hardware threads)")
      ->check(CLI::Range(1, 256));
  run_cmd->add_option("--vicinity", run.vicinity, "Contact search: " + name_choices<VicinityMethod>())
      ->check(CLI::IsMember(names_of<VicinityMethod>()));
  run_cmd->add_option("--integrator", run.integrator,
                      "Integrator: " + name_choices<Integrator>() + ": implicit (large steps, any stiffness), or the paper's explicit symplectic and euler (default: the scene's; scene files default to implicit)")
      ->check(CLI::IsMember(names_of<Integrator>()));
  run_cmd->add_option("--dt", run.dt,
                      "Time step in seconds, or auto (implicit: one 60 Hz frame; explicit: the "
                      "stability bound times dt_safety)")
      ->check(TimeStepValidator());
  run_cmd->add_option("--schedule", run.schedule,
                      "How threads share the contact search: partitioned (default, the paper's: one tree per object index range) or balanced (one split tree)")
      ->check(CLI::IsMember(names_of<PairSchedule>()));
  run_cmd->add_option("--state-out", run.state_out, "Write the final state as CSV (id,x,y,z,vx,vy,vz)");
  CLI::Option* frames_opt =
      run_cmd->add_option("--frames", run.frames, "Write PNG frames DIR/frame_000000.png ... (DIR is created)");
  run_cmd->add_option("--every", run.every, "Steps between frames (default: about 30 a simulated second)")
      ->check(CLI::Range(1LL, 1000000000000LL))
      ->needs(frames_opt);
  run_cmd->add_option("--size", run.size, "Frame size in pixels (default 1280x720)")
      ->check(ImageSizeValidator())
      ->needs(frames_opt);
  // Frames and sessions (the window's first colouring; M cycles it there):
  // refused below on a run that draws nothing.
  run_cmd->add_option("--color-by", run.color_by,
                      "Colour frames and the window by material (default), strain or load (tension/tolerance)")
      ->check(CLI::IsMember({"material", "strain", "load"}));

  RenderCommandOptions render;
  CLI::App* render_cmd =
      app.add_subcommand("render", "Render one image of a scene's start (off-screen, OSMesa) to a PNG");
  render_cmd->add_option("scene", render.scene, "Scene file (TOML) or mesh file (.obj, .stl, ...); the embedded default scene when omitted")
      ->transform(ExistingDataFile());
  add_mesh_options(*render_cmd, render.mesh, false);  // mesh fill options, --load STATE, --draw, --surface (mesh_cli.cpp)
  render_cmd->add_option("--out", render.out, "PNG file to write")->required();
  render_cmd->add_option("--size", render.size, "Image size in pixels (default 1280x720)")
      ->check(ImageSizeValidator());
  render_cmd->add_option("--repeat", render.repeat, "Render this many times and print the median frame time")
      ->check(CLI::Range(1, 100000));
  render_cmd->add_flag("--pass-times", render.pass_times,
                       "With --repeat: print each pass's median time (the GL work finished after each pass)");
  render_cmd->add_flag("--reuse", render.reuse,
                       "With --repeat: build the surface once and draw the same scene each time, as the window "
                       "does while nothing moves (the renderer keeps what did not change)");
  render_cmd->add_option("--orbit", render.orbit, "With --repeat: turn the camera this many degrees about +z each time")
      ->check(finite_range(-360.0, 360.0));
  render_cmd->add_option("--color-by", render.color_by, "material (default), strain or load (tension/tolerance)")
      ->check(CLI::IsMember({"material", "strain", "load"}));
  render_cmd->add_flag("--connections", render.connections, "Draw the connections as lines (smaller spheres)");
  render_cmd->add_option("--azimuth", render.azimuth, "Camera angle about +z from +x, degrees (default 60)")
      ->check(finite_range(-360.0, 360.0));
  render_cmd->add_option("--elevation", render.elevation, "Camera angle above the horizon, degrees (default 28)")
      ->check(finite_range(-89.0, 89.0));
  render_cmd->add_option("--zoom", render.zoom, "Zoom factor on the fitted view (> 1 closer)")
      ->check(finite_range(0.01, 100.0));

  PairsOptions pairs;
  CLI::App* pairs_cmd =
      app.add_subcommand("pairs", "Find all intersecting spheres of a sphere file (x y z r per line)");
  pairs_cmd->add_option("spheres", pairs.file, "Sphere file")->required()->check(CLI::ExistingFile);
  pairs_cmd->add_option("--vicinity", pairs.vicinity, name_choices<VicinityMethod>() + " (default half)")
      ->check(CLI::IsMember(names_of<VicinityMethod>()));
  pairs_cmd->add_option("--leaf-size", pairs.leaf_size, "Spheres per tree leaf")->check(CLI::Range(1, 1 << 20));
  pairs_cmd->add_option("--repeat", pairs.repeat, "Rounds of rebuild + search to time")
      ->check(CLI::Range(1, 1000000));
  pairs_cmd->add_option("--threads", pairs.threads, "Worker threads sharing the search (default: hardware threads)")
      ->check(CLI::Range(1, 256));
  pairs_cmd->add_option("--schedule", pairs.schedule,
                        "How threads share it: partitioned (default, the paper's) or balanced (better when the file's order is spatially random)")
      ->check(CLI::IsMember(names_of<PairSchedule>()));
  pairs_cmd->add_flag("--list", pairs.list, "Print every pair 'i j' (0-based, i < j), sorted");

  add_mesh_options(*run_cmd, run.mesh);  // mesh_cli.cpp
  add_analysis_options(*run_cmd, run.analysis);  // analysis_cli.cpp
  std::string top_file;  // `sculpt FILE`: a scene or mesh file for the window (mesh_cli.cpp)
  app.add_option("file", top_file, "Scene (TOML) or mesh file (.obj, .stl, ...) to open; the default scene when omitted")
      ->transform(ExistingDataFile());
  MeshCliOptions top_mesh;
  add_draw_options(app, top_mesh);  // --draw, --surface for the window (mesh_cli.cpp)
  std::string top_color_by = "material";
  app.add_option("--color-by", top_color_by,
                 "The window's first colouring: material (default), strain or load (tension/tolerance); M cycles it")
      ->check(CLI::IsMember({"material", "strain", "load"}));

  BenchCommand bench(app);  // `sculpt bench`: the paper's timing experiment (bench.cpp)
  PlotCommand plot(app);    // `sculpt plot LOG`: a run log drawn with gnuplot (analysis_cli.cpp)
  ExportLammpsCommand export_lammps(app);  // `sculpt export-lammps SOURCE DIR` (analysis_cli.cpp)
  ImportLammpsCommand import_lammps(app);  // `sculpt import-lammps SOURCE DIR --save OUT` (analysis_cli.cpp)

  // Sessions (session_cli.cpp): bare `sculpt` opens the window on the
  // default scene; `run` takes --script/--record/--window/--ratio/--headless.
  SessionCli top_session, run_session_cli;
  add_session_options(app, top_session, true);
  add_session_options(*run_cmd, run_session_cli, false);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  }

  run.mesh.threads = run.threads;  // the mesh fills run on a pool of the run's threads
  try {
    if (*pairs_cmd) return command_pairs(pairs);
    // Strain and load colour the objects: drawn as spheres unless --draw asks otherwise (mesh_cli.h).
    const auto refuse_colour_look = [](MeshCliOptions& mesh, const std::string& color_by) {
      const std::string why = fit_draw_to_colour(mesh, kColorModeNames.at(color_by));
      if (!why.empty()) std::fprintf(stderr, "error: %s\n", why.c_str());
      return !why.empty();
    };
    if (*render_cmd) {
      if (refuse_colour_look(render.mesh, render.color_by)) return 2;
      return command_render(render);
    }
    if (bench.selected()) return bench.run();
    if (plot.selected()) return plot.run();
    if (export_lammps.selected()) return export_lammps.run();
    if (import_lammps.selected()) return import_lammps.run();
    if (!*run_cmd) {
      if (refuse_colour_look(top_mesh, top_color_by)) return 2;
      std::vector<Surface> top_surfaces;
      std::string top_name;
      World top_world = top_file.empty() ? load_default_scene()
                                         : load_run_world(top_file, MeshCliOptions{}, top_surfaces, top_name);
      SessionRun run;
      run.window_default = true;
      run.surfaces = std::move(top_surfaces);
      run.outputs = top_mesh;  // --draw, --surface
      run.color_by = kColorModeNames.at(top_color_by);
      return command_session(std::move(top_world), top_session, std::move(run));
    }
    // --draw and --surface change what is drawn or exported: refused where nothing is.
    const bool drawn = !run.frames.empty() || session_requested(run_session_cli);
    if (run_cmd->count("--draw") && !drawn) {
      std::fprintf(stderr, "error: --draw changes frames and sessions only; add --frames DIR or --window\n");
      return 2;
    }
    if (run_cmd->count("--antialias") && !drawn) {
      std::fprintf(stderr, "error: --antialias changes frames and sessions only; add --frames DIR or --window\n");
      return 2;
    }
    if (run_cmd->count("--color-by") && !drawn) {
      std::fprintf(stderr, "error: --color-by colours frames and sessions only; add --frames DIR or --window\n");
      return 2;
    }
    if (run_cmd->count("--shadows") && !drawn) {
      std::fprintf(stderr, "error: --shadows changes frames and sessions only; add --frames DIR or --window\n");
      return 2;
    }
    if (run_cmd->count("--surface") && !drawn && run.mesh.export_surface.empty()) {
      std::fprintf(stderr, "error: --surface changes frames, sessions and --export only\n");
      return 2;
    }
    if (refuse_colour_look(run.mesh, run.color_by)) return 2;
    if (session_requested(run_session_cli)) {
      return command_run(run, &run_session_cli, run_cmd->count("--threads") > 0);
    }
    const std::string session_only = session_only_option_given(*run_cmd);
    if (!session_only.empty()) {
      std::fprintf(stderr, "error: %s applies to a session: add --window, --headless or --script\n",
                   session_only.c_str());
      return 2;
    }
    return command_run(run, nullptr, true, run_session_cli.quiet);  // `sculpt run`
  } catch (const InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  } catch (const RenderError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "error: out of memory (the scene or file is too large for this machine)\n");
    return 1;
  }
}

}  // namespace sculpt
