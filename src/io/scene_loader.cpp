// Scene files: TOML text -> World (docs/scene-format.md).
//
// The loader reads the whole document into plain descriptions first
// (settings, materials, blocks, objects, connections), validating every value
// as it goes, and only then builds the World. So a bad value late in a file
// is reported before any large block is allocated, and the core receives only
// data that passed validation.
//
// Every error is an InputError "SOURCE:LINE:COLUMN: KEY.PATH: what was
// expected, what was found". This file is the schema (the keys, their ranges
// and units, what they build); the checked reading of TOML values and the
// did-you-mean for unknown keys are checked_toml.h's.
#include <sculpt/lattice.h>
#include <sculpt/scene_loader.h>
#include <sculpt/mesh_import.h>
#include <sculpt/names.h>

#include "checked_toml.h"
#include "text_file.h"

#include <toml++/toml.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace sculpt {
namespace {

/// Largest number of objects one [[block]] may create.
constexpr long long kMaxBlockObjects = 5'000'000;
/// Largest number of objects a whole scene may create.
constexpr long long kMaxSceneObjects = 20'000'000;
/// Largest accepted world.leaf_size.
constexpr long long kMaxLeafSize = 1'000'000;

constexpr std::string_view kTopKeys[] = {"world", "floor", "material", "block", "object", "connection", "import"};
constexpr std::string_view kWorldKeys[] = {"dt",       "dt_safety", "integrator",   "gravity",
                                           "duration", "vicinity",  "leaf_size",    "slip_velocity",
                                           "substeps", "solver_tolerance", "solver_iterations",
                                           "max_travel"};
constexpr std::string_view kFloorKeys[] = {"enabled", "height", "stiffness", "damping", "friction"};
constexpr std::string_view kMaterialKeys[] = {"name",     "preset",   "density",   "stiffness", "bond_damping",
                                              "drag",     "friction", "tolerance", "adhesion",  "yield_strain",
                                              "flow_rate", "color"};
constexpr std::string_view kBlockKeys[] = {"name",     "material",    "counts",      "spacing",
                                           "radius",   "center",      "rotation",    "velocity",
                                           "fixed",    "fixed_faces", "fixed_boxes", "connect",
                                           "group"};
constexpr std::string_view kBoxKeys[] = {"min", "max"};
constexpr std::string_view kImportKeys[] = {"file",    "material", "size",        "scale",    "center",
                                            "spacing", "objects",  "fixed_faces", "fixed_boxes", "velocity",
                                            "group"};
constexpr std::string_view kObjectKeys[] = {"position", "velocity", "mass",  "radius",
                                            "material", "fixed",    "group"};
constexpr std::string_view kConnectionKeys[] = {"a",         "b",       "rest_length", "stiffness",
                                                "damping",   "friction", "tolerance"};

/// For a key written at the top level: the header of the section it belongs
/// to ("[world]", "[[block]]", ...), or empty when no section knows it.
std::string section_of(std::string_view key) {
  const auto has = [&](std::span<const std::string_view> keys) {
    return std::find(keys.begin(), keys.end(), key) != keys.end();
  };
  if (has(kWorldKeys)) return "[world]";
  if (has(kBlockKeys)) return "[[block]]";
  if (has(kMaterialKeys)) return "[[material]]";
  if (has(kObjectKeys)) return "[[object]]";
  if (has(kConnectionKeys)) return "[[connection]]";
  if (has(kImportKeys)) return "[[import]]";
  return {};
}

/// A block as read from the file.
struct BlockEntry {
  BlockDesc desc;
};

/// An [[object]] as read from the file.
struct ObjectEntry {
  Vec3 position = Vec3::Zero();
  Vec3 velocity = Vec3::Zero();
  double mass = 0.0;
  double radius = 0.0;
  Index material = 0;
  bool fixed = false;
  Index group = kNoGroup;
};

/// A [[connection]] as read from the file; unset optionals take defaults.
struct ConnectionEntry {
  Index a = 0;
  Index b = 0;
  bool has_rest = false, has_stiffness = false, has_damping = false, has_friction = false,
       has_tolerance = false;
  double rest = 0.0, stiffness = 0.0, damping = 0.0, friction = 0.0, tolerance = 0.0;
};

/// An [[import]] (a mesh file filled with material) as read from the file.
struct ImportEntry {
  std::string file;           // as resolved against the scene's directory
  std::string path;           // "import[i]"
  toml::source_region where;  // of the file key, for messages
  MeshMaterialOptions options;
};

/// The scene schema over the checked TOML reader (checked_toml.h).
class SceneReader : private CheckedToml {
 public:
  explicit SceneReader(std::string source, std::vector<Surface>* surfaces = nullptr, WorkerPool* pool = nullptr)
      : CheckedToml(std::move(source), section_of), surfaces_(surfaces), pool_(pool) {
    // Scene files run on the implicit integrator unless [world] says otherwise.
    world_.settings.integrator = Integrator::kImplicitEuler;
  }

