// What a session writes of its own (SessionOutputs, session_outputs.h):
// --frames, P's shots, E's exports, K's saves, the key record, and at the end
// --state-out and the run's outputs.
#include "session_outputs.h"

#include <sculpt/draw_surface.h>
#include <sculpt/errors.h>
#include <sculpt/frame_every.h>
#include <sculpt/mesh_export.h>
#include <sculpt/output_file.h>
#include <sculpt/png_file.h>
#include <sculpt/skin.h>
#include <sculpt/sphere_file.h>
#include <sculpt/state_file.h>

#include <cstdio>
#include <sstream>
#include <string>

namespace sculpt {

namespace {

// PREFIX-NNN.EXT with NNN the count so far, which goes up by one.
std::string numbered_path(const std::string& prefix, int& count, const char* extension) {
  char path[1024];
  std::snprintf(path, sizeof path, "%s-%03d.%s", prefix.c_str(), count++, extension);
  return path;
}

}  // namespace

void SessionOutputs::start_frames(const World& world, double time_step) {
  if (m_options.frames_dir.empty()) return;
  FrameRecorderOptions fo;
  fo.directory = m_options.frames_dir;
  fo.width = m_options.frame_width;
  fo.height = m_options.frame_height;
  fo.scene.color_mode = m_options.color_mode;
  fo.scene.material_spheres = draws_material_spheres(m_options.draw);
  set_picture_antialias(fo.scene, m_options.draw);
  m_recorder = std::make_unique<FrameRecorder>(fo);  // throws InputError, RenderError
  m_frame_every = m_options.frames_every > 0 ? m_options.frames_every : default_frame_every(time_step);
  m_first_step = world.step_count;
}

bool SessionOutputs::frame_due(const World& world) const {
  return m_recorder && (world.step_count - m_first_step) % m_frame_every == 0;
}

void SessionOutputs::record_frame(const World& world, const OverlayInfo& info) {
  // What a plain run's frames show for --draw: the skin by default, an
  // imported mesh's own surface, or the spheres alone.
  std::vector<DrawMesh> meshes;
  if (m_options.draw.look != MaterialLook::kSpheres) {
    if (uses_skin(m_options.draw, m_options.surfaces)) {
      skin_draw_meshes(world, build_skin(world, m_options.draw.skin), meshes);
    } else {
      meshes.resize(m_options.surfaces.size());
      for (std::size_t i = 0; i < meshes.size(); ++i) {
        surface_draw_mesh(world, m_options.surfaces[i], m_frame_deformer, meshes[i]);
      }
    }
  }
  m_recorder->set_meshes(std::move(meshes));
  m_recorder->record(world, info);
}

void SessionOutputs::save_shot(const Image& image, double time) {
  const std::string path = numbered_path(m_options.shot_prefix, m_shots, "png");
  try {
    write_png(path, image, 6);
    if (!m_options.quiet) std::printf("frame saved: %s (t %.4f s)\n", path.c_str(), time);
  } catch (const InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
  }
}

bool SessionOutputs::writes_file(const KeyEvent& event) {
  return event.down && (event.key == Key::kE || event.key == Key::kK);
}

void SessionOutputs::write_file(const KeyEvent& event, const World& world, double time_step) {
  if (event.key == Key::kE) export_now(world);
  if (event.key == Key::kK) save_now(world, time_step);
}

void SessionOutputs::export_now(const World& world) {
  const bool skin = uses_skin(m_options.draw, m_options.surfaces);
  const std::string path = numbered_path(m_options.export_prefix, m_exports, "obj");
  try {
    if (skin) {
      export_mesh(build_skin(world, m_options.draw.skin).mesh, path);
    } else {
      export_surface(world, m_options.surfaces.front(), path);
    }
    if (!m_options.quiet) {
      std::printf("%s written: %s (t %.4f s)\n", skin ? "skin" : "surface", path.c_str(), world.time);
    }
  } catch (const InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
  }
}

void SessionOutputs::save_now(const World& world, double time_step) {
  const std::string path = numbered_path(m_options.save_prefix, m_saves, "state");
  try {
    save_state(path, world, m_options.surfaces, time_step);
    if (!m_options.quiet) std::printf("state saved: %s (t %.4f s)\n", path.c_str(), world.time);
  } catch (const InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
  }
}

bool SessionOutputs::write_key_record(const std::vector<KeyEvent>& log, const World& world) const {
  if (m_options.record_path.empty()) return true;
  std::ostringstream out;
  out << "# sculpt key script: TIME KEY down|up (TIME in simulated seconds); TIME end\n";
  out << "# recorded over " << world.step_count << " steps\n";
  for (const KeyEvent& e : log) out << key_script_line(e) << "  # step " << e.step << "\n";
  out << key_script_end_line(world.time) << "\n";
  try {
    write_output_file(m_options.record_path, out.str(), "key record");  // checked after close
    if (!m_options.quiet) {
      std::printf("keys recorded: %s (%zu events)\n", m_options.record_path.c_str(), log.size());
    }
    return true;
  } catch (const InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return false;
  }
}

void SessionOutputs::finish(const World& world, double time_step) {
  if (m_recorder) {
    m_recorder->finish();
    if (!m_options.quiet) {
      std::printf("frames: %lld written to %s (every %lld steps, %dx%d)\n", m_recorder->frames(),
                  m_options.frames_dir.c_str(), m_frame_every, m_options.frame_width, m_options.frame_height);
    }
  }
  if (!m_options.state_out.empty()) {
    write_state_csv(world, m_options.state_out);
    if (!m_options.quiet) std::printf("state written to %s\n", m_options.state_out.c_str());
  }
  if (m_options.at_end) m_options.at_end(world, m_options.surfaces, time_step);
}

}  // namespace sculpt
