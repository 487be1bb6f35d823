// Writing meshes and point clouds. The surface goes through assimp's
// exporter; the point cloud is a plain ASCII PLY written here.
#pragma once

#include <sculpt/mesh.h>
#include <sculpt/surface_binding.h>
#include <sculpt/world.h>

#include <string>

namespace sculpt {

/// The assimp exporter for the extension of `path`: obj, stl (binary), ply
/// (binary), glb, gltf; empty when not supported.
std::string export_format_for(const std::string& path);

/// Writes `mesh` to `path` in the format of its extension (export_format_for),
/// with per-vertex normals. Throws InputError naming the file and the reason.
void export_mesh(const TriangleMesh& mesh, const std::string& path);

/// Writes the deformed surface of `surface` bound to `world`.
void export_surface(const World& world, const Surface& surface, const std::string& path);

/// Writes every object as a vertex "x y z radius" of an ASCII PLY point cloud.
void export_point_cloud(const World& world, const std::string& path);

}  // namespace sculpt