  World read(std::string_view text) {
    const toml::table root = parse(text);
    if (root.empty()) {
      fail_whole("the scene is empty; expected [world], [[material]] and at least one [[block]] or "
                 "[[object]] (see docs/scene-format.md)");
    }
    check_keys(root, "", kTopKeys);

    if (const toml::node* w = root.get("world")) read_world(*w);
    if (const toml::node* f = root.get("floor")) read_floor(*f);
    const auto materials = table_array(root, "material");
    for (std::size_t i = 0; i < materials.size(); ++i) read_material(*materials[i], indexed("material", i));
    const auto blocks = table_array(root, "block");
    for (std::size_t i = 0; i < blocks.size(); ++i) read_block(*blocks[i], indexed("block", i));
    const auto objects = table_array(root, "object");
    for (std::size_t i = 0; i < objects.size(); ++i) read_object(*objects[i], indexed("object", i));
    const auto connections = table_array(root, "connection");
    for (std::size_t i = 0; i < connections.size(); ++i) {
      read_connection(*connections[i], indexed("connection", i));
    }
    const auto imports = table_array(root, "import");
    for (std::size_t i = 0; i < imports.size(); ++i) read_import(*imports[i], indexed("import", i));
    if (total_objects_ == 0 && imports_.empty()) {
      fail_whole("scene has no objects; add a [[block]], an [[object]] or an [[import]]");
    }
    return build();
  }

 private:
  // ---- values of the schema --------------------------------------------

  /// A number >= 0, or the string "inf" for +infinity (a bond that never breaks).
  double tolerance(const toml::node& n, const std::string& path) const {
    if (const auto* s = n.as_string()) {
      if (s->get() == "inf") return std::numeric_limits<double>::infinity();
      fail(n, path, "expected a number >= 0 (N) or the string \"inf\", got " + describe(n));
    }
    if (const auto* f = n.as_floating_point(); f != nullptr && std::isinf(f->get()) && f->get() > 0) {
      fail(n, path, "expected a number >= 0 (N) or the string \"inf\", got the bare literal inf; "
                    "write tolerance = \"inf\" (quoted) for a bond that never breaks");
    }
    return number(n, path, Range::kNonNegative, "N", "the string \"inf\"");
  }

  Index group(const toml::node& n, const std::string& path) {
    return world_.group_index(string(n, path));
  }

  /// The material named by key "material" of `t`, or the only material when absent.
  Index material(const toml::table& t, const std::string& path) const {
    const std::string key_path = path + ".material";
    const toml::node* n = t.get("material");
    if (n == nullptr) {
      if (world_.materials.size() == 1) return 0;
      if (world_.materials.empty()) {
        fail(t, key_path, "required key is missing, and the scene defines no [[material]]");
      }
      fail(t, key_path, "required key is missing (the scene defines " +
                            std::to_string(world_.materials.size()) +
                            " materials); expected one of: " + material_names());
    }
    const std::string name = string(*n, key_path);
    const Index m = world_.find_material(name);
    if (m == kNoIndex) {
      std::string what = "unknown material " + quote(name);
      if (world_.materials.empty()) {
        what += "; the scene defines no [[material]]";
      } else {
        what += "; expected one of: " + material_names();
      }
      fail(*n, key_path, what);
    }
    return m;
  }

