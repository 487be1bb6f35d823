// Deformed surfaces as DrawMeshes (draw_surface.h).
#include <sculpt/draw_surface.h>

namespace sculpt {

void surface_draw_mesh(const World& world, const Surface& surface, SurfaceDeformer& deformer, DrawMesh& out) {
  deformer.update(world, surface);
  const std::vector<Vec3>& p = deformer.positions();
  const std::vector<Vec3>& n = deformer.normals();
  out.positions.resize(p.size());
  out.normals.resize(n.size());
  for (std::size_t v = 0; v < p.size(); ++v) {
    out.positions[v] = p[v].cast<float>();
    out.normals[v] = n[v].cast<float>();
  }
  out.indices.resize(3 * surface.rest.triangles.size());
  for (std::size_t t = 0; t < surface.rest.triangles.size(); ++t) {
    for (int k = 0; k < 3; ++k) out.indices[3 * t + k] = surface.rest.triangles[t][k];
  }
  out.color = surface.color;
}

}  // namespace sculpt
