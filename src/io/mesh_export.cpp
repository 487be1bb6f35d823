// Mesh export through assimp's exporter; point clouds as ASCII PLY.
// Files are written next to their target and renamed into place, so a failed
// export leaves an existing file as it was.
#include "text_file.h"
#include <sculpt/mesh_export.h>
#include <sculpt/errors.h>

#include <assimp/Exporter.hpp>
#include <assimp/scene.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>

namespace sculpt {
namespace {

void rename_into_place(const std::string& tmp, const std::string& path) {
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string reason = std::strerror(errno);
    std::remove(tmp.c_str());
    throw InputError("cannot write '" + path + "': " + reason);
  }
}

}  // namespace

std::string export_format_for(const std::string& path) {
  const std::string ext = extension_of(path);
  if (ext == "obj") return "objnomtl";
  if (ext == "stl") return "stlb";
  if (ext == "ply") return "plyb";
  if (ext == "glb") return "glb2";
  if (ext == "gltf") return "gltf2";
  return {};
}

void export_mesh(const TriangleMesh& mesh, const std::string& path) {
  const std::string format = export_format_for(path);
  if (format.empty()) {
    throw InputError("cannot export to '" + path + "': unknown extension; use .obj, .stl, .ply, .glb or .gltf");
  }
  std::vector<Vec3> normals(mesh.positions.size(), Vec3::Zero());
  for (const auto& t : mesh.triangles) {
    const Vec3 n = (mesh.positions[t[1]] - mesh.positions[t[0]]).cross(mesh.positions[t[2]] - mesh.positions[t[0]]);
    for (Index v : t) normals[v] += n;
  }
  // The scene owns what it points to: aiScene's destructor frees it all.
  aiScene scene;
  scene.mRootNode = new aiNode();
  scene.mRootNode->mName = "surface";
  scene.mRootNode->mMeshes = new unsigned[1]{0};
  scene.mRootNode->mNumMeshes = 1;
  scene.mMaterials = new aiMaterial*[1]{new aiMaterial()};
  scene.mNumMaterials = 1;
  aiMesh* m = new aiMesh();
  scene.mMeshes = new aiMesh*[1]{m};
  scene.mNumMeshes = 1;
  m->mName = "surface";
  m->mMaterialIndex = 0;
  m->mPrimitiveTypes = aiPrimitiveType_TRIANGLE;
  m->mNumVertices = static_cast<unsigned>(mesh.positions.size());
  m->mVertices = new aiVector3D[m->mNumVertices];
  m->mNormals = new aiVector3D[m->mNumVertices];
  for (unsigned v = 0; v < m->mNumVertices; ++v) {
    const Vec3& p = mesh.positions[v];
    const double len = normals[v].norm();
    const Vec3 n = len > 0.0 ? Vec3(normals[v] / len) : Vec3::UnitZ();
    m->mVertices[v] = aiVector3D(static_cast<ai_real>(p.x()), static_cast<ai_real>(p.y()), static_cast<ai_real>(p.z()));
    m->mNormals[v] = aiVector3D(static_cast<ai_real>(n.x()), static_cast<ai_real>(n.y()), static_cast<ai_real>(n.z()));
  }
  m->mNumFaces = static_cast<unsigned>(mesh.triangles.size());
  m->mFaces = new aiFace[m->mNumFaces];
  for (unsigned f = 0; f < m->mNumFaces; ++f) {
    m->mFaces[f].mNumIndices = 3;
    m->mFaces[f].mIndices = new unsigned[3]{mesh.triangles[f][0], mesh.triangles[f][1], mesh.triangles[f][2]};
  }
  const std::string tmp = path + ".tmp." + extension_of(path);
  Assimp::Exporter exporter;
  if (exporter.Export(&scene, format, tmp) != aiReturn_SUCCESS) {
    std::remove(tmp.c_str());
    throw InputError("cannot export to '" + path + "': " + exporter.GetErrorString());
  }
  rename_into_place(tmp, path);
}

void export_surface(const World& world, const Surface& surface, const std::string& path) {
  export_mesh(deformed_mesh(world, surface), path);
}

void export_point_cloud(const World& world, const std::string& path) {
  const std::string tmp = path + ".tmp";
  {
    std::FILE* f = std::fopen(tmp.c_str(), "w");
    if (f == nullptr) throw InputError("cannot write '" + path + "': " + std::strerror(errno));
    std::fprintf(f, "ply\nformat ascii 1.0\ncomment sculpt objects: centre and radius, m\n");
    std::fprintf(f, "element vertex %u\nproperty double x\nproperty double y\nproperty double z\n",
                 world.objects.size());
    std::fprintf(f, "property double radius\nend_header\n");
    for (Index i = 0; i < world.objects.size(); ++i) {
      const Vec3& p = world.objects.position[i];
      std::fprintf(f, "%.17g %.17g %.17g %.17g\n", p.x(), p.y(), p.z(), world.objects.radius[i]);
    }
    const bool ok = std::ferror(f) == 0;
    if (std::fclose(f) != 0 || !ok) {
      std::remove(tmp.c_str());
      throw InputError("cannot write '" + path + "': " + std::strerror(errno));
    }
  }
  rename_into_place(tmp, path);
}

}  // namespace sculpt