  std::string material_names() const {
    std::string out;
    for (std::size_t i = 0; i < world_.materials.size(); ++i) {
      if (i > 0) out += ", ";
      out += quote(world_.materials[i].name);
    }
    return out;
  }

  void count_objects(long long count, const toml::table& t, const std::string& path) {
    total_objects_ += count;
    if (total_objects_ > kMaxSceneObjects) {
      fail(t, path, "the scene would have " + std::to_string(total_objects_) +
                        " objects, more than the limit of " + std::to_string(kMaxSceneObjects));
    }
  }

  // ---- sections ---------------------------------------------------------

  void read_world(const toml::node& n) {
    const toml::table* t = n.as_table();
    if (t == nullptr) fail(n, "world", "expected a table written as [world], got " + describe(n));
    check_keys(*t, "world", kWorldKeys);
    WorldSettings& s = world_.settings;
    if (const toml::node* v = t->get("dt")) {
      if (const auto* str = v->as_string()) {
        if (str->get() != "auto") {
          fail(*v, "world.dt", "expected a number > 0 (seconds) or the string \"auto\", got " +
                                   describe(*v));
        }
        s.dt = 0.0;
      } else {
        s.dt = number(*v, "world.dt", Range::kPositive, "seconds", "the string \"auto\"");
      }
    }
    if (const toml::node* v = t->get("dt_safety")) {
      s.dt_safety = number(*v, "world.dt_safety", Range::kFraction);
    }
    if (const toml::node* v = t->get("integrator")) {
      s.integrator = named<Integrator>(*v, "world.integrator");
    }
    if (const toml::node* v = t->get("gravity")) s.gravity = vec3(*v, "world.gravity", "m/s^2");
    if (const toml::node* v = t->get("duration")) {
      s.duration = number(*v, "world.duration", Range::kPositive, "seconds");
    }
    if (const toml::node* v = t->get("vicinity")) {
      s.vicinity = named<VicinityMethod>(*v, "world.vicinity");
    }
    if (const toml::node* v = t->get("leaf_size")) {
      s.leaf_size = static_cast<int>(integer(*v, "world.leaf_size", 1, kMaxLeafSize,
                                             "an integer in [1, " + std::to_string(kMaxLeafSize) + "]"));
    }
    if (const toml::node* v = t->get("slip_velocity")) {
      s.slip_velocity = number(*v, "world.slip_velocity", Range::kPositive, "m/s");
    }
    if (const toml::node* v = t->get("substeps")) {
      s.substeps = static_cast<int>(integer(*v, "world.substeps", 1, 64, "an integer in [1, 64]"));
    }
    if (const toml::node* v = t->get("solver_tolerance")) {
      s.solver_tolerance = number(*v, "world.solver_tolerance", Range::kFraction);
      if (s.solver_tolerance >= 1.0) fail(*v, "world.solver_tolerance", "expected a number in (0, 1), got 1");
    }
    if (const toml::node* v = t->get("solver_iterations")) {
      s.solver_iterations = static_cast<int>(integer(*v, "world.solver_iterations", 1, 100000,
                                                     "an integer in [1, 100000]"));
    }
    if (const toml::node* v = t->get("max_travel")) {
      s.max_travel = number(*v, "world.max_travel", Range::kFraction);
    }
  }

  void read_floor(const toml::node& n) {
    const toml::table* t = n.as_table();
    if (t == nullptr) fail(n, "floor", "expected a table written as [floor], got " + describe(n));
    check_keys(*t, "floor", kFloorKeys);
    Floor& f = world_.settings.floor;
    f.enabled = true;
    if (const toml::node* v = t->get("enabled")) f.enabled = boolean(*v, "floor.enabled");
    if (const toml::node* v = t->get("height")) f.height = number(*v, "floor.height", Range::kFinite, "m");
    if (const toml::node* v = t->get("stiffness")) {
      f.stiffness = number(*v, "floor.stiffness", Range::kPositive, "N/m");
    }
    if (const toml::node* v = t->get("damping")) {
      f.damping = number(*v, "floor.damping", Range::kNonNegative, "N s/m");
    }
    if (const toml::node* v = t->get("friction")) f.friction = number(*v, "floor.friction", Range::kNonNegative);
  }

