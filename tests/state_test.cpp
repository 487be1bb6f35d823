// State files: save, load and continue gives the state of an uninterrupted
// run; a truncated, corrupt or foreign file is refused with a message; a
// failed save leaves the previous file.
#include <sculpt/mesh_import.h>
#include <sculpt/scene_loader.h>
#include <sculpt/state_file.h>
#include <sculpt/stepper.h>

#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>

#include "check.h"
#include "test_meshes.h"

using namespace sculpt;

namespace {

std::string read_all(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

void write_all(const std::string& path, const std::string& data) {
  std::ofstream(path, std::ios::binary).write(data.data(), static_cast<std::streamsize>(data.size()));
}

std::string load_error(const std::string& path) {
  try {
    load_state(path);
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

void run_steps(World& w, Stepper& s, int n) {
  for (int i = 0; i < n; ++i) s.step(w);
}

void default_scene_continues_exactly() {
  // Uninterrupted: 600 steps of the default scene (gravity, contacts, a wall).
  World a = load_default_scene();
  Stepper sa(2);
  run_steps(a, sa, 600);

  World b = load_default_scene();
  Stepper sb(2);
  run_steps(b, sb, 300);
  save_state("default.state", b, {}, sb.time_step(b));
  SimulationState loaded = load_state("default.state");
  CHECK(state_hash(loaded.world) == state_hash(b));
  CHECK(loaded.world.step_count == 300);
  CHECK(loaded.world.time == b.time);
  CHECK(loaded.world.materials.size() == b.materials.size());
  CHECK(loaded.world.group_names == b.group_names);
  CHECK(loaded.world.objects.group == b.objects.group);
  CHECK(loaded.world.connections.rest_length == b.connections.rest_length);
  CHECK(loaded.time_step == sb.time_step(b));
  // Continue with the step in use when saved (auto dt is derived from the start).
  World& c = loaded.world;
  if (c.settings.dt == 0.0) c.settings.dt = loaded.time_step;
  Stepper sc(1);
  run_steps(c, sc, 300);
  CHECK(c.step_count == a.step_count);
  CHECK(state_hash(c) == state_hash(a));
}

void mesh_state_keeps_the_surface() {
  TriangleMesh bar = test_meshes::box(Vec3(0, 0, 0), Vec3(0.1, 0.03, 0.03), 2);
  test_meshes::write_obj(bar, "state_bar.obj");
  MeshMaterialOptions o;
  o.fill.spacing = 0.01;
  o.fix_side = "x-";
  Surface surface;
  World w = world_from_mesh("state_bar.obj", o, surface);
  Stepper s(1);
  run_steps(w, s, 100);
  save_state("mesh.state", w, {surface}, s.time_step(w));
  const SimulationState loaded = load_state("mesh.state");
  CHECK(loaded.surfaces.size() == 1);
  CHECK(loaded.surfaces[0].rest.positions.size() == surface.rest.positions.size());
  CHECK(loaded.surfaces[0].rest.triangles == surface.rest.triangles);
  const TriangleMesh m0 = deformed_mesh(w, surface);
  const TriangleMesh m1 = deformed_mesh(loaded.world, loaded.surfaces[0]);
  CHECK(m0.positions == m1.positions);
}

void bad_files_are_refused() {
  World w = load_default_scene();
  save_state("good.state", w, {}, 0.0);
  const std::string good = read_all("good.state");
  CHECK(good.size() > 100);

  write_all("truncated.state", good.substr(0, good.size() / 2));
  CHECK(message_has_all(load_error("truncated.state"), {"truncated.state", "truncated"}));

  std::string flipped = good;
  flipped[good.size() / 2] = static_cast<char>(flipped[good.size() / 2] ^ 0x40);
  write_all("corrupt.state", flipped);
  CHECK(message_has_all(load_error("corrupt.state"), {"corrupt.state", "corrupt", "checksum"}));

  write_all("foreign.state", "hello, this is not a state file at all\n");
  CHECK(message_has_all(load_error("foreign.state"), {"foreign.state", "not a sculpt state file"}));

  write_all("empty.state", "");
  CHECK(message_has_all(load_error("empty.state"), {"empty.state", "empty"}));

  CHECK(message_has_all(load_error("missing.state"), {"missing.state", "cannot open"}));

  std::string future = good;
  future[8] = 99;
  write_all("future.state", future);
  CHECK(message_has_all(load_error("future.state"), {"future.state", "version 99"}));

}

void failed_save_keeps_the_previous_file() {
  World w = load_default_scene();
  save_state("keep.state", w, {}, 0.0);
  const std::string before = read_all("keep.state");
  // The temporary file cannot be made: a directory stands in its place.
  std::remove("keep.state.tmp");
  CHECK(std::system("mkdir -p keep.state.tmp") == 0);
  Stepper s(1);
  run_steps(w, s, 10);
  bool threw = false;
  try {
    save_state("keep.state", w, {}, 0.0);
  } catch (const InputError& e) {
    threw = message_has_all(e.what(), {"keep.state", "cannot save"});
  }
  CHECK(threw);
  CHECK(read_all("keep.state") == before);
  CHECK(std::system("rmdir keep.state.tmp") == 0);
}

}  // namespace

int main() {
  RUN_TEST(default_scene_continues_exactly);
  RUN_TEST(mesh_state_keeps_the_surface);
  RUN_TEST(bad_files_are_refused);
  RUN_TEST(failed_save_keeps_the_previous_file);
  return check_exit_code();
}
