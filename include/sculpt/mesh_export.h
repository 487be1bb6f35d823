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

/// Throws InputError (naming the file) unless `path` can be exported to: a
/// known extension (export_format_for) in an existing, writable folder.
/// Called before a run starts, so a bad --export is not found after it.
void check_export_target(const std::string& path);

/// Throws InputError (naming the file) unless a file can be written at `path`:
/// its folder exists and takes new files, and it is not a folder itself.
void check_writable(const std::string& path);

/// Writes the deformed surface of `surface` bound to `world`.
void export_surface(const World& world, const Surface& surface, const std::string& path);

/// Writes every object as a vertex "x y z radius" of an ASCII PLY point cloud.
void export_point_cloud(const World& world, const std::string& path);

}  // namespace sculpt
