// Mesh export through assimp's exporter; point clouds as ASCII PLY.
// assimp exports to memory (ExportToBlob) and the bytes go through an
// OutputFile (output_file.h): a failed export leaves an existing file as it
// was, and a device is written, not replaced. A .gltf's buffer is the blob
// assimp names "bin": written as NAME.bin beside it, with the JSON's
// placeholder uri "$blobfile.bin" replaced by that name.
#include "text_file.h"
#include <sculpt/mesh_export.h>
#include <sculpt/errors.h>
#include <sculpt/output_file.h>

#include <assimp/Exporter.hpp>
#include <assimp/scene.h>

#include <algorithm>
#include <filesystem>
#include <stdlib.h>
#include <unistd.h>
#include <cerrno>
#include <cstring>

namespace sculpt {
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
  std::vector<Vec3> normals;
  vertex_normals(mesh.positions, mesh.triangles, normals);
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
    const Vec3& n = normals[v];
    m->mVertices[v] = aiVector3D(static_cast<ai_real>(p.x()), static_cast<ai_real>(p.y()), static_cast<ai_real>(p.z()));
    m->mNormals[v] = aiVector3D(static_cast<ai_real>(n.x()), static_cast<ai_real>(n.y()), static_cast<ai_real>(n.z()));
  }
  m->mNumFaces = static_cast<unsigned>(mesh.triangles.size());
  m->mFaces = new aiFace[m->mNumFaces];
  for (unsigned f = 0; f < m->mNumFaces; ++f) {
    m->mFaces[f].mNumIndices = 3;
    m->mFaces[f].mIndices = new unsigned[3]{mesh.triangles[f][0], mesh.triangles[f][1], mesh.triangles[f][2]};
  }
  Assimp::Exporter exporter;
  const aiExportDataBlob* blob = exporter.ExportToBlob(&scene, format);
  if (blob == nullptr) throw InputError("cannot export to '" + path + "': " + exporter.GetErrorString());
  std::string main(static_cast<const char*>(blob->data), blob->size);
  for (const aiExportDataBlob* extra = blob->next; extra != nullptr; extra = extra->next) {
    const std::string name = extra->name.C_Str();
    if (format != "gltf2" || name != "bin") {
      throw InputError("cannot export to '" + path + "': assimp made an unexpected extra file '" + name + "'");
    }
    // NAME.gltf's buffer: NAME.bin in the same folder, referred to by its file name.
    const std::string bin_path = path.substr(0, path.size() - extension_of(path).size()) + "bin";
    const std::string bin_name = bin_path.substr(bin_path.find_last_of('/') + 1);
    const std::string placeholder = "\"$blobfile.bin\"";
    const std::size_t at = main.find(placeholder);
    if (at == std::string::npos) throw InputError("cannot export to '" + path + "': no buffer reference in assimp's glTF");
    main.replace(at, placeholder.size(), "\"" + bin_name + "\"");
    write_output_file(bin_path, std::string_view(static_cast<const char*>(extra->data), extra->size), "mesh buffer");
  }
  write_output_file(path, main, "mesh");
}

void check_export_target(const std::string& path) {
  if (export_format_for(path).empty()) {
    throw InputError("cannot export to '" + path + "': unknown extension; use .obj, .stl, .ply, .glb or .gltf");
  }
  check_writable(path);
}

void check_writable(const std::string& path) {
  const std::filesystem::path target(path);
  std::error_code ec;
  if (std::filesystem::is_directory(target, ec)) throw InputError("cannot write '" + path + "': it is a directory");
  // A character device or a FIFO is written directly (output_file.h): it only needs to be writable.
  const std::filesystem::file_status status = std::filesystem::status(target, ec);
  if (std::filesystem::is_character_file(status) || std::filesystem::is_fifo(status)) {
    if (access(path.c_str(), W_OK) != 0) throw InputError("cannot write '" + path + "': " + write_failure_reason(errno));
    return;
  }
  const std::filesystem::path dir = target.parent_path().empty() ? std::filesystem::path(".") : target.parent_path();
  if (!std::filesystem::is_directory(dir, ec)) {
    throw InputError("cannot write '" + path + "': no directory '" + dir.string() + "'");
  }
  // Try the folder as the export will: a file created beside the target.
  std::string probe = (dir / ".sculpt-probe-XXXXXX").string();
  const int fd = mkstemp(probe.data());
  if (fd < 0) throw InputError("cannot write '" + path + "': " + write_failure_reason(errno));
  close(fd);
  std::remove(probe.c_str());
}

void export_surface(const World& world, const Surface& surface, const std::string& path) {
  export_mesh(deformed_mesh(world, surface), path);
}

void export_point_cloud(const World& world, const std::string& path) {
  OutputFile out(path, "point cloud");
  out.print("ply\nformat ascii 1.0\ncomment sculpt objects: centre and radius, m\n");
  out.print("element vertex %u\nproperty double x\nproperty double y\nproperty double z\n", world.objects.size());
  out.print("property double radius\nend_header\n");
  for (Index i = 0; i < world.objects.size() && !out.failed(); ++i) {
    const Vec3& p = world.objects.position[i];
    out.print("%.17g %.17g %.17g %.17g\n", p.x(), p.y(), p.z(), world.objects.radius[i]);
  }
  out.commit();
}

}  // namespace sculpt
