// Reading meshes with assimp (OBJ, STL, PLY, glTF, 3DS, FBX, OFF, ...) and
// turning them into material. Only src/io/mesh_import.cpp sees assimp.
//
// Files are untrusted: assimp runs in a child process under an address-space
// and CPU-time limit, so a hostile header that claims billions of faces fails
// with a message instead of taking the machine's memory.
#pragma once

#include <sculpt/mesh.h>
#include <sculpt/mesh_fill.h>
#include <sculpt/surface_binding.h>
#include <sculpt/world.h>

#include <cstdint>
#include <string>

namespace sculpt {

/// Limits of an import.
struct MeshImportLimits {
  std::size_t max_file_bytes = std::size_t(1) << 30;     ///< larger files are refused, bytes
  std::size_t max_memory_bytes = std::size_t(3) << 30;   ///< address space the importer may add, bytes
  int max_cpu_seconds = 120;                             ///< CPU time of the importer at most, s
  double cpu_seconds_per_mib = 2.0;                      ///< CPU time allowed per MiB of file, s
  double min_cpu_seconds = 5.0;                          ///< CPU time allowed for any file, s
};

/// CPU seconds the importer gets for a file of `bytes`: min_cpu_seconds plus
/// cpu_seconds_per_mib a MiB, at most max_cpu_seconds (a small hostile file
/// that sends assimp's parser into a loop fails in seconds, not minutes).
int import_cpu_seconds(const MeshImportLimits& limits, std::uint64_t bytes);

/// Reads every triangle of the file at `path` (node transforms applied,
/// points and lines skipped), welded by position. Throws InputError naming
/// the file and assimp's reason (missing, empty, corrupt, unsupported, no triangles).
TriangleMesh import_mesh(const std::string& path, const MeshImportLimits& limits = {});

/// True when `path` ends in an extension assimp can import (case-insensitive).
bool is_mesh_file(const std::string& path);

/// Options for building material from a mesh file.
struct MeshMaterialOptions {
  MeshPlacement placement;       ///< scale (or size) and centre
  MeshFillOptions fill;          ///< spacing or object count, material, fixed boxes
  std::string fix_side;          ///< sides whose first lattice layer is fixed: "x-", "x+", ... "z+", comma-separated; empty: none
};

/// Imports `path`, places it, fills it into `world` (whose materials must
/// hold fill.material) and binds its surface. Throws InputError naming the file.
Surface add_mesh_material(World& world, const std::string& path, const MeshMaterialOptions& options);

/// A World with default settings and one material ("mesh", default values),
/// filled from the mesh file at `path`; the surface goes to `surface`.
World world_from_mesh(const std::string& path, const MeshMaterialOptions& options, Surface& surface);

/// Adds the three block tools a sculptor starts with beside the material of
/// `world`, as the default scene has them beside its bar: steel blocks of
/// 3 x 3 x 3 objects, rigid groups "manipulator-1" (above the material),
/// "manipulator-2" (beside it, +y) and "manipulator-3" (beside it, +x), each
/// a fifth of the material's largest extent across (at least three of its
/// spacings), half that from it, and never below the floor. Returns the
/// number of objects added (81).
Index add_block_tools(World& world);

}  // namespace sculpt