  void read_material(const toml::table& t, const std::string& path) {
    check_keys(t, path, kMaterialKeys);
    Material m;
    if (const toml::node* v = t.get("preset")) {
      const std::vector<std::string> names = material_preset_names();
      std::vector<std::string_view> choices(names.begin(), names.end());
      m = material_preset(names[choice(*v, path + ".preset", choices)]);
    }
    const toml::node& name = require(t, "name", path, "a unique non-empty string");
    m.name = string(name, path + ".name");
    for (std::size_t i = 0; i < world_.materials.size(); ++i) {
      if (world_.materials[i].name == m.name) {
        fail(name, path + ".name",
             "duplicate material name " + quote(m.name) + " (already used by material[" +
                 std::to_string(i) + "]); material names must be unique");
      }
    }
    if (const toml::node* v = t.get("density")) {
      m.density = number(*v, path + ".density", Range::kPositive, "kg/m^3");
    }
    if (const toml::node* v = t.get("stiffness")) {
      m.stiffness = number(*v, path + ".stiffness", Range::kPositive, "N/m");
    }
    if (const toml::node* v = t.get("bond_damping")) {
      m.bond_damping = number(*v, path + ".bond_damping", Range::kNonNegative, "N s/m");
    }
    if (const toml::node* v = t.get("drag")) {
      m.drag = number(*v, path + ".drag", Range::kNonNegative, "N s/m");
    }
    if (const toml::node* v = t.get("friction")) {
      m.friction = number(*v, path + ".friction", Range::kNonNegative);
    }
    if (const toml::node* v = t.get("tolerance")) m.tolerance = tolerance(*v, path + ".tolerance");
    if (const toml::node* v = t.get("adhesion")) m.adhesion = tolerance(*v, path + ".adhesion");
    if (const toml::node* v = t.get("yield_strain")) {
      m.yield_strain = number(*v, path + ".yield_strain", Range::kNonNegative);
    }
    if (const toml::node* v = t.get("flow_rate")) {
      m.flow_rate = number(*v, path + ".flow_rate", Range::kNonNegative, "1/s");
    }
    if (const toml::node* v = t.get("color")) {
      m.color = vec3(*v, path + ".color", {}, Range::kUnit, "[r, g, b]").cast<float>();
    }
    world_.materials.push_back(std::move(m));
  }

  void read_block(const toml::table& t, const std::string& path) {
    check_keys(t, path, kBlockKeys);
    BlockDesc d;
    if (const toml::node* v = t.get("name")) (void)string(*v, path + ".name");
    d.material = material(t, path);
    if (const toml::node* v = t.get("counts")) d.counts = counts(*v, path + ".counts");
    if (const toml::node* v = t.get("spacing")) {
      d.spacing = number(*v, path + ".spacing", Range::kPositive, "m");
    }
    if (const toml::node* v = t.get("radius")) {
      d.radius = number(*v, path + ".radius", Range::kPositive, "m");
    }
    if (const toml::node* v = t.get("center")) d.center = vec3(*v, path + ".center", "m");
    if (const toml::node* v = t.get("rotation")) {
      d.rotation_deg = vec3(*v, path + ".rotation", "degrees", Range::kFinite, "[rx, ry, rz]");
    }
    if (const toml::node* v = t.get("velocity")) d.velocity = vec3(*v, path + ".velocity", "m/s");
    if (const toml::node* v = t.get("fixed")) d.fixed = boolean(*v, path + ".fixed");
    if (const toml::node* v = t.get("fixed_faces")) d.fixed_faces = faces(*v, path + ".fixed_faces");
    if (const toml::node* v = t.get("fixed_boxes")) d.fixed_boxes = boxes(*v, path + ".fixed_boxes");
    if (const toml::node* v = t.get("connect")) d.connect = boolean(*v, path + ".connect");
    if (const toml::node* v = t.get("group")) d.group = group(*v, path + ".group");
    count_objects(static_cast<long long>(d.counts[0]) * d.counts[1] * d.counts[2], t, path);
    blocks_.push_back(BlockEntry{std::move(d)});
  }

