// What a session shows (View, session_view.h): the camera keys, mouse picking,
// the tools' cues over the rendered scene.
#include "session_view.h"

#include <sculpt/manipulator.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>

namespace sculpt {

View::View(int width, int height) : m_width(width), m_height(height) {}
View::~View() = default;

std::vector<std::string> View::key_map() {
  return {
      "1 2 3          select tool 1, 2, 3 (or click a tool)",
      "Left Right     move it left / right on screen",
      "Up Down        up / down on screen",
      "PgUp PgDn      toward / away from the camera",
      "Shift (held)   five times faster",
      "Ctrl+Z         undo; Ctrl+Y or Ctrl+Shift+Z redo; Home: back to the start",
      "R              re-normalize: rest lengths := current lengths",
      "F              fix / free the material inside the selected block",
      "G              gravity on / off",
      "M              colouring: material, strain, load",
      "Space          pause / resume",
      "P              save the frame as PNG",
      "E              export the surface (.obj: the skin, or the imported mesh's)",
      "V              draw the material as skin, spheres or both, in turn",
      "K              save the whole state (.state; continue with --load)",
      "T              write a VTK frame (ParaView; into --vtk DIR or sculpt-vtk/)",
      "left drag      on material or a tool: pull it; elsewhere: orbit",
      "right drag     orbit the camera; wheel: zoom",
      "A D W S        orbit the camera; + - zoom; C reset the view",
      "H              show / hide this key map",
      "Esc            quit",
  };
}

bool View::handle_key(Key key, bool down) {
  if (!down) return key == Key::kA || key == Key::kD || key == Key::kW || key == Key::kS ||
                    key == Key::kPlus || key == Key::kMinus || key == Key::kC || key == Key::kH ||
                    key == Key::kM || key == Key::kV;
  constexpr double kStep = 0.1745329;  // 10 degrees
  switch (key) {
    case Key::kA: m_camera.orbit(-kStep, 0.0); return true;
    case Key::kD: m_camera.orbit(kStep, 0.0); return true;
    case Key::kW: m_camera.orbit(0.0, kStep); return true;
    case Key::kS: m_camera.orbit(0.0, -kStep); return true;
    case Key::kPlus: m_camera.zoom(1.2); return true;
    case Key::kMinus: m_camera.zoom(1.0 / 1.2); return true;
    case Key::kC: m_fitted = false; return true;
    case Key::kH: m_help = !m_help; return true;
    case Key::kM:
      m_color_mode = m_color_mode == ColorMode::kMaterial ? ColorMode::kStrain
                     : m_color_mode == ColorMode::kStrain ? ColorMode::kLoad
                                                          : ColorMode::kMaterial;
      return true;
    case Key::kV:
      m_draw.look = m_draw.look == MaterialLook::kSkin      ? MaterialLook::kSpheres
                    : m_draw.look == MaterialLook::kSpheres ? MaterialLook::kBoth
                                                            : MaterialLook::kSkin;
      return true;
    default: return false;
  }
}

void View::set_draw(const MaterialDrawOptions& draw, bool async) {
  m_draw = draw;
  m_async_skin = async;
}

void View::drag(double dx, double dy) { m_camera.orbit(-0.01 * dx, 0.01 * dy); }

void View::wheel(double clicks) { m_camera.zoom(std::pow(1.1, clicks)); }

void View::resize(int width, int height) {
  m_width = std::clamp(width, 1, kMaxImageSize);
  m_height = std::clamp(height, 1, kMaxImageSize);
  if (m_renderer) m_renderer->resize(m_width, m_height);
}

Index View::pick(const World& world, double x, double y, Vec3& hit) const {
  const Vec3 eye = m_camera.eye();
  const Vec3 dir = m_camera.pixel_ray(x, y, m_width, m_height);
  const ObjectStore& o = world.objects;
  Index best = kNoIndex;
  double best_t = std::numeric_limits<double>::infinity();
  for (Index i = 0; i < o.size(); ++i) {
    const Vec3 c = o.position[i] - eye;
    const double along = c.dot(dir);
    const double h = o.radius[i] * o.radius[i] - (c - along * dir).squaredNorm();
    if (h < 0.0) continue;
    const double t = along - std::sqrt(h);
    if (t > 0.0 && t < best_t) {
      best_t = t;
      best = i;
    }
  }
  if (best != kNoIndex) hit = eye + best_t * dir;
  return best;
}

Vec3 View::point_on_view_plane(double x, double y, const Vec3& through) const {
  const Vec3 eye = m_camera.eye();
  const Vec3 dir = m_camera.pixel_ray(x, y, m_width, m_height);
  const Vec3 n = m_camera.forward();
  const double denom = dir.dot(n);
  if (std::abs(denom) < 1e-9) return through;
  return eye + ((through - eye).dot(n) / denom) * dir;
}

namespace {

using Rgba = std::array<std::uint8_t, 4>;
constexpr Rgba kSelect{250, 215, 60, 255};     // sRGB, the selected tool
constexpr Rgba kArrow{255, 70, 60, 255};
constexpr Rgba kContact{255, 140, 0, 255};

Eigen::Vector2f pixel_of(const Camera& camera, const Vec3& p, int w, int h, bool& ok) {
  const std::optional<PixelPoint> q = camera.project(p, w, h);
  ok = q.has_value();
  return q ? Eigen::Vector2f(static_cast<float>(q->x), static_cast<float>(q->y)) : Eigen::Vector2f::Zero();
}

}  // namespace

// The tools' cues, over everything: the selected tool's outline (seen through
// the material), its drop line to the ground, the contact patches, each
// tool's smoothed force as an arrow with its value, the mouse spring, and the
// axis gizmo.
void View::draw_tools(const SessionFrame& f) {
  const int w = m_width, h = m_height;
  const float px = std::max(1.0f, std::round(h / 360.0f));  // line width unit
  std::vector<DrawOverlayVertex>& ov = m_scene.overlay;
  const World& world = f.world;
  const std::vector<Index> tool_of_group = manipulator_of_group(world);
  bool ok = false, ok2 = false;
  for (DrawBox& box : m_scene.boxes) {
    if (box.group >= tool_of_group.size() || tool_of_group[box.group] == kNoIndex) continue;
    const std::size_t m = tool_of_group[box.group];
    const bool selected = static_cast<int>(m) == f.selected;
    if (selected) {
      box.color = Eigen::Vector3f(0.95f, 0.72f, 0.1f);
      // Outline: the 12 edges, drawn over the material so a hidden tool shows.
      Vec3 corner[8];
      Eigen::Vector2f q[8];
      bool all = true;
      for (int k = 0; k < 8; ++k) {
        Eigen::Vector3f c = box.center;
        for (int a = 0; a < 3; ++a) c += box.axes.col(a) * (((k >> a) & 1) ? box.half_extent[a] : -box.half_extent[a]);
        corner[k] = c.cast<double>();
        q[k] = pixel_of(m_camera, corner[k], w, h, ok);
        all = all && ok;
      }
      if (all) {
        for (int k = 0; k < 8; ++k) {
          for (int a = 0; a < 3; ++a) {
            const int j = k | (1 << a);
            if (j != k) overlay_line(ov, q[k], q[j], 2.0f * px, kSelect);
          }
        }
      }
      // Drop line to the ground under the tool's centre.
      const Vec3 c = box.center.cast<double>();
      const Vec3 ground(c.x(), c.y(), m_scene.ground.z);
      const Eigen::Vector2f a = pixel_of(m_camera, c, w, h, ok), b = pixel_of(m_camera, ground, w, h, ok2);
      if (ok && ok2) {
        const Eigen::Vector2f d = b - a;
        const int dashes = 12;
        for (int k = 0; k < dashes; k += 2) {
          overlay_line(ov, a + d * (float(k) / dashes), a + d * (float(k + 1) / dashes), px, Rgba{250, 215, 60, 160});
        }
        overlay_rect(ov, b - Eigen::Vector2f(3 * px, 1 * px), b + Eigen::Vector2f(3 * px, 1 * px), Rgba{250, 215, 60, 200});
      }
    }
    // The felt force: an arrow whose length grows with the square root of |F|
    // (0.1 N and 10 N both readable), the value at its tip.
    if (m < f.smoothed.size()) {
      const Vec3 F = f.smoothed[m];
      const double n = F.norm();
      if (n > 0.005) {
        const Eigen::Vector2f a = pixel_of(m_camera, box.center.cast<double>(), w, h, ok);
        const Eigen::Vector2f b = pixel_of(m_camera, box.center.cast<double>() + 0.01 * F / n, w, h, ok2);
        if (ok && ok2 && (b - a).norm() > 0.5f) {
          const float len = std::min(45.0f * px * static_cast<float>(std::sqrt(n)), 160.0f * px);
          const Eigen::Vector2f tip = a + (b - a).normalized() * std::max(len, 12.0f * px);
          overlay_arrow(ov, a, tip, 2.5f * px, 9.0f * px, kArrow);
          char text[32];
          std::snprintf(text, sizeof text, "%.2f N", n);
          m_scene.labels.push_back(DrawLabel{tip + Eigen::Vector2f(4 * px, -4 * px), text, Rgba{255, 235, 225, 255}, true});
        }
      }
    }
  }
  // Contact patches: where a tool's sphere touches the material.
  const ConnectionStore& con = world.connections;
  const ObjectStore& obj = world.objects;
  for (Index c = 0; c < con.size(); ++c) {
    if (con.kind[c] != ConnectionKind::kContact) continue;
    const Index ga = obj.group[con.a[c]], gb = obj.group[con.b[c]];
    const bool ta = ga < tool_of_group.size() && tool_of_group[ga] != kNoIndex;
    const bool tb = gb < tool_of_group.size() && tool_of_group[gb] != kNoIndex;
    if (ta == tb) continue;
    const Index material = ta ? con.b[c] : con.a[c], tool = ta ? con.a[c] : con.b[c];
    const Vec3 d = (obj.position[tool] - obj.position[material]).normalized();
    const Eigen::Vector2f p = pixel_of(m_camera, obj.position[material] + obj.radius[material] * d, w, h, ok);
    if (ok) overlay_rect(ov, p - Eigen::Vector2f(2 * px, 2 * px), p + Eigen::Vector2f(2 * px, 2 * px), kContact);
  }
  // The mouse spring.
  if (f.grabbed != kNoIndex && f.grabbed < obj.size()) {
    const Eigen::Vector2f a = pixel_of(m_camera, obj.position[f.grabbed], w, h, ok);
    const Eigen::Vector2f b = pixel_of(m_camera, f.grab_target, w, h, ok2);
    if (ok && ok2) {
      overlay_line(ov, a, b, 1.5f * px, Rgba{120, 220, 255, 255});
      overlay_rect(ov, b - Eigen::Vector2f(3 * px, 3 * px), b + Eigen::Vector2f(3 * px, 3 * px), Rgba{120, 220, 255, 255});
    }
  }
  // Axis gizmo, bottom left: the world axes as seen from here.
  const Eigen::Vector2f origin(40.0f * px, h - 40.0f * px);
  const Rgba axis_color[3] = {{235, 80, 70, 255}, {90, 210, 90, 255}, {90, 140, 255, 255}};
  const char* axis_name[3] = {"x", "y", "z"};
  for (int a = 0; a < 3; ++a) {
    const Vec3 e = Vec3::Unit(a);
    const Eigen::Vector2f d(static_cast<float>(e.dot(m_camera.right())), static_cast<float>(-e.dot(m_camera.up())));
    const Eigen::Vector2f tip = origin + 28.0f * px * d;
    overlay_arrow(ov, origin, tip, 2.0f * px, 6.0f * px, axis_color[a]);
    m_scene.labels.push_back(DrawLabel{tip + 4.0f * px * d + Eigen::Vector2f(-2 * px, -4 * px), axis_name[a], axis_color[a]});
  }
  append_color_legend(m_scene, SceneOptions{m_color_mode}, w, h);
}

const Image& View::render(const SessionFrame& f, double update_hz) {
  const auto t0 = std::chrono::steady_clock::now();
  m_phases.clear();
  auto phase_at = t0;
  const auto phase = [&](const char* name) {
    const auto now = std::chrono::steady_clock::now();
    m_phases.push_back({name, 1e3 * std::chrono::duration<double>(now - phase_at).count()});
    phase_at = now;
  };
  if (!m_renderer) m_renderer = std::make_unique<Renderer>(m_width, m_height);
  m_renderer->set_pass_timing(m_pass_timing);
  // Strain and load colour the objects, and the skin has one colour per
  // material: coloured so, the skin is drawn as spheres (M back to material
  // brings it back).
  MaterialDrawOptions draw = m_draw;
  const bool spheres_for_colour = m_color_mode != ColorMode::kMaterial && draw.look == MaterialLook::kSkin;
  if (spheres_for_colour) draw.look = MaterialLook::kSpheres;
  SceneOptions options;
  options.color_mode = m_color_mode;
  options.legend_line = false;  // the colour bar (append_color_legend) says it
  options.material_spheres = draws_material_spheres(draw);
  set_window_antialias(options, draw);
  OverlayInfo info;
  info.real_time = f.real_time;
  info.sim_real_ratio = f.ratio;
  info.steps_per_second = f.steps_per_second;
  info.frames_per_second = update_hz;
  // The material's surface: imported meshes' own, deformed with it, or the skin.
  const std::vector<Surface> none;
  const std::vector<Surface>& surfaces = m_surfaces ? *m_surfaces : none;
  if (draw.look == MaterialLook::kSpheres) {
    m_scene.meshes.clear();
  } else if (!uses_skin(draw, surfaces)) {
    m_scene.meshes.resize(surfaces.size());
    for (std::size_t i = 0; i < surfaces.size(); ++i) surface_draw_mesh(f.world, surfaces[i], m_deformer, m_scene.meshes[i]);
  } else if (!m_async_skin) {
    skin_draw_meshes(f.world, build_skin(f.world, draw.skin), m_scene.meshes);
  } else {
    // The skin's thread builds from the newest state while this frame shows
    // the last one finished; until the first is, the spheres stand in.
    if (!m_skin) m_skin = std::make_unique<SkinWorker>();
    m_skin->take(m_skin_meshes);
    m_skin->submit(f.world, draw.skin);
    // Copied only when it is another skin than the scene holds (the versions).
    const auto same_version = [](const DrawMesh& a, const DrawMesh& b) { return a.version == b.version; };
    if (m_scene.meshes.size() != m_skin_meshes.size() ||
        !std::equal(m_skin_meshes.begin(), m_skin_meshes.end(), m_scene.meshes.begin(), same_version)) {
      m_scene.meshes = m_skin_meshes;
    }
    if (m_skin_meshes.empty()) options.material_spheres = true;
  }
  phase("view: surface");
  m_builder.build(f.world, options, &info, m_scene, m_fitted);
  phase("view: scene build");
  if (!m_fitted) {
    m_camera = fit_camera(m_scene.bounds, static_cast<double>(m_width) / m_height);
    m_fitted = true;
  }
  char line[200];
  std::vector<std::string> lines;
  if (f.ratio_target > 0.0) {
    std::snprintf(line, sizeof line, "ratio %.3g (asked %.3g)   update rate %.1f Hz   %s%s",
                  f.ratio, f.ratio_target, update_hz, f.paused ? "PAUSED   " : "",
                  f.gravity ? "gravity on" : "gravity off");
  } else {
    std::snprintf(line, sizeof line, "as fast as possible   %s%s", f.paused ? "PAUSED   " : "",
                  f.gravity ? "gravity on" : "gravity off");
  }
  lines.emplace_back(line);
  if (f.ratio_target > 0.0 && !f.paused &&
      ((std::isfinite(f.ratio) && f.ratio < kMinRatio) || (std::isfinite(update_hz) && update_hz < kMinUpdateHz))) {
    std::snprintf(line, sizeof line, "WARNING: below the paper's bounds (ratio %.2g, %.0f Hz)", kMinRatio,
                  kMinUpdateHz);
    lines.emplace_back(line);
  }
  // The selected tool: where it is and how it moves.
  for (std::size_t m = 0; m < f.forces.size(); ++m) {
    const Vec3 F = m < f.smoothed.size() ? f.smoothed[m] : f.forces[m];
    std::snprintf(line, sizeof line, "%c %zu: force %.3f N  (%.2f %.2f %.2f)%s",
                  static_cast<int>(m) == f.selected ? '>' : ' ', m + 1, F.norm(), F.x(), F.y(), F.z(),
                  f.held[m] ? "  holds material" : "");
    lines.emplace_back(line);
  }
  if (f.selected >= 0 && static_cast<std::size_t>(f.selected) < f.centers.size()) {
    const Vec3& c = f.centers[static_cast<std::size_t>(f.selected)];
    if (f.move_direction.squaredNorm() > 0.0) {
      std::snprintf(line, sizeof line, "tool %d at %.4f %.4f %.4f m   moving %.1f cm/s%s", f.selected + 1, c.x(),
                    c.y(), c.z(), 100.0 * f.move_speed * f.move_direction.norm(), f.blocked ? "  BLOCKED by a tool" : "");
    } else {
      std::snprintf(line, sizeof line, "tool %d at %.4f %.4f %.4f m", f.selected + 1, c.x(), c.y(), c.z());
    }
    lines.emplace_back(line);
  }
  std::snprintf(line, sizeof line, "colour: %s%s (M)   undo %zu  redo %zu",
                m_color_mode == ColorMode::kMaterial ? "material" : m_color_mode == ColorMode::kStrain ? "strain" : "load",
                spheres_for_colour ? ", drawn as spheres" : "", f.undo_levels, f.redo_levels);
  lines.emplace_back(line);
  if (!f.action.empty()) lines.push_back(f.action);
  if (m_help) {
    lines.emplace_back("keys:");
    for (const std::string& k : key_map()) lines.push_back("  " + k);
  } else {
    lines.emplace_back("H: keys");
  }
  m_scene.text.insert(m_scene.text.end(), lines.begin(), lines.end());
  draw_tools(f);
  phase("view: overlay, cues");
  const Image& image = m_renderer->render(m_scene, m_camera);
  phase("view: render");
  for (const RenderPassTime& p : m_renderer->pass_times()) m_phases.push_back(p);
  m_frame_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return image;
}

}  // namespace sculpt
