// What a session shows (session_view.cpp): the snapshot of the world the
// simulation hands over (SessionFrame) and the View that draws it: camera
// keys, mouse picking, the tools' cues and the overlay. Used by the window's
// render thread and by a headless session's shots; it reads a snapshot only,
// never the live world.
#pragma once

#include <sculpt/camera.h>
#include <sculpt/draw_scene.h>
#include <sculpt/draw_surface.h>
#include <sculpt/image.h>
#include <sculpt/key_script.h>
#include <sculpt/renderer.h>
#include <sculpt/surface_binding.h>
#include <sculpt/types.h>
#include <sculpt/world.h>

#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace sculpt {

/// The paper's bounds: simulated/real ratio and update rate below which the overlay warns.
inline constexpr double kMinRatio = 0.1;
inline constexpr double kMinUpdateHz = 10.0;  ///< updates per wall second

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
  std::uint64_t keys = 0;         ///< keyboard events of the window applied before this state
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
  /// The last frame's phases (the skin's hand-over, the scene's build, the
  /// overlay and the tools' cues, then the renderer's passes when
  /// set_pass_timing is on), ms.
  const std::vector<RenderPassTime>& last_phases() const { return m_phases; }
  /// Times the renderer's passes too (Renderer::set_pass_timing: slower).
  void set_pass_timing(bool on) { m_pass_timing = on; }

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
  std::vector<RenderPassTime> m_phases;
  bool m_pass_timing = false;
};

}  // namespace sculpt
