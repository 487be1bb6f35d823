// The deformed surface of an imported mesh as a DrawMesh, for any renderer:
// SceneBuilder::build leaves DrawScene::meshes alone, so a caller fills them
// after building (or hands them to FrameRecorder::set_meshes).
#pragma once

#include <sculpt/draw_scene.h>
#include <sculpt/surface_binding.h>
#include <sculpt/world.h>

namespace sculpt {

/// Fills `out` with the surface bound to `world` as it is now; `deformer`
/// keeps its buffers from one call to the next.
void surface_draw_mesh(const World& world, const Surface& surface, SurfaceDeformer& deformer, DrawMesh& out);

}  // namespace sculpt
