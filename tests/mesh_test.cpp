// Meshes to material: import through assimp (OBJ, STL, PLY written here),
// the winding-number fill (counts, the torus hole, separate parts, a small
// hole), bad files, the bound surface, export round trips and a bend.
#include <sculpt/mesh_export.h>
#include <sculpt/mesh_fill.h>
#include <sculpt/manipulator.h>
#include <sculpt/mesh_import.h>
#include <sculpt/errors.h>
#include <sculpt/stepper.h>
#include <sculpt/surface_binding.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <cmath>
#include <string>

#include "check.h"
#include "test_meshes.h"

using namespace sculpt;
using namespace test_meshes;

namespace {

World empty_world() {
  World w;
  Material m;
  m.name = "clay";
  m.stiffness = 5000.0;
  m.bond_damping = 0.3;
  m.tolerance = std::numeric_limits<double>::infinity();
  w.materials.push_back(m);
  return w;
}

// Imports `path` and fills it at `spacing`; returns the object count.
MeshFill fill_file(World& w, const std::string& path, double spacing) {
  const TriangleMesh mesh = import_mesh(path);
  MeshFillOptions o;
  o.spacing = spacing;
  return fill_mesh(w, mesh, o);
}

std::string error_of(const std::string& path) {
  try {
    World w = empty_world();
    fill_file(w, path, 0.01);
  } catch (const InputError& e) {
    return e.what();
  } catch (const MeshError& e) {
    return std::string("MeshError: ") + e.what();
  }
  return "no error";
}

void cube_in_three_formats() {
  const TriangleMesh cube = box(Vec3(0, 0, 0), Vec3(0.1, 0.1, 0.1));
  CHECK(write_obj(cube, "cube.obj"));
  CHECK(write_stl(cube, "cube.stl"));
  CHECK(write_ply(cube, "cube.ply"));
  for (const char* path : {"cube.obj", "cube.stl", "cube.ply"}) {
    const TriangleMesh m = import_mesh(path);
    CHECK(m.positions.size() == 8);  // STL's 36 corners welded
    CHECK(m.triangles.size() == 12);
    CHECK_NEAR(mesh_volume(m), 1e-3, 1e-9);
    World w = empty_world();
    const MeshFill f = fill_file(w, path, 0.01);
    CHECK(f.count == 1000);  // volume / spacing^3 exactly: faces midway between points
    CHECK(w.connections.size() == 3 * 9 * 10 * 10 + 6 * 9 * 9 * 10 + 4 * 9 * 9 * 9);
    CHECK(count_components(w) == 1);
    // Rest length = lattice distance.
    bool rest_ok = true;
    for (Index c = 0; c < w.connections.size(); ++c) {
      const double d = (w.objects.position[w.connections.a[c]] - w.objects.position[w.connections.b[c]]).norm();
      rest_ok = rest_ok && std::fabs(d - w.connections.rest_length[c]) < 1e-12;
    }
    CHECK(rest_ok);
  }
  // A spacing that does not divide the side: still within 5% of volume / s^3
  // when the side is many spacings (the count per axis is an integer).
  World w = empty_world();
  const MeshFill f = fill_file(w, "cube.obj", 0.1 / 20.0);
  CHECK_NEAR(f.count / (1e-3 / std::pow(0.005, 3)), 1.0, 0.05);
}

void torus_keeps_its_hole() {
  const TriangleMesh t = torus(0.1, 0.04, 96, 32);
  CHECK(write_stl(t, "torus.stl"));
  const TriangleMesh m = import_mesh("torus.stl");
  CHECK(m.positions.size() == t.positions.size());
  World w = empty_world();
  const double s = 0.01;  // 8 points across the tube, 3200 objects (9000 at 0.007 show the same)
  const auto t0 = std::chrono::steady_clock::now();
  const MeshFill f = fill_file(w, "torus.stl", s);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("torus: %u objects from %zu triangles in %.2f s\n", f.count, m.triangles.size(), secs);
  CHECK_NEAR(f.count / (mesh_volume(m) / (s * s * s)), 1.0, 0.05);
  Index in_hole = 0, outside_tube = 0;
  for (Index i = f.first; i < f.first + f.count; ++i) {
    const Vec3& p = w.objects.position[i];
    const double rho = std::hypot(p.x(), p.y());
    if (rho < 0.1 - 0.04) ++in_hole;
    if (std::hypot(rho - 0.1, p.z()) > 0.04 + 1e-9) ++outside_tube;
  }
  CHECK(in_hole == 0);
  CHECK(outside_tube == 0);
  CHECK(count_components(w) == 1);
}

void two_boxes_two_components() {
  TriangleMesh two;
  add_box(two, Vec3(0, 0, 0), Vec3(0.05, 0.05, 0.05));
  add_box(two, Vec3(0.08, 0, 0), Vec3(0.13, 0.04, 0.03));
  outward_by_volume(two);
  CHECK(write_ply(two, "two_boxes.ply"));
  World w = empty_world();
  const MeshFill f = fill_file(w, "two_boxes.ply", 0.01);
  CHECK(f.count == 125 + 5 * 4 * 3);
  CHECK(count_components(w) == 2);
}

void box_with_small_hole() {
  TriangleMesh holed;
  add_box(holed, Vec3(0, 0, 0), Vec3(0.1, 0.1, 0.1), 10, 4, 5);  // one 1 cm quad of the top missing
  CHECK(holed.triangles.size() == 6 * 200 - 2);
  CHECK(write_obj(holed, "holed_box.obj"));
  World w = empty_world();
  const MeshFill f = fill_file(w, "holed_box.obj", 0.01);
  std::printf("box with a hole: %u objects (closed: 1000)\n", f.count);
  CHECK_NEAR(f.count / 1000.0, 1.0, 0.05);
  CHECK(count_components(w) == 1);
}

void winding_number_matches_exact() {
  const TriangleMesh t = torus(0.1, 0.04, 48, 16);
  const WindingNumber wn(t);
  double worst = 0.0;
  for (int i = 0; i < 200; ++i) {
    const Vec3 p(-0.16 + 0.0016 * i, 0.3 * std::sin(i * 0.1) * 0.1, 0.05 * std::cos(i * 0.37));
    worst = std::max(worst, std::fabs(wn.at(p) - wn.exact(p)));
  }
  std::printf("winding number: worst |approximate - exact| = %.3g\n", worst);
  CHECK(worst < 0.02);
  CHECK_NEAR(wn.exact(Vec3(0.1, 0, 0)), 1.0, 1e-9);
  CHECK_NEAR(wn.exact(Vec3(0, 0, 0)), 0.0, 1e-9);
}

void bad_files_are_refused() {
  CHECK(message_has_all(error_of("no_such_file.obj"), {"no_such_file.obj", "cannot open", "No such file"}));
  write_text("empty.stl", "");
  CHECK(message_has_all(error_of("empty.stl"), {"empty.stl", "empty"}));
  write_text("corrupt.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n1 2\nxyz\n");
  CHECK(message_has_all(error_of("corrupt.ply"), {"corrupt.ply", "cannot import"}));
  write_text("mesh.unknownformat", "hello\n");
  CHECK(message_has_all(error_of("mesh.unknownformat"), {"mesh.unknownformat", "cannot import"}));
  write_text("points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n");
  CHECK(message_has_all(error_of("points.obj"), {"points.obj"}));
  write_text("triangle.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  CHECK(message_has_all(error_of("triangle.obj"), {"no volume"}));
  // A spacing far too small for the mesh is refused before anything is allocated.
  {
    World w = empty_world();
    MeshFillOptions o;
    o.spacing = 1e-9;
    std::string what = "no error";
    try {
      fill_mesh(w, box(Vec3(0, 0, 0), Vec3(1, 1, 1)), o);
    } catch (const MeshError& e) {
      what = e.what();
    }
    CHECK(message_has_all(what, {"choose a larger spacing"}));
    CHECK(w.objects.size() == 0);
  }
  // A header that claims two billion faces: refused under the memory bound
  // (a hang would be CTest's timeout).
  write_text("hostile.off", "OFF\n3 2000000000 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  const std::string hostile = error_of("hostile.off");
  std::printf("hostile OFF: %s\n", hostile.c_str());
  CHECK(message_has_all(hostile, {"hostile.off"}));
}

// The bar of the default scene as a mesh: 0.17 x 0.05 x 0.05 m.
World bar_world(Surface& surface) {
  const TriangleMesh bar = box(Vec3(0, -0.025, -0.025), Vec3(0.17, 0.025, 0.025), 4);
  write_obj(bar, "bar.obj");
  MeshMaterialOptions o;
  o.fill.spacing = 0.01;
  o.fix_side = "x-";
  World w = world_from_mesh("bar.obj", o, surface);
  return w;
}

void tools_stand_beside_an_opened_mesh() {
  // An opened mesh gets the default scene's three block tools: above it and
  // beside it, clear of it, on or above the floor, found as manipulators 1-3.
  Surface surface;
  World w = bar_world(surface);
  const Index material = w.objects.size();
  Box bar{Vec3::Constant(1e30), Vec3::Constant(-1e30)};
  for (Index i = 0; i < material; ++i) {
    bar.min = bar.min.cwiseMin(w.objects.position[i] - Vec3::Constant(w.objects.radius[i]));
    bar.max = bar.max.cwiseMax(w.objects.position[i] + Vec3::Constant(w.objects.radius[i]));
  }
  CHECK(add_block_tools(w) == 81);
  std::vector<Manipulator> tools = find_manipulators(w);
  CHECK(tools.size() == 3);
  for (std::size_t t = 0; t < tools.size(); ++t) {
    CHECK(tools[t].name() == "manipulator-" + std::to_string(t + 1));
    CHECK(tools[t].members().size() == 27);
    Box box{Vec3::Constant(1e30), Vec3::Constant(-1e30)};
    for (Index i : tools[t].members()) {
      CHECK(i >= material);  // after the material: its surface binding is untouched
      box.min = box.min.cwiseMin(w.objects.position[i] - Vec3::Constant(w.objects.radius[i]));
      box.max = box.max.cwiseMax(w.objects.position[i] + Vec3::Constant(w.objects.radius[i]));
    }
    const bool apart = (box.min.array() > bar.max.array()).any() || (box.max.array() < bar.min.array()).any();
    CHECK(apart);
    CHECK(!w.settings.floor.enabled || box.min.z() >= w.settings.floor.height);
    std::printf("  tool %zu: %.3f..%.3f x %.3f..%.3f x %.3f..%.3f m (the bar: %.3f..%.3f x %.3f..%.3f x %.3f..%.3f)\n",
                t + 1, box.min.x(), box.max.x(), box.min.y(), box.max.y(), box.min.z(), box.max.z(), bar.min.x(),
                bar.max.x(), bar.min.y(), bar.max.y(), bar.min.z(), bar.max.z());
  }
  // Tool 1 above the material, 2 beside it in +y, 3 beside it in +x.
  const auto low = [&](int t, int axis) {
    double v = 1e30;
    for (Index i : tools[static_cast<std::size_t>(t)].members()) v = std::min(v, w.objects.position[i][axis]);
    return v;
  };
  CHECK(low(0, 2) > bar.max.z() && low(1, 1) > bar.max.y() && low(2, 0) > bar.max.x());
}

void surface_follows_and_round_trips() {
  Surface surface;
  World w = bar_world(surface);
  CHECK(w.objects.size() == 17 * 5 * 5);
  Index fixed = 0;
  for (auto f : w.objects.fixed) fixed += f;
  CHECK(fixed == 25);
  // At rest the bound surface is the mesh.
  const TriangleMesh rest = deformed_mesh(w, surface);
  double worst = 0.0;
  for (std::size_t v = 0; v < rest.positions.size(); ++v) {
    worst = std::max(worst, (rest.positions[v] - surface.rest.positions[v]).norm());
  }
  CHECK(worst < 1e-6);

  for (const char* out : {"bar_out.obj", "bar_out.stl", "bar_out.ply", "bar_out.glb"}) {
    export_surface(w, surface, out);
    const TriangleMesh back = import_mesh(out);
    CHECK(back.positions.size() == surface.rest.positions.size());
    CHECK(back.triangles.size() == surface.rest.triangles.size());
  }

  // Bend under gravity with the -x end fixed.
  Stepper stepper(1);
  for (int s = 0; s < 1500; ++s) CHECK(stepper.step(w) == StepStatus::kOk || s < 0);
  export_surface(w, surface, "bar_bent.obj");
  const TriangleMesh bent = import_mesh("bar_bent.obj");
  CHECK(bent.positions.size() == surface.rest.positions.size());
  // The free end's vertices went down with the objects there; the fixed end's stayed.
  const Box rb = mesh_bounds(surface.rest);
  double tip_vert = 0.0, root_vert = 0.0, tip_objects = 0.0;
  int n_tip = 0, n_root = 0, n_tip_objects = 0;
  for (std::size_t v = 0; v < bent.positions.size(); ++v) {
    // import_mesh welds in first-use order, as the bound mesh was: same order.
    const Vec3& r = surface.rest.positions[v];
    const double dz = bent.positions[v].z() - r.z();
    if (r.x() > rb.max.x() - 1e-6) { tip_vert += dz; ++n_tip; }
    if (r.x() < rb.min.x() + 1e-6) { root_vert += dz; ++n_root; }
  }
  tip_vert /= n_tip;
  root_vert /= n_root;
  // Objects of the free end (x fastest, 17 along x: index % 17 == 16), from rest z = 0.
  for (Index i = 0; i < w.objects.size(); ++i) {
    if (i % 17 == 16) { tip_objects += w.objects.position[i].z(); ++n_tip_objects; }
  }
  tip_objects /= n_tip_objects;
  std::printf("bend: tip vertices dz %.4f m, tip objects z %.4f m, root vertices dz %.5f m\n", tip_vert,
              tip_objects, root_vert);
  CHECK(tip_vert < -0.003);
  CHECK_NEAR(tip_vert, tip_objects, 0.3 * std::fabs(tip_objects));
  CHECK(std::fabs(root_vert) < 0.001);
}

void fracture_splits_the_surface() {
  // Two halves of a bar (centred on x = 0): cut every connection across x = 0 and pull the
  // +x half away: each vertex follows its own half.
  Surface surface;
  World w = bar_world(surface);
  std::vector<std::uint8_t> keep(w.connections.size(), 1);
  for (Index c = 0; c < w.connections.size(); ++c) {
    const double xa = w.objects.position[w.connections.a[c]].x(), xb = w.objects.position[w.connections.b[c]].x();
    if ((xa < 0.0) != (xb < 0.0)) keep[c] = 0;
  }
  w.connections.compact(keep);
  for (Index i = 0; i < w.objects.size(); ++i) {
    if (w.objects.position[i].x() > 0.0) w.objects.position[i].x() += 0.05;
  }
  SurfaceDeformer d;
  d.update(w, surface);
  double worst = 0.0;
  for (std::size_t v = 0; v < surface.rest.positions.size(); ++v) {
    const Vec3& r = surface.rest.positions[v];
    const Vec3 expect = r + Vec3(r.x() > 0.0 ? 0.05 : 0.0, 0, 0);
    if (std::fabs(r.x()) < 0.001) continue;  // on the cut itself
    worst = std::max(worst, (d.positions()[v] - expect).norm());
  }
  std::printf("fracture: worst vertex error %.3g m\n", worst);
  CHECK(worst < 1e-5);
}

void ten_thousand_triangles_convert_fast() {
  const TriangleMesh t = torus(0.1, 0.04, 200, 50);  // 20,000 triangles
  World w = empty_world();
  WorkerPool pool(2);
  MeshFillOptions o;
  o.target_objects = 20000;
  o.pool = &pool;
  const auto t0 = std::chrono::steady_clock::now();
  const MeshFill f = fill_mesh(w, t, o);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("20k-triangle torus, target 20000 objects: %u objects, spacing %.4g m, %.2f s\n", f.count, f.spacing, secs);
  CHECK_NEAR(f.count / 20000.0, 1.0, 0.05);  // its time: docs/benchmarks.md (no timed tests)
}

// Fills `path` by object count (import included); returns the fill.
MeshFill fill_count(World& w, const std::string& path, long long objects, double* seconds = nullptr) {
  const auto t0 = std::chrono::steady_clock::now();
  const TriangleMesh mesh = import_mesh(path);
  WorkerPool pool(2);
  MeshFillOptions o;
  o.target_objects = objects;
  o.pool = &pool;
  const MeshFill f = fill_mesh(w, mesh, o);
  if (seconds) *seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return f;
}

void inward_and_mixed_winding_fill_like_outward() {
  struct Case {
    const char* name;
    TriangleMesh mesh;
  };
  const Case cases[] = {{"cube", box(Vec3(0, 0, 0), Vec3(0.1, 0.1, 0.1), 4)},
                        {"torus", torus(0.1, 0.04, 96, 32)},
                        {"box", box(Vec3(0, 0, 0), Vec3(0.1, 0.03, 0.03), 4)}};
  for (const Case& c : cases) {
    const std::string out = std::string("wind_") + c.name + "_out.obj";
    const std::string in = std::string("wind_") + c.name + "_in.obj";
    const std::string mixed = std::string("wind_") + c.name + "_mixed.obj";
    CHECK(write_obj(c.mesh, out));
    CHECK(write_obj(turned(c.mesh), in));
    CHECK(write_obj(turned(c.mesh, 3), mixed));
    CHECK(mesh_volume(turned(c.mesh)) < 0.0);
    double t_out = 0, t_in = 0, t_mixed = 0;
    World wo = empty_world(), wi = empty_world(), wm = empty_world();
    // 500 objects are enough to tell the windings apart (the count's accuracy
    // at larger sizes is count_and_volume_within_three_percent's).
    const MeshFill fo = fill_count(wo, out, 500, &t_out);
    const MeshFill fi = fill_count(wi, in, 500, &t_in);
    const MeshFill fm = fill_count(wm, mixed, 500, &t_mixed);
    std::printf("%s: outward %u objects (%.2f s), inward %u (%.2f s), mixed %u (%.2f s)\n", c.name, fo.count, t_out,
                fi.count, t_in, fm.count, t_mixed);
    CHECK(fo.count > 0);
    CHECK_NEAR(static_cast<double>(fi.count) / fo.count, 1.0, 0.01);
    CHECK_NEAR(static_cast<double>(fm.count) / fo.count, 1.0, 0.01);
    CHECK(count_components(wi) == 1 && count_components(wm) == 1);
  }
}

void count_and_volume_within_three_percent() {
  struct Case {
    const char* name;
    TriangleMesh mesh;
  };
  const Case cases[] = {{"cube", box(Vec3(0, 0, 0), Vec3(0.1, 0.1, 0.1))},
                        {"sphere", sphere(0.05, 96, 48)},
                        {"torus", torus(0.1, 0.04, 96, 32)}};
  for (const Case& c : cases) {
    const std::string path = std::string("count_") + c.name + ".obj";
    CHECK(write_obj(c.mesh, path));
    const double volume = mesh_volume(c.mesh);
    for (long long asked : {500LL, 2000LL, 4000LL}) {
      World w = empty_world();
      const MeshFill f = fill_count(w, path, asked);
      const double filled = f.count * std::pow(f.spacing, 3);
      std::printf("%s, %lld asked: %u objects (%+.2f%%), filled volume %+.2f%% of the mesh's\n", c.name, asked, f.count,
                  100.0 * (static_cast<double>(f.count) / asked - 1.0), 100.0 * (filled / volume - 1.0));
      CHECK_NEAR(static_cast<double>(f.count) / asked, 1.0, 0.03);
      CHECK_NEAR(filled / volume, 1.0, 0.03);
    }
  }
}

void thin_mesh_fill_stops_with_a_message() {
  // A sheet 1 m wide and 0.1 mm thick asked for 10 objects: no spacing the
  // count allows puts a point inside; the fill says so instead of halving on.
  CHECK(write_obj(box(Vec3(0, 0, 0), Vec3(1.0, 1.0, 1e-4)), "thin_sheet.obj"));
  World w = empty_world();
  std::string message;
  const auto t0 = std::chrono::steady_clock::now();
  try {
    fill_count(w, "thin_sheet.obj", 10);
  } catch (const MeshError& e) {
    message = e.what();
  }
  std::printf("thin sheet: %.2f s: %s\n", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
              message.c_str());
  CHECK(message.find("thinner") != std::string::npos);
  CHECK(message.find("10 objects asked") != std::string::npos || message.find("the 10 objects") != std::string::npos);
}

void fill_is_the_same_on_any_pool() {
  // By count (the spacing correction and the half-spacing offsets) and with
  // thin parts: no pool, a pool of 1 and one of 2 give the same objects,
  // connections and lattice.
  TriangleMesh m = torus(0.1, 0.04, 60, 20);
  add_box(m, Vec3(0.0, 0.0, 0.05), Vec3(0.007, 0.007, 0.12));  // a post thinner than the spacing
  // 1000 objects: 10 and more z slices for the pool to share, the post still
  // thinner than the spacing.
  const long long target = 1000;
  const auto fill = [&](WorkerPool* pool, std::uint64_t& hash) {
    World w = empty_world();
    MeshFillOptions o;
    o.target_objects = target;
    o.pool = pool;
    const MeshFill f = fill_mesh(w, m, o);
    hash = state_hash(w);
    return f;
  };
  WorkerPool one(1), two(2);
  std::uint64_t h0 = 0, h1 = 0, h2 = 0;
  const MeshFill f0 = fill(nullptr, h0), f1 = fill(&one, h1), f2 = fill(&two, h2);
  std::printf("fill on 0/1/2 workers: %u objects, hashes %016llx %016llx %016llx\n", f0.count,
              static_cast<unsigned long long>(h0), static_cast<unsigned long long>(h1),
              static_cast<unsigned long long>(h2));
  CHECK(3 * static_cast<long long>(f0.count) > 2 * target);
  CHECK(h0 == h1 && h1 == h2);
  CHECK(f0.object == f1.object && f1.object == f2.object);
  CHECK(f0.spacing == f2.spacing && f0.origin == f2.origin && f0.dims == f2.dims);
}

void thin_legs_get_material_and_stay_joined() {
  // A 5 cm block on a leg 6 mm thick and 5 cm long, between the lattice
  // lines of a 1 cm fill: the lattice itself puts no point in the leg.
  TriangleMesh m;
  add_box(m, Vec3(0, 0, 0), Vec3(0.05, 0.05, 0.05));
  add_box(m, Vec3(0.017, 0.017, -0.05), Vec3(0.023, 0.023, 0.001));
  CHECK(write_obj(m, "thin_leg.obj"));
  const auto fill = [](bool thin, Index& leg, Index& components) {
    World w = empty_world();
    MeshFillOptions o;
    o.spacing = 0.01;
    o.thin_features = thin;
    const MeshFill f = fill_mesh(w, import_mesh("thin_leg.obj"), o);
    leg = 0;
    for (Index i = f.first; i < f.first + f.count; ++i) leg += w.objects.position[i].z() < -0.005;
    components = count_components(w);
    return f.count;
  };
  Index leg_without = 0, parts_without = 0, leg_with = 0, parts_with = 0;
  const Index n_without = fill(false, leg_without, parts_without);
  const Index n_with = fill(true, leg_with, parts_with);
  std::printf("thin leg: without %u objects (%u in the leg, %u components), with %u (%u in the leg, %u components)\n",
              n_without, leg_without, parts_without, n_with, leg_with, parts_with);
  CHECK(leg_without == 0);
  CHECK(leg_with >= 4 && leg_with <= 6);  // one column along the leg's 5 cm at 1 cm
  CHECK(parts_with == 1);
  CHECK(n_with - n_without - leg_with <= 4);  // the block itself is filled as before
}

void hostile_headers_are_refused_before_import() {
  // 24 bytes that claim a 2 GB JSON chunk.
  {
    std::ofstream f("hostile.glb", std::ios::binary);
    const std::uint32_t words[6] = {0x46546C67u, 2u, 24u, 0x7fffffffu, 0x4E4F534Au, 0u};
    f.write(reinterpret_cast<const char*>(words), sizeof words);
  }
  std::string e = error_of("hostile.glb");
  CHECK(e.find("hostile.glb") != std::string::npos && e.find("claims") != std::string::npos);
  write_text("hostile.off", "OFF\n1000000000 1000000000 0\n0 0 0\n");
  e = error_of("hostile.off");
  CHECK(e.find("hostile.off") != std::string::npos && e.find("1000000000 vertices") != std::string::npos);
  {
    std::ofstream f("hostile.stl", std::ios::binary);
    const std::string header(80, ' ');
    f.write(header.data(), 80);
    const std::uint32_t n = 1000000000u;
    f.write(reinterpret_cast<const char*>(&n), 4);
  }
  e = error_of("hostile.stl");
  CHECK(e.find("hostile.stl") != std::string::npos && e.find("1000000000 triangles") != std::string::npos);
  write_text("hostile.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000\nproperty float x\n"
                            "property float y\nproperty float z\nend_header\n");
  e = error_of("hostile.ply");
  CHECK(e.find("hostile.ply") != std::string::npos && e.find("claims") != std::string::npos);
}

void a_parser_loop_ends_at_the_cpu_bound() {
  // A 210-byte PLY (found by fuzz_mesh) on which assimp's PLY parser loops:
  // the importer's child gets CPU time by the file's size (a few seconds
  // here, not the two minutes of the largest files) and the import is
  // refused with a message that says it ran out of time.
  const std::string path = std::string(SCULPT_SOURCE_DIR) + "/tests/fuzz/regressions/mesh/ply-parser-loop";
  std::ifstream in(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  CHECK(bytes.size() > 100);
  write_text("looping.ply", bytes.substr(1));  // the fuzzer's first byte picks the extension
  const MeshImportLimits limits;
  CHECK(import_cpu_seconds(limits, bytes.size()) == 6);
  CHECK(import_cpu_seconds(limits, std::uint64_t(1) << 30) == limits.max_cpu_seconds);
  const std::string e = error_of("looping.ply");
  CHECK(message_has_all(e, {"looping.ply", "ran out of time", "6 s CPU"}));
}

void gltf_export_moves_with_its_side_file() {
  const TriangleMesh cube = box(Vec3(0, 0, 0), Vec3(0.1, 0.1, 0.1), 2);
  std::filesystem::remove_all("gltf_a");
  std::filesystem::remove_all("gltf_b");
  std::filesystem::create_directories("gltf_a");
  std::filesystem::create_directories("gltf_b");
  export_mesh(cube, "gltf_a/cube.gltf");
  // Exactly the .gltf and its buffer, named after it; nothing temporary left.
  std::vector<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator("gltf_a")) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  CHECK(names == std::vector<std::string>({"cube.bin", "cube.gltf"}));
  std::ifstream text("gltf_a/cube.gltf");
  const std::string json((std::istreambuf_iterator<char>(text)), std::istreambuf_iterator<char>());
  CHECK(json.find("\"cube.bin\"") != std::string::npos);
  CHECK(json.find("tmp") == std::string::npos);
  for (const std::string& n : names) std::filesystem::rename("gltf_a/" + n, "gltf_b/" + n);
  const TriangleMesh back = import_mesh("gltf_b/cube.gltf");
  const TriangleMesh welded = weld_by_position(cube, 0.0);
  std::printf("glTF moved: %zu vertices, %zu triangles (written: %zu, %zu)\n", back.positions.size(), back.triangles.size(),
              welded.positions.size(), welded.triangles.size());
  CHECK(back.positions.size() == welded.positions.size());
  CHECK(back.triangles.size() == welded.triangles.size());
}

}  // namespace

int main() {
  RUN_TEST(cube_in_three_formats);
  RUN_TEST(torus_keeps_its_hole);
  RUN_TEST(two_boxes_two_components);
  RUN_TEST(box_with_small_hole);
  RUN_TEST(winding_number_matches_exact);
  RUN_TEST(bad_files_are_refused);
  RUN_TEST(surface_follows_and_round_trips);
  RUN_TEST(tools_stand_beside_an_opened_mesh);
  RUN_TEST(fracture_splits_the_surface);
  RUN_TEST(ten_thousand_triangles_convert_fast);
  RUN_TEST(inward_and_mixed_winding_fill_like_outward);
  RUN_TEST(count_and_volume_within_three_percent);
  RUN_TEST(thin_mesh_fill_stops_with_a_message);
  RUN_TEST(fill_is_the_same_on_any_pool);
  RUN_TEST(thin_legs_get_material_and_stay_joined);
  RUN_TEST(hostile_headers_are_refused_before_import);
  RUN_TEST(gltf_export_moves_with_its_side_file);
  RUN_TEST(a_parser_loop_ends_at_the_cpu_bound);
  return check_exit_code();
}
