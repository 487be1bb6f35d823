// Surfaces of the material as DrawMeshes, for any renderer: an imported
// mesh's deformed surface, or the skin (skin.h) of any material.
// SceneBuilder::build leaves DrawScene::meshes alone, so a caller fills them
// after building (or hands them to FrameRecorder::set_meshes).
#pragma once

#include <sculpt/draw_scene.h>
#include <sculpt/skin.h>
#include <sculpt/surface_binding.h>
#include <sculpt/world.h>

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace sculpt {

/// How the material (objects outside rigid groups) is drawn.
enum class MaterialLook : std::uint8_t {
  kSkin,     ///< its surface only: the skin, or an imported mesh's own surface
  kSpheres,  ///< its objects as spheres only
  kBoth,     ///< the surface and the spheres
};

/// The look named "skin", "spheres" or "both"; false for any other name.
bool material_look_from_name(const std::string& name, MaterialLook& look);
/// The name of a look ("skin", "spheres", "both").
const char* material_look_name(MaterialLook look);

/// What stands for the material's surface and how it is drawn.
struct MaterialDrawOptions {
  MaterialLook look = MaterialLook::kSkin;
  bool bound_surface = true;  ///< with imported meshes: their own bound surfaces (false: the skin)
  SkinOptions skin;           ///< how the skin is built
  int supersample = 0;        ///< anti-aliasing, samples per pixel side (SceneOptions::supersample); 0: the default
  bool edge_filter = false;   ///< anti-aliasing by the edge filter (SceneOptions::edge_filter), supersample 1
  bool shadows = true;        ///< shadows straight down (SceneOptions::shadows): on the ground, and the tools' on the material
};

/// The anti-aliasing of pictures (render, frames) into `scene`: what `options`
/// ask, or by default kDefaultSupersample samples a pixel side; and their shadows.
inline void set_picture_antialias(SceneOptions& scene, const MaterialDrawOptions& options) {
  scene.supersample = options.edge_filter ? 1 : options.supersample > 0 ? options.supersample : kDefaultSupersample;
  scene.edge_filter = options.edge_filter;
  scene.shadows = options.shadows;
}

/// The anti-aliasing of the window (and its shots) into `scene`: what
/// `options` ask, or by default kWindowSupersample and kWindowEdgeFilter; and its shadows.
inline void set_window_antialias(SceneOptions& scene, const MaterialDrawOptions& options) {
  const bool asked = options.edge_filter || options.supersample > 0;
  scene.supersample = options.edge_filter ? 1 : asked ? options.supersample : kWindowSupersample;
  scene.edge_filter = asked ? options.edge_filter : kWindowEdgeFilter;
  scene.shadows = options.shadows;
}

/// True when `options` draw the material as spheres too (SceneOptions::material_spheres).
inline bool draws_material_spheres(const MaterialDrawOptions& options) {
  return options.look != MaterialLook::kSkin;
}

/// True when the material's surface comes from the skin (not from `surfaces`).
inline bool uses_skin(const MaterialDrawOptions& options, const std::vector<Surface>& surfaces) {
  return surfaces.empty() || !options.bound_surface;
}

/// Fills `out` with the surface bound to `world` as it is now; `deformer`
/// keeps its buffers from one call to the next.
void surface_draw_mesh(const World& world, const Surface& surface, SurfaceDeformer& deformer, DrawMesh& out);

/// Fills `out` with the skin: one DrawMesh per material, in its colour.
void skin_draw_meshes(const World& world, const Skin& skin, std::vector<DrawMesh>& out);

/// The meshes that stand for the material's surface in `world` now, for
/// `options` (none in MaterialLook::kSpheres): the deformed `surfaces`, or the skin.
void material_draw_meshes(const World& world, const std::vector<Surface>& surfaces, const MaterialDrawOptions& options,
                          std::vector<DrawMesh>& out);

/// True when `a` and `b` have the same skin (build_skin): the same objects
/// outside rigid groups at the same places (bit for bit; the groups, which
/// have no skin, may have moved), the same radii, groups and materials (and
/// materials' colours), the same connections of the same kinds and tolerances.
bool same_skin_inputs(const World& a, const World& b);

/// Builds the skin's meshes on a thread of its own, so that a window's frame
/// never waits for a rebuild: the frame shows the latest finished skin while
/// the next one is built from a newer state.
class SkinWorker {
 public:
  SkinWorker();
  /// Stops the thread (after the build in hand).
  ~SkinWorker();
  SkinWorker(const SkinWorker&) = delete;
  SkinWorker& operator=(const SkinWorker&) = delete;

  /// Hands a copy of `world` to the thread when it is idle; returns false (and
  /// copies nothing) while it is still building the previous one, or resting
  /// after it for as long as it took (at most half a core goes to the skin),
  /// or when `world` has the skin of the last one handed over
  /// (same_skin_inputs): the material has not moved. Each finished build's
  /// meshes get a new DrawMesh::version.
  bool submit(const World& world, const SkinOptions& options);
  /// Moves the latest finished meshes into `out` when there are new ones since
  /// the last call; returns whether it did.
  bool take(std::vector<DrawMesh>& out);
  /// Waits for the build in hand (if any) to finish.
  void wait();
  /// Wall time of the last finished build, s.
  double last_build_seconds() const;

 private:
  void loop();

  mutable std::mutex m_mutex;
  std::condition_variable m_cv;
  World m_world;                 // the state being built (owned by the thread while busy)
  SkinOptions m_options;
  bool m_busy = false, m_stop = false, m_fresh = false;
  bool m_built = false;          // m_world holds the last state handed over
  std::vector<DrawMesh> m_done;  // the latest finished meshes
  double m_seconds = 0.0;
  std::chrono::steady_clock::time_point m_ready_at{};  // no new build before this
  std::thread m_thread;
};

}  // namespace sculpt
