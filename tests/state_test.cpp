// State files: save, load and continue gives the state of an uninterrupted
// run; a truncated, corrupt or foreign file is refused with a message; a
// failed save leaves the previous file.
#include <sculpt/hash.h>
#include <sculpt/mesh_import.h>
#include <sculpt/scene_loader.h>
#include <sculpt/state_file.h>
#include <sculpt/stepper.h>

#include <sys/resource.h>

#include <csignal>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string_view>
#include <filesystem>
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
  CHECK(message_has_all(load_error("future.state"), {"future.state", "version 99", "newer sculpt"}));
}

// FNV-1a 64-bit as published (offset basis 14695981039346656037, prime 2^40 + 435).
std::uint64_t published_fnv1a(std::string_view data, std::uint64_t basis = 14695981039346656037ull) {
  std::uint64_t h = basis;
  for (unsigned char c : data) h = (h ^ c) * 1099511628211ull;
  return h;
}

template <class T>
T field_at(const std::string& file, std::size_t offset) {
  T v;
  std::memcpy(&v, file.data() + offset, sizeof v);
  return v;
}

void checksum_is_the_published_fnv1a() {
  // The reference implementation against the published test vectors.
  CHECK(published_fnv1a("") == 0xcbf29ce484222325ull);
  CHECK(published_fnv1a("a") == 0xaf63dc4c8601ec8cull);
  CHECK(published_fnv1a("foobar") == 0x85944171f73967e8ull);
  World w = load_default_scene();
  save_state("fnv.state", w, {}, 0.0);
  const std::string file = read_all("fnv.state");
  CHECK(field_at<std::uint32_t>(file, 8) == 4);  // version 4 (3 and 4: the corrected checksum)
  const auto size = field_at<std::uint64_t>(file, 16);
  CHECK(file.size() == 24 + size + 8);
  CHECK(field_at<std::uint64_t>(file, 24 + size) == published_fnv1a(std::string_view(file).substr(24, size)));
}

constexpr std::uint64_t kMistypedBasis = 1469598103934665603ull;  // versions 1 and 2

// `payload` framed as a state file of `version`, checksummed from `basis`.
std::string framed(std::uint32_t version, const std::string& payload, std::uint64_t basis) {
  std::string file = "SCULPTST";
  const std::uint32_t flags = 0;
  const std::uint64_t size = payload.size();
  const std::uint64_t sum = published_fnv1a(payload, basis);
  file.append(reinterpret_cast<const char*>(&version), 4);
  file.append(reinterpret_cast<const char*>(&flags), 4);
  file.append(reinterpret_cast<const char*>(&size), 8);
  file += payload;
  file.append(reinterpret_cast<const char*>(&sum), 8);
  return file;
}

// The bytes of the coarse level's section in a saved world without surfaces:
// it sits just before the final surface count.
std::size_t coarse_section_bytes(const CoarseLevel& c) {
  return 4 + c.aggregate.size() * (4 + 24) + 4 + c.row_offset.size() * 4 + 4 + c.column.size() * (4 + 36 * 8) + 8;
}

