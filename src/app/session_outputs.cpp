// What a session writes (live_session.h): --frames, P's shots, E's exports,
// K's saves, the --log/--vtk observer and T, and at the end the key record,
// the summary and the run's outputs.
#include "live_session.h"

#include <sculpt/errors.h>
#include <sculpt/mesh_export.h>
#include <sculpt/output_file.h>
#include <sculpt/png_file.h>
#include <sculpt/sphere_file.h>
#include <sculpt/state_file.h>
#include <sculpt/statistics.h>

#include <cstdio>
#include <sstream>

namespace sculpt {

void LiveSession::record_frame() {
  OverlayInfo info;
  info.real_time = wall();
  info.sim_real_ratio = m_sim_rate.rate(info.real_time);
  info.steps_per_second = m_step_rate.rate(info.real_time);
  if (!m_options.surfaces.empty()) {
    std::vector<DrawMesh> meshes(m_options.surfaces.size());
    for (std::size_t i = 0; i < meshes.size(); ++i) {
      surface_draw_mesh(m_core.world(), m_options.surfaces[i], m_frame_deformer, meshes[i]);
    }
    m_recorder->set_meshes(std::move(meshes));
  }
  try {
    m_recorder->record(m_core.world(), info);
  } catch (const InputError& e) {
    m_error = std::string("error: ") + e.what();
    m_status = 1;
    m_quit = true;
  }
}

void LiveSession::save_shot(const Image& image) {
  char path[1024];
  std::snprintf(path, sizeof path, "%s-%03d.png", m_options.shot_prefix.c_str(), m_shots++);
  try {
    write_png(path, image, 6);
    if (!m_options.quiet) std::printf("frame saved: %s (t %.4f s)\n", path, m_core.world().time);
  } catch (const InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
  }
}

void LiveSession::export_now(const World& world) {
  char path[1024];
  const bool skin = uses_skin(m_options.draw, m_options.surfaces);
  std::snprintf(path, sizeof path, "%s-%03d.obj", m_options.export_prefix.c_str(), m_exports++);
  try {
    if (skin) {
      export_mesh(build_skin(world, m_options.draw.skin).mesh, path);
    } else {
      export_surface(world, m_options.surfaces.front(), path);
    }
    if (!m_options.quiet) {
      std::printf("%s written: %s (t %.4f s)\n", skin ? "skin" : "surface", path, world.time);
    }
  } catch (const InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
  }
}

void LiveSession::save_now(const World& world, double time_step) {
  char path[1024];
  std::snprintf(path, sizeof path, "%s-%03d.state", m_options.save_prefix.c_str(), m_saves++);
  try {
    save_state(path, world, m_options.surfaces, time_step);
    if (!m_options.quiet) std::printf("state saved: %s (t %.4f s)\n", path, world.time);
  } catch (const InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
  }
}

bool LiveSession::observe_start() {
  if (!m_options.observer) return true;
  try {
    m_options.observer->start(m_core.world(), m_core.stepper(), m_core.time_step());
    return true;
  } catch (const InputError& e) {
    m_error = std::string("error: ") + e.what();
    m_status = 1;
    return false;
  }
}

void LiveSession::vtk_frame_now() {
  const World& world = m_core.world();
  if (!m_options.observer) {
    if (!m_options.quiet) std::printf("T: this session writes no VTK frames\n");
    return;
  }
  try {
    const std::string path = m_options.observer->vtk_frame(world);
    if (!m_options.quiet) {
      std::printf("vtk frame written: %s (t %.4f s, step %llu)\n", path.c_str(), world.time,
                  static_cast<unsigned long long>(world.step_count));
    }
  } catch (const InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());  // as P, E and K: the session goes on
  }
}

int LiveSession::finish(int status) {
  const World& w = m_core.world();
  if (m_options.observer) {  // the log's last row and the series' last frame, of the final world
    try {
      m_options.observer->finish(w, m_core.stepper());
    } catch (const InputError& e) {
      if (m_error.empty()) m_error = std::string("error: ") + e.what();
      status = 1;
    }
  }
  if (!m_error.empty()) std::fprintf(stderr, "%s\n", m_error.c_str());
  if (!m_options.record_path.empty()) {
    std::ostringstream out;
    out << "# sculpt key script: TIME KEY down|up (TIME in simulated seconds); TIME end\n";
    out << "# recorded over " << w.step_count << " steps\n";
    for (const KeyEvent& e : m_log) out << key_script_line(e) << "  # step " << e.step << "\n";
    out << key_script_end_line(w.time) << "\n";
    try {
      write_output_file(m_options.record_path, out.str(), "key record");  // checked after close
      if (!m_options.quiet) {
        std::printf("keys recorded: %s (%zu events)\n", m_options.record_path.c_str(), m_log.size());
      }
    } catch (const InputError& e) {
      std::fprintf(stderr, "error: %s\n", e.what());
      status = 1;
    }
  }
  if (!m_options.quiet) {
    const double real = wall();
    std::printf("steps: %llu\n", static_cast<unsigned long long>(w.step_count));
    std::printf("simulated time: %.6g s\n", w.time);
    std::printf("wall time: %.6g s\n", real);
    std::printf("ratio simulated/real: %.6g\n", real > 0 ? w.time / real : 0.0);
    std::printf("key events applied: %zu\n", m_log.size());
    if (m_frames_drawn > 0) {
      const double span = m_window_end - m_window_start;
      std::printf("frames drawn: %lld (%.1f a second; median frame %.1f ms)  updates shown: %.1f a second\n",
                  m_frames_drawn, span > 0 ? m_frames_drawn / span : 0.0, 1e3 * median(m_frame_times),
                  span > 0 ? m_updates_shown / span : 0.0);
    }
    for (std::size_t m = 0; m < m_core.manipulators().size(); ++m) {
      const Manipulator& man = m_core.manipulators()[m];
      const Vec3 p = man.box(w).min + 0.5 * (man.box(w).max - man.box(w).min);
      const Vec3 f = m_core.force(static_cast<int>(m));
      const Vec3 fs = m_core.smoothed_force(static_cast<int>(m));
      std::printf("%s: centre %.5f %.5f %.5f m  force %.4f %.4f %.4f N (last step; over %.1f s: %.4f %.4f %.4f N)\n",
                  man.name().c_str(), p.x(), p.y(), p.z(), f.x(), f.y(), f.z(), kForceSmoothing, fs.x(), fs.y(),
                  fs.z());
    }
    std::printf("connections: %u  components: %u\n", w.connections.size(), count_components(w));
    std::printf("state hash: %016llx\n", static_cast<unsigned long long>(state_hash(w)));
  }
  // The run's outputs: frames, the end state CSV, --export/--export-points/--save.
  try {
    if (m_recorder) {
      m_recorder->finish();
      if (!m_options.quiet) {
        std::printf("frames: %lld written to %s (every %lld steps, %dx%d)\n", m_recorder->frames(),
                    m_options.frames_dir.c_str(), m_frame_every, m_options.frame_width, m_options.frame_height);
      }
    }
    if (!m_options.state_out.empty()) {
      write_state_csv(w, m_options.state_out);
      if (!m_options.quiet) std::printf("state written to %s\n", m_options.state_out.c_str());
    }
    if (m_options.at_end) m_options.at_end(w, m_options.surfaces, m_core.stepper().last_time_step());
  } catch (const InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    status = 1;
  }
  return status;
}

}  // namespace sculpt
