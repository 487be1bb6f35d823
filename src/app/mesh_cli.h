// The mesh, export and state options of `sculpt run` (kept apart from cli.cpp
// so the run command gains them with a few lines): a mesh file to fill with
// material, the surface and point-cloud export, and save / load of the state.
#pragma once

#include <sculpt/draw_scene.h>
#include <sculpt/draw_surface.h>
#include <sculpt/surface_binding.h>
#include <sculpt/worker_pool.h>
#include <sculpt/world.h>

#include <CLI/CLI.hpp>
#include <optional>
#include <string>
#include <vector>

namespace sculpt {

/// Options of the mesh and state path of `sculpt run`.
struct MeshCliOptions {
  std::string mesh;                   ///< mesh file to fill (also a positional FILE.obj)
  std::optional<double> mesh_size;    ///< largest extent after scaling, m
  std::optional<double> mesh_scale;   ///< factor on the file's coordinates
  std::optional<double> spacing;      ///< lattice spacing, m
  std::optional<long long> objects;   ///< target object count
  std::string fix_side;               ///< x-, x+, y-, y+, z-, z+
  std::string export_surface;         ///< OUT.obj|stl|ply|glb|gltf at the end of the run
  std::string export_points;          ///< OUT.ply point cloud at the end of the run
  std::string save;                   ///< state file written at the end of the run
  std::string load;                   ///< state file to continue from
  std::string draw;                   ///< --draw: skin, spheres or both (frames, window, render); empty: skin (spheres when coloured by strain or load)
  std::string surface = "bound";      ///< --surface: an imported mesh's own bound surface, or the skin
  std::string antialias;              ///< --antialias: "edge" (the filter) or samples per pixel side, 1 (off) to kMaxSupersample; empty: the default
  std::string shadows = "on";         ///< --shadows: on (the ground's and the tools' shadows straight down) or off
  int threads = WorkerPool::hardware_threads();  ///< workers of the mesh fills (the run's --threads)
  WorkerPool* pool = nullptr;         ///< the run's pool, shared by the fills and its stepper (null: a pool of `threads` for the load)
};

/// Adds --mesh, --mesh-size, --mesh-scale, --spacing, --objects, --mesh-fix,
/// --load, --draw, --surface, --antialias and --shadows to `command`, and --export, --export-points
/// and --save when `outputs` (run; render has no end of run to write at).
void add_mesh_options(CLI::App& command, MeshCliOptions& options, bool outputs = true);

/// Adds --draw, --surface, --antialias and --shadows to `command` (the bare `sculpt FILE` window).
void add_draw_options(CLI::App& command, MeshCliOptions& options);

/// What --draw, --surface, --antialias and --shadows ask for.
MaterialDrawOptions material_draw_options(const MeshCliOptions& options);

/// Fits --draw to a colouring: strain and load colour the objects, and the
/// skin has one colour per material, so with --draw left out they are drawn
/// as spheres. Returns why the pair is refused ("--draw skin" asked with
/// them), or "" when it is not.
std::string fit_draw_to_colour(MeshCliOptions& options, ColorMode mode);

/// The world `sculpt run` starts from: a state file (--load), a mesh (--mesh
/// or a positional mesh file), or the scene file (`scene`, empty: default
/// scene). Surfaces of meshes go to `surfaces`; `name` names the source.
/// Prints the conversion summary (and its progress when it takes over a second).
World load_run_world(const std::string& scene, const MeshCliOptions& options,
                     std::vector<Surface>& surfaces, std::string& name);

/// Writes what the options ask for at the end of a run: the deformed surface,
/// the point cloud, the state (with `time_step`, the step in use, s).
void finish_run(const World& world, const MeshCliOptions& options, const std::vector<Surface>& surfaces,
                double time_step, bool quiet = false);

/// The material's surface as meshes to draw (frames of `run --frames`,
/// `render`): the imported meshes' deformed surfaces or the skin, as --draw
/// and --surface ask; none for --draw spheres.
std::vector<DrawMesh> surface_meshes(const World& world, const std::vector<Surface>& surfaces,
                                     const MeshCliOptions& options);

}  // namespace sculpt