void versions_2_and_3_files_still_load() {
  // Versions 2 and 3: this payload without the coarse level, checksummed
  // with the mistyped basis (2) or the published one (3).
  World w = load_default_scene();
  Stepper s(1);
  run_steps(w, s, 50);
  CHECK(w.coarse.aggregates() > 0);  // the implicit default scene built one
  save_state("v4.state", w, {}, s.time_step(w));
  const std::string file = read_all("v4.state");
  const auto size = field_at<std::uint64_t>(file, 16);
  const std::string v4 = file.substr(24, size);
  const std::size_t cut = v4.size() - 4 - coarse_section_bytes(w.coarse);
  const std::string payload = v4.substr(0, cut) + v4.substr(v4.size() - 4);
  World without = w;
  without.coarse.clear();
  for (const std::uint32_t version : {2u, 3u}) {
    const std::string name = "v" + std::to_string(version) + ".state";
    write_all(name, framed(version, payload, version == 2 ? kMistypedBasis : kFnvOffsetBasis));
    const SimulationState loaded = load_state(name);
    CHECK(state_hash(loaded.world) == state_hash(w));
    CHECK(loaded.world.step_count == 50);
    CHECK(loaded.world.settings.floor.enabled == w.settings.floor.enabled);
    CHECK(loaded.world.coarse.aggregates() == 0);  // the next solve builds it
    CHECK(loaded.world.velocity_change == w.velocity_change);
  }
  // A version 2 header on a version 3 checksum is corrupt, and the reverse.
  write_all("v2-bad.state", framed(2, payload, kFnvOffsetBasis));
  CHECK(message_has_all(load_error("v2-bad.state"), {"v2-bad.state", "checksum"}));
  write_all("v3-bad.state", framed(3, payload, kMistypedBasis));
  CHECK(message_has_all(load_error("v3-bad.state"), {"v3-bad.state", "checksum"}));
  // The version 3 payload under a version 4 header is refused, not misread.
  write_all("v3-as-v4.state", framed(4, payload, kFnvOffsetBasis));
  CHECK(load_error("v3-as-v4.state") != "no error");
  // Resumed from a version 3 file (no coarse level), the run goes on.
  World resumed = load_state("v3.state").world;
  run_steps(resumed, s, 20);
  CHECK(resumed.coarse.aggregates() > 0);
}

void a_bad_coarse_level_is_refused() {
  World w = load_default_scene();
  Stepper s(1);
  run_steps(w, s, 5);
  save_state("coarse.state", w, {}, s.time_step(w));
  const std::string file = read_all("coarse.state");
  const auto size = field_at<std::uint64_t>(file, 16);
  const std::string good = file.substr(24, size);
  const std::size_t section = good.size() - 4 - coarse_section_bytes(w.coarse);
  Index active = 0;
  while (w.objects.inv_mass[active] == 0.0) ++active;
  const auto with = [&](std::size_t offset, const auto& value) {
    std::string p = good;
    std::memcpy(p.data() + offset, &value, sizeof value);
    write_all("bad-coarse.state", framed(4, p, kFnvOffsetBasis));
    return load_error("bad-coarse.state");
  };
  // An object's aggregate out of range.
  const std::string object = "object " + std::to_string(active);
  CHECK(message_has_all(with(section + 4 + 4 * active, std::int32_t(999999)),
                        {"bad-coarse.state", "coarse level", object.c_str(), "999999"}));
  // An offset that is not finite.
  const std::size_t offsets = section + 4 + 4 * w.coarse.aggregate.size();
  CHECK(message_has_all(with(offsets, std::numeric_limits<double>::quiet_NaN()), {"coarse level", "offset", "not finite"}));
  // A count of objects that is not the world's.
  CHECK(message_has_all(with(section, std::uint32_t(3)), {"coarse level", "3 objects"}));
  // A block column past its row.
  const std::size_t rows = offsets + 24 * w.coarse.offset.size() + 4;
  const std::size_t columns = rows + 4 * w.coarse.row_offset.size() + 4;
  CHECK(message_has_all(with(columns, std::uint32_t(12345)), {"coarse level", "row 0"}));
}

// Appends the bytes of `v`.
template <class T>
void put(std::string& out, const T& v) {
  out.append(reinterpret_cast<const char*>(&v), sizeof v);
}