  std::array<int, 3> counts(const toml::node& n, const std::string& path) const {
    const std::string expected = "an array of 3 positive integers [nx, ny, nz]";
    const toml::array* a = n.as_array();
    if (a == nullptr || a->size() != 3) fail(n, path, "expected " + expected + ", got " + describe(n));
    std::array<int, 3> c{};
    for (int i = 0; i < 3; ++i) {
      c[i] = static_cast<int>(integer(*a->get(i), indexed(path, i), 1, kMaxBlockObjects,
                                      "a positive integer (at most " +
                                          std::to_string(kMaxBlockObjects) + ")"));
    }
    // Each factor is at most kMaxBlockObjects, so checking after each product cannot overflow.
    long long product = c[0];
    for (int i = 1; i < 3 && product <= kMaxBlockObjects; ++i) product *= c[i];
    if (product > kMaxBlockObjects) {
      fail(n, path, std::to_string(c[0]) + " x " + std::to_string(c[1]) + " x " +
                        std::to_string(c[2]) + " objects is more than the limit of " +
                        std::to_string(kMaxBlockObjects) + " objects per block");
    }
    return c;
  }

  std::uint8_t faces(const toml::node& n, const std::string& path) const {
    constexpr std::string_view kNames[] = {"-x", "+x", "-y", "+y", "-z", "+z"};
    constexpr std::uint8_t kBits[] = {kFaceMinX, kFaceMaxX, kFaceMinY, kFaceMaxY, kFaceMinZ, kFaceMaxZ};
    const toml::array* a = n.as_array();
    if (a == nullptr) {
      fail(n, path, "expected an array of face names such as [\"-x\", \"+z\"], got " + describe(n));
    }
    std::uint8_t bits = 0;
    for (std::size_t i = 0; i < a->size(); ++i) bits |= kBits[choice(*a->get(i), indexed(path, i), kNames)];
    return bits;
  }

  std::vector<Box> boxes(const toml::node& n, const std::string& path) const {
    const toml::array* a = n.as_array();
    if (a == nullptr) {
      fail(n, path, "expected an array of tables {min = [x, y, z], max = [x, y, z]}, got " +
                        describe(n));
    }
    std::vector<Box> out;
    for (std::size_t i = 0; i < a->size(); ++i) {
      const toml::node& e = *a->get(i);
      const std::string box_path = indexed(path, i);
      const toml::table* t = e.as_table();
      if (t == nullptr) {
        fail(e, box_path, "expected a table {min = [x, y, z], max = [x, y, z]}, got " + describe(e));
      }
      check_keys(*t, box_path, kBoxKeys);
      Box b;
      b.min = vec3(require(*t, "min", box_path, "an array of 3 numbers [x, y, z] (m)"),
                   box_path + ".min", "m");
      b.max = vec3(require(*t, "max", box_path, "an array of 3 numbers [x, y, z] (m)"),
                   box_path + ".max", "m");
      for (int k = 0; k < 3; ++k) {
        if (b.min[k] > b.max[k]) {
          fail(e, box_path, std::string("expected min <= max in every component, but min.") +
                                "xyz"[k] + " = " + format_number(b.min[k]) + " > max." + "xyz"[k] +
                                " = " + format_number(b.max[k]));
        }
      }
      out.push_back(b);
    }
    return out;
  }

