// `sculpt run` with meshes and state files (mesh_cli.h).
#include "mesh_cli.h"

#include "cli_checks.h"
#include "progress.h"

#include <sculpt/draw_surface.h>
#include <sculpt/mesh_export.h>
#include <sculpt/mesh_import.h>
#include <sculpt/scene_loader.h>
#include <sculpt/skin.h>
#include <sculpt/state_file.h>
#include <sculpt/world_check.h>

#include <algorithm>
#include <cstdio>
#include <optional>

namespace sculpt {

void add_mesh_options(CLI::App& run, MeshCliOptions& o, bool outputs) {
  CLI::Option* mesh = run.add_option("--mesh", o.mesh, "Mesh file to fill with material (OBJ, STL, PLY, glTF, 3DS, FBX, OFF, ...)");
  CLI::Option* size = run.add_option("--mesh-size", o.mesh_size, "Scale the mesh so its largest extent is this, m")
                          ->check(finite_positive());
  CLI::Option* scale = run.add_option("--mesh-scale", o.mesh_scale, "Scale the mesh's coordinates by this factor (e.g. 0.001 for mm)")
                           ->check(finite_positive());
  size->excludes(scale);
  CLI::Option* spacing = run.add_option("--spacing", o.spacing, "Lattice spacing of the fill, m")->check(finite_positive());
  CLI::Option* objects = run.add_option("--objects", o.objects, "Target object count of the fill (default 4000)")
                             ->check(CLI::Range(1LL, 5000000LL));
  spacing->excludes(objects);
  run.add_option("--mesh-fix", o.fix_side, "Fix the mesh's first lattice layer on this side: x-, x+, y-, y+, z-, z+")
      ->check(CLI::IsMember({"x-", "x+", "y-", "y+", "z-", "z+"}));
  if (outputs) {
    run.add_option("--export", o.export_surface,
                   "Write the material's surface at the end (the skin, or an imported mesh's surface): OUT.obj, .stl, .ply, .glb or .gltf");
    run.add_option("--export-points", o.export_points, "Write the objects as a PLY point cloud (x y z radius) at the end");
    run.add_option("--save", o.save, "Save the whole simulation state at the end (docs/state-format.md)");
  }
  CLI::Option* load = run.add_option("--load", o.load, outputs ? "Continue from a saved state file" : "Draw a saved state file")
                          ->check(CLI::ExistingFile);
  load->excludes(mesh);
  add_draw_options(run, o);
}

void add_draw_options(CLI::App& command, MeshCliOptions& o) {
  command.add_option("--draw", o.draw, "How the material is drawn: skin (default; a smooth surface; spheres with --color-by strain or load), spheres or both")
      ->check(CLI::IsMember({"skin", "spheres", "both"}));
  command.add_option("--surface", o.surface,
                     "The surface of an imported mesh: bound (default; the mesh itself, deformed) or skin (built from the objects)")
      ->check(CLI::IsMember({"bound", "skin"}));
  command
      .add_option("--antialias", o.antialias,
                  "Anti-aliasing: edge (an edge filter over one sample a pixel; the window's default) or N, "
                  "N x N samples a pixel averaged (1: off; 2, the default for render and frames, costs about 4x "
                  "the draw; up to " + std::to_string(kMaxSupersample) + "); docs/rendering.md")
      ->check(CLI::Validator(
          [](std::string& value) -> std::string {
            if (value == "edge") return {};
            if (value.size() == 1 && value[0] >= '1' && value[0] <= '0' + kMaxSupersample) return {};
            return "expected edge or a number of samples a side 1.." + std::to_string(kMaxSupersample) + ", got '" +
                   value + "'";
          },
          "edge|1.." + std::to_string(kMaxSupersample), "antialias"));
  command
      .add_option("--shadows", o.shadows,
                  "Shadows straight down: on (the default; the objects' on the ground, the tools' on the material "
                  "and on each other) or off; docs/rendering.md")
      ->check(CLI::IsMember({"on", "off"}));
}

MaterialDrawOptions material_draw_options(const MeshCliOptions& o) {
  MaterialDrawOptions d;
  material_look_from_name(o.draw, d.look);
  d.bound_surface = o.surface != "skin";
  d.edge_filter = o.antialias == "edge";
  if (!o.antialias.empty() && !d.edge_filter) d.supersample = std::stoi(o.antialias);  // checked: 1..kMaxSupersample
  d.shadows = o.shadows != "off";
  return d;
}

std::string fit_draw_to_colour(MeshCliOptions& o, ColorMode mode) {
  if (mode == ColorMode::kMaterial) return {};
  if (o.draw.empty()) {
    o.draw = "spheres";
    return {};
  }
  if (o.draw != "skin") return {};
  return std::string("--color-by ") + (mode == ColorMode::kStrain ? "strain" : "load") +
         " colours the objects, and the skin has one colour per material: use --draw spheres or both, or leave "
         "--draw out (the objects are then drawn as spheres)";
}

namespace {


}  // namespace

namespace {

World load_unchecked(const std::string& scene, const MeshCliOptions& o, std::vector<Surface>& surfaces,
                     std::string& name);

}  // namespace

World load_run_world(const std::string& scene, const MeshCliOptions& o, std::vector<Surface>& surfaces,
                     std::string& name) {
  // What the run will write is checked before it starts.
  if (!o.export_surface.empty()) check_export_target(o.export_surface);
  if (!o.export_points.empty()) check_writable(o.export_points);
  if (!o.save.empty()) check_writable(o.save);
  World world = load_unchecked(scene, o, surfaces, name);
  // Values in range one by one can still overflow together (a spacing of
  // 1e308 m gives a mass of inf kg): the built world is checked as a whole.
  std::string source = name;
  if (o.spacing && o.load.empty()) {
    char spacing[48];
    std::snprintf(spacing, sizeof spacing, " at --spacing %g m", *o.spacing);
    source += spacing;
  }
  check_world_values(world, source);
  return world;
}

namespace {

World load_unchecked(const std::string& scene, const MeshCliOptions& o, std::vector<Surface>& surfaces,
                     std::string& name) {
  if (!o.load.empty()) {
    if (!scene.empty()) throw InputError("--load " + o.load + " continues a saved state; do not name a scene too");
    SimulationState state = load_state(o.load);
    // Continue with the step that was in use: an auto step would be derived
    // again from the current (deformed) state and differ.
    if (state.world.settings.dt == 0.0 && state.time_step > 0.0) state.world.settings.dt = state.time_step;
    surfaces = std::move(state.surfaces);
    name = o.load + " (saved state at t = " + std::to_string(state.world.time) + " s, step " +
           std::to_string(state.world.step_count) + ")";
    return std::move(state.world);
  }
  std::string mesh = o.mesh;
  if (mesh.empty() && !scene.empty() && is_mesh_file(scene)) mesh = scene;
  // The mesh fills (--mesh, a scene's [[import]]s) run on the run's pool, or
  // on a pool of --threads workers of their own.
  std::optional<WorkerPool> own_pool;
  if (!o.pool) own_pool.emplace(std::max(1, o.threads));
  WorkerPool& pool = o.pool ? *o.pool : *own_pool;
  if (mesh.empty()) {
    name = scene.empty() ? "<default scene>" : scene;
    return scene.empty() ? load_default_scene() : load_scene_file(scene, surfaces, &pool);  // with its [[import]]s
  }
  if (!o.mesh.empty() && !scene.empty()) throw InputError("--mesh " + o.mesh + " and the scene " + scene + ": give one");
  MeshMaterialOptions mo;
  if (o.mesh_size) mo.placement.size = *o.mesh_size;
  if (o.mesh_scale) mo.placement.scale = *o.mesh_scale;
  if (o.spacing) mo.fill.spacing = *o.spacing;
  if (o.objects) mo.fill.target_objects = *o.objects;
  mo.fix_side = o.fix_side;
  mo.fill.pool = &pool;
  ProgressLine progress(ProgressLine::Piped::kLines);  // progress.h
  mo.fill.progress = [&progress](double f) {
    if (!progress.due()) return;
    if (progress.terminal()) {
      progress.show("converting mesh: %3.0f%%", 100.0 * f);
    } else {
      progress.show("converting mesh: %.0f%% after %.1f s", 100.0 * f, progress.elapsed());
    }
  };
  Surface surface;
  World world = world_from_mesh(mesh, mo, surface);
  const Index material_objects = world.objects.size();
  const Index tools = add_block_tools(world);  // three blocks to sculpt it with, as in the default scene
  progress.clear();
  const double secs = progress.elapsed();
  const Box b = mesh_bounds(surface.rest);
  std::printf("mesh: %s: %zu vertices, %zu triangles, %.4g x %.4g x %.4g m -> %u objects at spacing %.4g m (%.2f s); "
              "tools: 3 blocks (%u objects)\n",
              mesh.c_str(), surface.rest.positions.size(), surface.rest.triangles.size(), b.max.x() - b.min.x(),
              b.max.y() - b.min.y(), b.max.z() - b.min.z(), material_objects, surface.spacing, secs, tools);
  surfaces.push_back(std::move(surface));
  name = mesh;
  return world;
}

}  // namespace

void finish_run(const World& world, const MeshCliOptions& o, const std::vector<Surface>& surfaces, double time_step,
                bool quiet) {
  if (!o.export_surface.empty()) {
    const MaterialDrawOptions d = material_draw_options(o);
    if (uses_skin(d, surfaces)) {
      const Skin skin = build_skin(world, d.skin);
      export_mesh(skin.mesh, o.export_surface);
      if (!quiet) std::printf("skin written to %s (%zu vertices, %zu triangles, %u pieces)\n", o.export_surface.c_str(),
                              skin.mesh.positions.size(), skin.mesh.triangles.size(), skin.pieces());
    } else {
      export_surface(world, surfaces.front(), o.export_surface);
      if (!quiet) std::printf("surface written to %s (%zu vertices, %zu triangles)\n", o.export_surface.c_str(),
                              surfaces.front().rest.positions.size(), surfaces.front().rest.triangles.size());
    }
  }
  if (!o.export_points.empty()) {
    export_point_cloud(world, o.export_points);
    if (!quiet) std::printf("points written to %s (%u objects)\n", o.export_points.c_str(), world.objects.size());
  }
  if (!o.save.empty()) {
    save_state(o.save, world, surfaces, time_step);
    if (!quiet) std::printf("state saved to %s (t = %.6g s, step %llu)\n", o.save.c_str(), world.time,
                static_cast<unsigned long long>(world.step_count));
  }
}

std::vector<DrawMesh> surface_meshes(const World& world, const std::vector<Surface>& surfaces,
                                     const MeshCliOptions& options) {
  std::vector<DrawMesh> out;
  material_draw_meshes(world, surfaces, material_draw_options(options), out);
  return out;
}

}  // namespace sculpt