void version_1_files_still_load() {
  // A version 1 payload, field by field as version 1 wrote it (no floor, no
  // solver settings, no adhesion or plastic flow, no solver guess): two
  // objects 1 cm apart joined by one lattice bond, the first fixed.
  std::string p;
  put(p, 0.0);                                     // dt: auto
  put(p, 0.5);                                     // dt_safety
  put(p, std::uint8_t(0));                         // symplectic
  put(p, 0.0), put(p, 0.0), put(p, -9.81);         // gravity
  put(p, 1.0), put(p, 1e-6);                       // duration, slip velocity
  put(p, std::uint8_t(0)), put(p, std::int32_t(4));  // vicinity half, leaf size
  put(p, 0.25), put(p, std::uint64_t(7)), put(p, 1e-4);  // time, steps, time step
  put(p, std::uint32_t(1));                        // one material
  put(p, std::uint32_t(4)), p += "clay";
  for (double v : {1000.0, 500.0, 0.1, 0.01, 0.2, 0.5}) put(p, v);
  for (float c : {0.8f, 0.5f, 0.3f}) put(p, c);
  put(p, std::uint32_t(0));                        // no groups
  put(p, std::uint32_t(2));                        // objects
  for (double v : {0.0, 0.0, 1.0, 0.01, 0.0, 1.0}) put(p, v);  // positions
  for (double v : {0.0, 0.0, 0.0, 0.0, 0.0, -0.5}) put(p, v);  // velocities
  for (double v : {0.002, 0.002}) put(p, v);       // mass
  for (double v : {0.0, 500.0}) put(p, v);         // inverse mass
  for (double v : {0.005, 0.005}) put(p, v);       // radius
  for (double v : {500.0, 500.0}) put(p, v);       // stiffness
  for (double v : {0.1, 0.1}) put(p, v);           // bond damping
  for (double v : {0.01, 0.01}) put(p, v);         // drag
  for (double v : {0.2, 0.2}) put(p, v);           // friction
  for (double v : {0.5, 0.5}) put(p, v);           // tolerance
  put(p, std::uint8_t(1)), put(p, std::uint8_t(0));  // fixed
  put(p, std::uint32_t(0)), put(p, std::uint32_t(0));  // materials
  put(p, kNoGroup), put(p, kNoGroup);              // groups
  put(p, std::uint32_t(1));                        // connections
  put(p, std::uint32_t(0)), put(p, std::uint32_t(1));
  for (double v : {0.01, 500.0, 0.1, 0.0, 0.5}) put(p, v);  // rest, stiffness, damping, friction, tolerance
  put(p, std::uint8_t(0));                         // lattice
  put(p, std::uint32_t(0));                        // no surfaces
  write_all("v1.state", framed(1, p, kMistypedBasis));
  const SimulationState loaded = load_state("v1.state");
  const World& w = loaded.world;
  CHECK(w.objects.size() == 2);
  CHECK(w.connections.size() == 1);
  CHECK(w.step_count == 7);
  CHECK(w.time == 0.25);
  CHECK(loaded.time_step == 1e-4);
  CHECK(w.objects.velocity[1].z() == -0.5);
  CHECK(w.materials.at(0).name == "clay");
  CHECK(w.materials.at(0).yield_strain == 0.0 && w.materials.at(0).flow_rate == 0.0);
  CHECK(w.materials.at(0).adhesion < 0.0);  // contacts let go at the tolerance
  CHECK(!w.settings.floor.enabled);
  CHECK(w.velocity_change.empty());
  // Version 1's layout under a version 2 header is refused (the counts no
  // longer fit), never read as something else.
  write_all("v1-as-v2.state", framed(2, p, kMistypedBasis));
  CHECK(load_error("v1-as-v2.state") != "no error");
}

// Saves `w` (save_state writes what it is given) and returns load_state's error.
std::string error_after_saving(const World& w, const std::string& name, double time_step = 0.0) {
  save_state(name, w, {}, time_step);
  return load_error(name);
}