  void read_object(const toml::table& t, const std::string& path) {
    check_keys(t, path, kObjectKeys);
    ObjectEntry o;
    o.position = vec3(require(t, "position", path, "an array of 3 numbers [x, y, z] (m)"),
                      path + ".position", "m");
    o.radius = number(require(t, "radius", path, "a number > 0 (m)"), path + ".radius",
                      Range::kPositive, "m");
    o.material = material(t, path);
    if (const toml::node* v = t.get("velocity")) o.velocity = vec3(*v, path + ".velocity", "m/s");
    if (const toml::node* v = t.get("mass")) {
      o.mass = number(*v, path + ".mass", Range::kPositive, "kg");
    } else {
      const double diameter = 2.0 * o.radius;
      o.mass = world_.materials[o.material].density * diameter * diameter * diameter;
      if (!(o.mass > 0.0) || !std::isfinite(o.mass)) {
        fail(t, path + ".mass", "the default mass density * (2 radius)^3 = " + format_number(o.mass) +
                                    " kg is not a positive finite number; give mass explicitly");
      }
    }
    if (const toml::node* v = t.get("fixed")) o.fixed = boolean(*v, path + ".fixed");
    if (const toml::node* v = t.get("group")) o.group = group(*v, path + ".group");
    count_objects(1, t, path);
    objects_.push_back(o);
  }

  void read_connection(const toml::table& t, const std::string& path) {
    check_keys(t, path, kConnectionKeys);
    ConnectionEntry c;
    const std::size_t count = objects_.size();
    const auto index = [&](std::string_view key) -> Index {
      const std::string expected =
          count == 0 ? std::string("an integer index into the [[object]] list, but the scene has no [[object]]")
                     : "an integer index into the [[object]] list in [0, " + std::to_string(count - 1) + "]";
      const toml::node& n = require(t, key, path, expected);
      const std::string key_path = path + "." + std::string(key);
      if (count == 0) fail(n, key_path, "expected " + expected);
      return static_cast<Index>(integer(n, key_path, 0, static_cast<long long>(count) - 1, expected));
    };
    c.a = index("a");
    c.b = index("b");
    if (c.a == c.b) {
      fail(*t.get("b"), path + ".b",
           "a and b are both " + std::to_string(c.a) + "; a connection joins two different objects");
    }
    const std::pair<Index, Index> pair = std::minmax(c.a, c.b);
    const auto [it, inserted] = pairs_.emplace(pair, connections_.size());
    if (!inserted) {
      fail(t, path, "duplicate connection: [[object]] entries " + std::to_string(pair.first) + " and " +
                        std::to_string(pair.second) + " are already joined by connection[" +
                        std::to_string(it->second) + "]");
    }
    if (const toml::node* v = t.get("rest_length")) {
      c.has_rest = true;
      c.rest = number(*v, path + ".rest_length", Range::kNonNegative, "m");
    }
    if (const toml::node* v = t.get("stiffness")) {
      c.has_stiffness = true;
      c.stiffness = number(*v, path + ".stiffness", Range::kNonNegative, "N/m");
    }
    if (const toml::node* v = t.get("damping")) {
      c.has_damping = true;
      c.damping = number(*v, path + ".damping", Range::kNonNegative, "N s/m");
    }
    if (const toml::node* v = t.get("friction")) {
      c.has_friction = true;
      c.friction = number(*v, path + ".friction", Range::kNonNegative);
    }
    if (const toml::node* v = t.get("tolerance")) {
      c.has_tolerance = true;
      c.tolerance = tolerance(*v, path + ".tolerance");
    }
    connections_.push_back(c);
  }

