// Surfaces of the material as DrawMeshes (draw_surface.h).
#include <sculpt/draw_surface.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <map>

namespace sculpt {

bool material_look_from_name(const std::string& name, MaterialLook& look) {
  for (MaterialLook l : {MaterialLook::kSkin, MaterialLook::kSpheres, MaterialLook::kBoth}) {
    if (name == material_look_name(l)) {
      look = l;
      return true;
    }
  }
  return false;
}

const char* material_look_name(MaterialLook look) {
  switch (look) {
    case MaterialLook::kSkin:
      return "skin";
    case MaterialLook::kSpheres:
      return "spheres";
    case MaterialLook::kBoth:
      return "both";
  }
  return "?";
}

namespace {

void to_draw_mesh(const std::vector<Vec3>& p, const std::vector<Vec3>& n, const std::vector<std::array<Index, 3>>& tris,
                  DrawMesh& out) {
  out.positions.resize(p.size());
  out.normals.resize(n.size());
  for (std::size_t v = 0; v < p.size(); ++v) {
    out.positions[v] = p[v].cast<float>();
    out.normals[v] = n[v].cast<float>();
  }
  out.indices.resize(3 * tris.size());
  for (std::size_t t = 0; t < tris.size(); ++t) {
    for (int k = 0; k < 3; ++k) out.indices[3 * t + k] = tris[t][k];
  }
}

template <class T>
bool same_array(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

}  // namespace

bool same_skin_inputs(const World& a, const World& b) {
  if (a.materials.size() != b.materials.size()) return false;
  for (std::size_t m = 0; m < a.materials.size(); ++m) {
    if (a.materials[m].color != b.materials[m].color) return false;
  }
  const ObjectStore& oa = a.objects;
  const ObjectStore& ob = b.objects;
  const ConnectionStore& ca = a.connections;
  const ConnectionStore& cb = b.connections;
  if (!(same_array(oa.radius, ob.radius) && same_array(oa.group, ob.group) && same_array(oa.material, ob.material) &&
        same_array(ca.a, cb.a) && same_array(ca.b, cb.b) && same_array(ca.kind, cb.kind) &&
        same_array(ca.tolerance, cb.tolerance))) {
    return false;
  }
  // The rigid groups (the tools) have no skin: where they are does not count.
  for (Index i = 0; i < oa.size(); ++i) {
    if (oa.group[i] == kNoGroup && oa.position[i] != ob.position[i]) return false;
  }
  return true;
}

void surface_draw_mesh(const World& world, const Surface& surface, SurfaceDeformer& deformer, DrawMesh& out) {
  deformer.update(world, surface);
  to_draw_mesh(deformer.positions(), deformer.normals(), surface.rest.triangles, out);
  out.color = surface.color;
  out.version = 0;  // deformed anew each time
}

void skin_draw_meshes(const World& world, const Skin& skin, std::vector<DrawMesh>& out) {
  std::vector<Vec3> normals;
  vertex_normals(skin.mesh.positions, skin.mesh.triangles, normals);
  // The pieces of one material share a mesh: pieces are contiguous runs of
  // vertices and triangles, so each material's mesh renumbers its vertices.
  std::map<Index, std::size_t> mesh_of_material;
  out.clear();
  std::vector<Index> local(skin.mesh.positions.size(), kNoIndex);
  for (Index p = 0; p < skin.pieces(); ++p) {
    const Index m = skin.piece_material[p];
    auto [it, added] = mesh_of_material.try_emplace(m, out.size());
    if (added) {
      out.emplace_back();
      out.back().color = m < world.materials.size() ? world.materials[m].color : Eigen::Vector3f(0.8f, 0.8f, 0.8f);
      out.back().closed = true;  // a level set's surface: closed, outward counter-clockwise
    }
    DrawMesh& d = out[it->second];
    for (Index t = skin.piece_triangles[p]; t < skin.piece_triangles[p + 1]; ++t) {
      for (Index v : skin.mesh.triangles[t]) {
        if (local[v] == kNoIndex) {
          local[v] = static_cast<Index>(d.positions.size());
          d.positions.push_back(skin.mesh.positions[v].cast<float>());
          d.normals.push_back(normals[v].cast<float>());
        }
        d.indices.push_back(local[v]);
      }
    }
  }
}

void material_draw_meshes(const World& world, const std::vector<Surface>& surfaces, const MaterialDrawOptions& options,
                          std::vector<DrawMesh>& out) {
  if (options.look == MaterialLook::kSpheres) {
    out.clear();
    return;
  }
  if (uses_skin(options, surfaces)) {
    skin_draw_meshes(world, build_skin(world, options.skin), out);
    return;
  }
  out.resize(surfaces.size());
  SurfaceDeformer deformer;
  for (std::size_t i = 0; i < surfaces.size(); ++i) surface_draw_mesh(world, surfaces[i], deformer, out[i]);
}

SkinWorker::SkinWorker() : m_thread([this] { loop(); }) {}

SkinWorker::~SkinWorker() {
  {
    std::lock_guard<std::mutex> lock(m_mutex);
    m_stop = true;
  }
  m_cv.notify_all();
  m_thread.join();
}

bool SkinWorker::submit(const World& world, const SkinOptions& options) {
  {
    std::lock_guard<std::mutex> lock(m_mutex);
    if (m_busy || std::chrono::steady_clock::now() < m_ready_at) return false;
    // The same objects where they were, the same bonds: the last skin stands.
    if (m_built && m_options.voxel == options.voxel && m_options.blend == options.blend &&
        m_options.smooth == options.smooth && same_skin_inputs(world, m_world)) {
      return false;
    }
    m_built = true;
    m_world = world;
    m_options = options;
    m_busy = true;
  }
  m_cv.notify_all();
  return true;
}

bool SkinWorker::take(std::vector<DrawMesh>& out) {
  std::lock_guard<std::mutex> lock(m_mutex);
  if (!m_fresh) return false;
  out.swap(m_done);
  m_fresh = false;
  return true;
}

void SkinWorker::wait() {
  std::unique_lock<std::mutex> lock(m_mutex);
  m_cv.wait(lock, [this] { return !m_busy; });
}

double SkinWorker::last_build_seconds() const {
  std::lock_guard<std::mutex> lock(m_mutex);
  return m_seconds;
}

void SkinWorker::loop() {
  std::vector<DrawMesh> meshes;
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(m_mutex);
      m_cv.wait(lock, [this] { return m_busy || m_stop; });
      if (m_stop) return;
    }
    // m_world and m_options belong to this thread until m_busy is cleared.
    const auto t0 = std::chrono::steady_clock::now();
    skin_draw_meshes(m_world, build_skin(m_world, m_options), meshes);
    for (DrawMesh& m : meshes) m.version = next_mesh_version();
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    {
      std::lock_guard<std::mutex> lock(m_mutex);
      m_done.swap(meshes);
      m_fresh = true;
      m_busy = false;
      m_seconds = seconds;
      // Rest as long as the build took (and a frame at least), so the skin
      // takes at most half a core from the simulation beside it.
      m_ready_at = std::chrono::steady_clock::now() +
                   std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                       std::chrono::duration<double>(std::max(seconds, 1.0 / 30.0)));
    }
    m_cv.notify_all();
  }
}

}  // namespace sculpt