void bad_values_are_refused() {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const World good = load_default_scene();
  CHECK(load_error((save_state("values.state", good, {}, 1e-4), "values.state")) == "no error");
  // The clock.
  for (double t : {nan, inf, -1e308}) {
    World w = good;
    w.time = t;
    CHECK(message_has_all(error_after_saving(w, "clock.state"), {"clock.state", "clock: time"}));
  }
  CHECK(message_has_all(error_after_saving(good, "step.state", nan), {"step.state", "clock: time step"}));
  CHECK(message_has_all(error_after_saving(good, "step.state", inf), {"step.state", "clock: time step"}));
  // The settings.
  {
    World w = good;
    w.settings.dt = nan;
    CHECK(message_has_all(error_after_saving(w, "settings.state"), {"settings.state", "settings: dt"}));
    w = good;
    w.settings.dt_safety = inf;
    CHECK(message_has_all(error_after_saving(w, "settings.state"), {"settings: dt_safety"}));
    w = good;
    w.settings.duration = nan;
    CHECK(message_has_all(error_after_saving(w, "settings.state"), {"settings: duration"}));
    w = good;
    w.settings.gravity.z() = -inf;
    CHECK(message_has_all(error_after_saving(w, "settings.state"), {"settings: gravity"}));
    w = good;
    w.settings.slip_velocity = 0.0;
    CHECK(message_has_all(error_after_saving(w, "settings.state"), {"settings: slip_velocity"}));
    w = good;
    w.materials[0].density = nan;
    CHECK(message_has_all(error_after_saving(w, "settings.state"), {"material 0: density"}));
  }
  // Per object: stiffness, damping, inverse mass.
  {
    World w = good;
    w.objects.stiffness[7] = nan;
    CHECK(message_has_all(error_after_saving(w, "object.state"), {"object.state", "object 7: stiffness is nan"}));
    w = good;
    w.objects.bond_damping[3] = -1.0;
    CHECK(message_has_all(error_after_saving(w, "object.state"), {"object 3: damping is -1"}));
    w = good;
    w.objects.inv_mass[5] = inf;
    CHECK(message_has_all(error_after_saving(w, "object.state"), {"object 5: inverse mass is inf"}));
    w = good;
    w.objects.inv_mass[5] = -2.0;
    CHECK(message_has_all(error_after_saving(w, "object.state"), {"object 5: inverse mass is -2"}));
    w = good;
    w.connections.stiffness[2] = nan;
    CHECK(message_has_all(error_after_saving(w, "object.state"), {"connection 2: stiffness is nan"}));
  }
  // No objects.
  World empty;
  CHECK(message_has_all(error_after_saving(empty, "empty-world.state"), {"empty-world.state", "no objects"}));
}

void a_state_without_connections_loads() {
  // Zero connections: the arrays are empty (loading once passed a null pointer to memcpy).
  World w;
  w.materials.push_back(Material{});
  w.objects.add(Vec3(0, 0, 0), Vec3(0, 0, 0), 1.0, 0.01, w.materials[0], 0, false, kNoGroup);
  CHECK(w.connections.size() == 0);
  save_state("lonely.state", w, {}, 1e-4);
  const SimulationState loaded = load_state("lonely.state");
  CHECK(loaded.world.objects.size() == 1);
  CHECK(loaded.world.connections.size() == 0);
  CHECK(state_hash(loaded.world) == state_hash(w));
}

void failed_save_keeps_the_previous_file() {
  World w = load_default_scene();
  save_state("keep.state", w, {}, 0.0);
  const std::string before = read_all("keep.state");
  // The save cannot finish: files may not grow beyond 4 KiB (as on a full
  // disk, the write fails part-way; SIGXFSZ ignored, so write() says EFBIG).
  Stepper s(1);
  run_steps(w, s, 10);
  std::signal(SIGXFSZ, SIG_IGN);
  rlimit old{};
  getrlimit(RLIMIT_FSIZE, &old);
  rlimit small = old;
  small.rlim_cur = 4096;
  CHECK(setrlimit(RLIMIT_FSIZE, &small) == 0);
  std::string message;
  try {
    save_state("keep.state", w, {}, 0.0);
  } catch (const InputError& e) {
    message = e.what();
  }
  setrlimit(RLIMIT_FSIZE, &old);
  CHECK(message_has_all(message, {"cannot write state file 'keep.state'", "too large", "previous file is unchanged"}));
  CHECK(read_all("keep.state") == before);
  // No partial file is left beside it.
  bool leftover = false;
  for (const auto& entry : std::filesystem::directory_iterator("."))
    if (entry.path().filename().string().starts_with("keep.state.tmp")) leftover = true;
  CHECK(!leftover);
}

}  // namespace

int main() {
  RUN_TEST(default_scene_continues_exactly);
  RUN_TEST(mesh_state_keeps_the_surface);
  RUN_TEST(bad_files_are_refused);
  RUN_TEST(failed_save_keeps_the_previous_file);
  RUN_TEST(checksum_is_the_published_fnv1a);
  RUN_TEST(versions_2_and_3_files_still_load);
  RUN_TEST(a_bad_coarse_level_is_refused);
  RUN_TEST(version_1_files_still_load);
  RUN_TEST(bad_values_are_refused);
  RUN_TEST(a_state_without_connections_loads);
  return check_exit_code();
}