  void read_import(const toml::table& t, const std::string& path) {
    check_keys(t, path, kImportKeys);
    ImportEntry e;
    e.path = path;
    const toml::node& file = require(t, "file", path, "the path of a mesh file (relative to the scene)");
    e.file = string(file, path + ".file");
    e.where = file.source();
    if (e.file.empty()) fail(file, path + ".file", "expected the path of a mesh file, got an empty string");
    if (e.file.front() != '/') {
      const std::size_t slash = source().find_last_of('/');
      if (slash != std::string::npos) e.file = source().substr(0, slash + 1) + e.file;
    }
    MeshMaterialOptions& o = e.options;
    o.fill.material = material(t, path);
    if (const toml::node* v = t.get("size")) o.placement.size = number(*v, path + ".size", Range::kPositive, "m");
    if (const toml::node* v = t.get("scale")) {
      if (t.get("size") != nullptr) fail(*v, path + ".scale", "give size or scale, not both");
      o.placement.scale = number(*v, path + ".scale", Range::kPositive);
    }
    if (const toml::node* v = t.get("center")) o.placement.center = vec3(*v, path + ".center", "m");
    if (const toml::node* v = t.get("spacing")) o.fill.spacing = number(*v, path + ".spacing", Range::kPositive, "m");
    if (const toml::node* v = t.get("objects")) {
      if (t.get("spacing") != nullptr) fail(*v, path + ".objects", "give spacing or objects, not both");
      o.fill.target_objects = integer(*v, path + ".objects", 1, kMaxBlockObjects,
                                      "a positive integer (at most " + std::to_string(kMaxBlockObjects) + ")");
    }
    o.fill.max_objects = kMaxBlockObjects;
    o.fill.pool = pool_;
    if (const toml::node* v = t.get("fixed_faces")) {
      const std::uint8_t bits = faces(*v, path + ".fixed_faces");
      constexpr const char* kSides[] = {"x-", "x+", "y-", "y+", "z-", "z+"};
      for (int k = 0; k < 6; ++k) {
        if (bits & (1u << k)) o.fix_side += (o.fix_side.empty() ? "" : ",") + std::string(kSides[k]);
      }
    }
    if (const toml::node* v = t.get("fixed_boxes")) o.fill.fixed_boxes = boxes(*v, path + ".fixed_boxes");
    if (const toml::node* v = t.get("velocity")) o.fill.velocity = vec3(*v, path + ".velocity", "m/s");
    if (const toml::node* v = t.get("group")) o.fill.group = group(*v, path + ".group");
    imports_.push_back(std::move(e));
  }

  // ---- building ---------------------------------------------------------

  World build() {
    world_.objects.reserve(static_cast<std::size_t>(total_objects_));
    for (const BlockEntry& b : blocks_) add_block(world_, b.desc);
    const Index first = world_.objects.size();
    for (const ObjectEntry& o : objects_) {
      world_.objects.add(o.position, o.velocity, o.mass, o.radius, world_.materials[o.material],
                         o.material, o.fixed, o.group);
    }
    for (const ConnectionEntry& c : connections_) {
      const Index i = first + c.a;
      const Index j = first + c.b;
      const ContactParameters p = combine_contact(world_.objects, i, j);
      const double rest =
          c.has_rest ? c.rest : (world_.objects.position[i] - world_.objects.position[j]).norm();
      world_.connections.add(i, j, rest, c.has_stiffness ? c.stiffness : p.stiffness,
                             c.has_damping ? c.damping : p.damping,
                             c.has_friction ? c.friction : p.friction,
                             c.has_tolerance ? c.tolerance : p.tolerance, ConnectionKind::kExplicit);
    }
    // Imports last, so [[connection]] indices still count [[object]]s from the first one.
    for (const ImportEntry& e : imports_) {
      Surface surface;
      try {
        surface = add_mesh_material(world_, e.file, e.options);
      } catch (const InputError& err) {
        fail(e.where, e.path + ".file", err.what());
      }
      if (surfaces_ != nullptr) surfaces_->push_back(std::move(surface));
    }
    return std::move(world_);
  }

  World world_;
  std::vector<BlockEntry> blocks_;
  std::vector<ObjectEntry> objects_;
  std::vector<ConnectionEntry> connections_;
  std::vector<ImportEntry> imports_;
  std::vector<Surface>* surfaces_ = nullptr;  // where the imports' surfaces go, or null
  WorkerPool* pool_ = nullptr;                // the workers of the imports' fills, or null
  std::map<std::pair<Index, Index>, std::size_t> pairs_;
  long long total_objects_ = 0;
};

}  // namespace

World load_scene_text(std::string_view text, const std::string& source) {
  return SceneReader(source).read(text);
}

World load_scene_file(const std::string& path) {
  return load_scene_text(read_text_file(path, "scene file"), path);
}

World load_scene_file(const std::string& path, std::vector<Surface>& surfaces, WorkerPool* pool) {
  return SceneReader(path, &surfaces, pool).read(read_text_file(path, "scene file"));
}

World load_default_scene() { return load_scene_text(default_scene_text(), "<default scene>"); }

}  // namespace sculpt
