// State files (docs/state-format.md): a header, a payload of little-endian
// fields in a fixed order, and an FNV-1a checksum of the payload.
//
// Versions 1 and 2 were written with a mistyped FNV offset basis (one digit
// short); version 3 uses the published one. Version 1 lacks the floor, the
// solver settings, the plastic material values and the solver guess (version
// 2 added them). Version 4 adds the implicit solve's coarse level. Older
// files are still read, their checksum computed the way it was written and
// the missing values left at their defaults (no coarse level: the next
// implicit solve builds one).
#include <sculpt/errors.h>
#include <sculpt/hash.h>
#include <sculpt/output_file.h>
#include <sculpt/state_file.h>
#include <sculpt/world_check.h>

#include "text_file.h"

#include <bit>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <type_traits>

namespace sculpt {
namespace {

static_assert(std::endian::native == std::endian::little, "state files are little-endian");

constexpr char kMagic[8] = {'S', 'C', 'U', 'L', 'P', 'T', 'S', 'T'};
constexpr std::size_t kHeaderBytes = 8 + 4 + 4 + 8;  // magic, version, flags, payload size

constexpr std::uint64_t kVersion1OffsetBasis = 1469598103934665603ull;  // versions 1 and 2: mistyped basis

// FNV-1a (hash.h) from `basis`: kFnvOffsetBasis, or version 1's basis.
std::uint64_t checksum(const char* data, std::size_t n, std::uint64_t basis) {
  std::uint64_t h = basis;
  fnv1a_append(h, data, n);
  return h;
}

class Writer {
 public:
  template <class T>
  void put(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    const char* p = reinterpret_cast<const char*>(&v);
    m_data.append(p, sizeof v);
  }
  template <class T>
  void put_array(const std::vector<T>& v) {  // T: trivially copyable or a fixed-size Eigen vector
    m_data.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
  }
  void put_string(const std::string& s) {
    put(static_cast<std::uint32_t>(s.size()));
    m_data.append(s);
  }
  std::string& data() { return m_data; }

 private:
  std::string m_data;
};

class Reader {
 public:
  Reader(const char* data, std::size_t size, std::string where) : m_p(data), m_left(size), m_where(std::move(where)) {}
  [[noreturn]] void fail(const std::string& what) const { throw InputError(m_where + ": " + what); }
  template <class T>
  T get(const char* what) {
    T v;
    if (m_left < sizeof v) fail(std::string("truncated in ") + what);
    std::memcpy(&v, m_p, sizeof v);
    m_p += sizeof v;
    m_left -= sizeof v;
    return v;
  }
  // A count of elements of `element_bytes` each, checked against the bytes left.
  std::uint32_t count(const char* what, std::size_t element_bytes) {
    const std::uint32_t n = get<std::uint32_t>(what);
    if (static_cast<std::uint64_t>(n) * element_bytes > m_left) {
      fail(std::string(what) + ": a count of " + std::to_string(n) + " is more than the file holds");
    }
    return n;
  }
  template <class T>
  void get_array(std::vector<T>& v, std::size_t n, const char* what) {
    if (n * sizeof(T) > m_left) fail(std::string("truncated in ") + what);
    v.resize(n);
    if (n == 0) return;  // an empty vector's data() may be null: no memcpy
    std::memcpy(static_cast<void*>(v.data()), m_p, n * sizeof(T));
    m_p += n * sizeof(T);
    m_left -= n * sizeof(T);
  }
  std::string get_string(const char* what) {
    const std::uint32_t n = count(what, 1);
    std::string s(m_p, n);
    m_p += n;
    m_left -= n;
    return s;
  }
  std::size_t left() const { return m_left; }

 private:
  const char* m_p;
  std::size_t m_left;
  std::string m_where;
};

// One setting: finite and in [low, high] (> low when `strict`).
double checked_setting(const Reader& r, double x, const char* what, double low, bool strict,
                       double high = std::numeric_limits<double>::max()) {
  if (!std::isfinite(x) || !(strict ? x > low : x >= low) || x > high) {
    char text[160];
    if (high < std::numeric_limits<double>::max()) {
      std::snprintf(text, sizeof text, " is %.6g; expected a finite number %s %g and <= %g", x, strict ? ">" : ">=",
                    low, high);
    } else {
      std::snprintf(text, sizeof text, " is %.6g; expected a finite number %s %g", x, strict ? ">" : ">=", low);
    }
    r.fail(what + std::string(text));
  }
  return x;
}


// The coarse level: its shape checked whole (a level that fits is one the
// solver can use; its numbers only need to be finite: a level that no longer
// serves is rebuilt by the next solve).
void read_coarse_level(Reader& r, World& world) {
  CoarseLevel& cl = world.coarse;
  const std::uint32_t n = r.count("coarse level", 4 + 24);
  if (n != 0 && n != world.objects.size()) {
    r.fail("coarse level: " + std::to_string(n) + " objects for " + std::to_string(world.objects.size()));
  }
  r.get_array(cl.aggregate, n, "coarse level aggregates");
  r.get_array(cl.offset, n, "coarse level offsets");
  const std::uint32_t rows = r.count("coarse level rows", 4);
  r.get_array(cl.row_offset, rows, "coarse level rows");
  const std::uint32_t blocks = r.count("coarse level blocks", 4 + 36 * 8);
  r.get_array(cl.column, blocks, "coarse level columns");
  r.get_array(cl.block, 36 * static_cast<std::size_t>(blocks), "coarse level blocks");
  cl.fresh_iterations = r.get<std::int32_t>("coarse level");
  cl.last_iterations = r.get<std::int32_t>("coarse level");
  const Index aggregates = cl.aggregates();
  if ((n == 0) != (rows == 0)) r.fail("coarse level: aggregates without objects, or objects without aggregates");
  for (std::uint32_t i = 0; i < n; ++i) {
    const std::int32_t g = cl.aggregate[i];
    const bool active = world.objects.inv_mass[i] != 0.0;
    if (active ? !(g >= 0 && static_cast<Index>(g) < aggregates) : g != -1) {
      r.fail("coarse level: object " + std::to_string(i) + " has aggregate " + std::to_string(g));
    }
    if (!cl.offset[i].allFinite()) r.fail("coarse level: an offset is not finite");
  }
  if (rows != 0) {
    if (cl.row_offset.front() != 0 || cl.row_offset.back() != blocks) r.fail("coarse level: row offsets do not span the blocks");
    for (Index row = 0; row < aggregates; ++row) {
      const Index begin = cl.row_offset[row], end = cl.row_offset[row + 1];
      if (!(begin < end && end <= blocks) || cl.column[end - 1] != row) {
        r.fail("coarse level: row " + std::to_string(row) + " is not a row of the lower triangle");
      }
      for (Index k = begin + 1; k < end; ++k) {
        if (!(cl.column[k - 1] < cl.column[k])) r.fail("coarse level: row " + std::to_string(row) + " has its columns out of order");
      }
    }
  } else if (blocks != 0) {
    r.fail("coarse level: blocks without rows");
  }
  for (const double v : cl.block) {
    if (!std::isfinite(v)) r.fail("coarse level: a block value is not finite");
  }
  if (cl.fresh_iterations < -1 || cl.last_iterations < 0) r.fail("coarse level: negative iteration counts");
}

}  // namespace

void save_state(const std::string& path, const World& world, const std::vector<Surface>& surfaces,
                double time_step) {
  Writer w;
  const WorldSettings& s = world.settings;
  w.put(s.dt);
  w.put(s.dt_safety);
  w.put(static_cast<std::uint8_t>(s.integrator));
  w.put(s.gravity.x());
  w.put(s.gravity.y());
  w.put(s.gravity.z());
  w.put(s.duration);
  w.put(s.slip_velocity);
  w.put(static_cast<std::uint8_t>(s.vicinity));
  w.put(static_cast<std::int32_t>(s.leaf_size));
  w.put(static_cast<std::uint8_t>(s.floor.enabled ? 1 : 0));
  for (double v : {s.floor.height, s.floor.stiffness, s.floor.damping, s.floor.friction}) w.put(v);
  w.put(static_cast<std::int32_t>(s.substeps));
  w.put(s.solver_tolerance);
  w.put(static_cast<std::int32_t>(s.solver_iterations));
  w.put(s.max_travel);
  w.put(world.time);
  w.put(world.step_count);
  w.put(time_step);

  w.put(static_cast<std::uint32_t>(world.materials.size()));
  for (const Material& m : world.materials) {
    w.put_string(m.name);
    for (double v : {m.density, m.stiffness, m.bond_damping, m.drag, m.friction, m.tolerance, m.adhesion,
                     m.yield_strain, m.flow_rate}) {
      w.put(v);
    }
    for (int k = 0; k < 3; ++k) w.put(m.color[k]);
  }
  w.put(static_cast<std::uint32_t>(world.group_names.size()));
  for (const std::string& g : world.group_names) w.put_string(g);

  const ObjectStore& o = world.objects;
  w.put(o.size());
  w.put_array(o.position);
  w.put_array(o.velocity);
  w.put_array(o.mass);
  w.put_array(o.inv_mass);
  w.put_array(o.radius);
  w.put_array(o.stiffness);
  w.put_array(o.bond_damping);
  w.put_array(o.drag);
  w.put_array(o.friction);
  w.put_array(o.tolerance);
  w.put_array(o.fixed);
  w.put_array(o.material);
  w.put_array(o.group);

  const ConnectionStore& c = world.connections;
  w.put(c.size());
  w.put_array(c.a);
  w.put_array(c.b);
  w.put_array(c.rest_length);
  w.put_array(c.stiffness);
  w.put_array(c.damping);
  w.put_array(c.friction);
  w.put_array(c.tolerance);
  w.put_array(c.kind);

  // The implicit solve's first guess (empty unless the implicit integrator ran).
  w.put(static_cast<std::uint32_t>(world.velocity_change.size()));
  w.put_array(world.velocity_change);

  // The implicit solve's coarse level (empty unless the implicit integrator ran).
  const CoarseLevel& cl = world.coarse;
  w.put(static_cast<std::uint32_t>(cl.aggregate.size()));
  w.put_array(cl.aggregate);
  w.put_array(cl.offset);
  w.put(static_cast<std::uint32_t>(cl.row_offset.size()));
  w.put_array(cl.row_offset);
  w.put(static_cast<std::uint32_t>(cl.column.size()));
  w.put_array(cl.column);
  w.put_array(cl.block);
  w.put(cl.fresh_iterations);
  w.put(cl.last_iterations);

  w.put(static_cast<std::uint32_t>(surfaces.size()));
  for (const Surface& sf : surfaces) {
    w.put(static_cast<std::uint32_t>(sf.rest.positions.size()));
    w.put(static_cast<std::uint32_t>(sf.rest.triangles.size()));
    w.put_array(sf.rest.positions);
    w.put_array(sf.rest.triangles);
    for (const VertexBinding& b : sf.binding) {
      w.put(b.object);
      w.put(b.weight);
      w.put(b.primary);
      for (int k = 0; k < 3; ++k) w.put(b.offset[k]);
    }
    for (int k = 0; k < 3; ++k) w.put(sf.color[k]);
    w.put(sf.spacing);
  }

  const std::string& payload = w.data();
  std::string file(kMagic, sizeof kMagic);
  const std::uint32_t version = kStateFormatVersion, flags = 0;
  const std::uint64_t size = payload.size();
  file.append(reinterpret_cast<const char*>(&version), 4);
  file.append(reinterpret_cast<const char*>(&flags), 4);
  file.append(reinterpret_cast<const char*>(&size), 8);
  file.append(payload);
  const std::uint64_t sum = fnv1a(payload.data(), payload.size());  // hash.h: the published FNV-1a
  file.append(reinterpret_cast<const char*>(&sum), 8);

  // Through a temporary file renamed into place (output_file.h): a failed
  // save leaves the previous file as it was.
  write_output_file(path, file, "state file");
}

SimulationState load_state(const std::string& path) {
  return parse_state(read_input_file(path, "state file", kMaxStateFileBytes), "state file '" + path + "'");
}

SimulationState parse_state(std::string_view file, const std::string& where) {
  if (file.empty()) throw InputError(where + ": the file is empty");
  if (file.size() < sizeof kMagic || std::memcmp(file.data(), kMagic, sizeof kMagic) != 0) {
    throw InputError(where + ": not a sculpt state file (it does not start with SCULPTST)");
  }
  if (file.size() < kHeaderBytes) throw InputError(where + ": truncated: the header is incomplete");
  std::uint32_t version = 0;
  std::uint64_t size = 0;
  std::memcpy(&version, file.data() + 8, 4);
  std::memcpy(&size, file.data() + 16, 8);
  if (version < 1 || version > kStateFormatVersion) {
    throw InputError(where + ": format version " + std::to_string(version) + ", this sculpt reads versions 1 to " +
                     std::to_string(kStateFormatVersion) +
                     (version > kStateFormatVersion ? " (the file was written by a newer sculpt)" : ""));
  }
  if (file.size() - kHeaderBytes < 8 || size != file.size() - kHeaderBytes - 8) {
    throw InputError(where + ": truncated or padded: the header announces " + std::to_string(size) +
                     " bytes of data, the file holds " +
                     std::to_string(file.size() > kHeaderBytes + 8 ? file.size() - kHeaderBytes - 8 : 0));
  }
  std::uint64_t stored_sum = 0;
  std::memcpy(&stored_sum, file.data() + kHeaderBytes + size, 8);
  const std::uint64_t basis = version <= 2 ? kVersion1OffsetBasis : kFnvOffsetBasis;
  if (checksum(file.data() + kHeaderBytes, size, basis) != stored_sum) {
    throw InputError(where + ": corrupt: the checksum does not match the data");
  }

  Reader r(file.data() + kHeaderBytes, size, where);
  SimulationState state;
  World& world = state.world;
  WorldSettings& s = world.settings;
  s.dt = checked_setting(r, r.get<double>("settings"), "settings: dt", 0.0, false);
  s.dt_safety = checked_setting(r, r.get<double>("settings"), "settings: dt_safety", 0.0, true, 1.0);
  const auto integrator = r.get<std::uint8_t>("settings");
  if (integrator > 2) r.fail("settings: unknown integrator " + std::to_string(integrator));
  s.integrator = static_cast<Integrator>(integrator);
  for (int k = 0; k < 3; ++k) s.gravity[k] = r.get<double>("settings");
  if (!s.gravity.allFinite()) r.fail("settings: gravity is not finite");
  s.duration = checked_setting(r, r.get<double>("settings"), "settings: duration", 0.0, true);
  s.slip_velocity = checked_setting(r, r.get<double>("settings"), "settings: slip_velocity", 0.0, true);
  const auto vicinity = r.get<std::uint8_t>("settings");
  if (vicinity > 2) r.fail("settings: unknown vicinity method " + std::to_string(vicinity));
  s.vicinity = static_cast<VicinityMethod>(vicinity);
  s.leaf_size = r.get<std::int32_t>("settings");
  if (s.leaf_size < 1 || s.leaf_size > 1'000'000) {
    r.fail("settings: leaf size " + std::to_string(s.leaf_size) + " is not in [1, 1000000]");
  }
  if (version >= 2) {  // version 1 has neither floor nor solver settings: the defaults stand
    s.floor.enabled = r.get<std::uint8_t>("settings") != 0;
    s.floor.height = r.get<double>("settings");
    s.floor.stiffness = r.get<double>("settings");
    s.floor.damping = r.get<double>("settings");
    s.floor.friction = r.get<double>("settings");
    if (!std::isfinite(s.floor.height) || !(s.floor.stiffness > 0.0) || !(s.floor.damping >= 0.0) ||
        !(s.floor.friction >= 0.0) || !std::isfinite(s.floor.stiffness + s.floor.damping + s.floor.friction)) {
      r.fail("settings: floor height, stiffness, damping or friction out of range");
    }
    s.substeps = r.get<std::int32_t>("settings");
    s.solver_tolerance = r.get<double>("settings");
    s.solver_iterations = r.get<std::int32_t>("settings");
    s.max_travel = r.get<double>("settings");
    if (s.substeps < 1 || s.substeps > 64 || !(s.solver_tolerance > 0.0 && s.solver_tolerance < 1.0) ||
        s.solver_iterations < 1 || s.solver_iterations > 100'000 || !(s.max_travel > 0.0 && s.max_travel <= 1.0)) {
      r.fail("settings: substeps, solver tolerance, solver iterations or max travel out of range");
    }
  }
  world.time = checked_setting(r, r.get<double>("time"), "clock: time", 0.0, false);
  world.step_count = r.get<std::uint64_t>("step count");
  state.time_step = checked_setting(r, r.get<double>("time step"), "clock: time step", 0.0, false);

  const std::uint32_t nm = r.count("materials", 4 + (version >= 2 ? 9 : 6) * 8 + 12);
  for (std::uint32_t i = 0; i < nm; ++i) {
    Material m;
    m.name = r.get_string("material name");
    m.density = r.get<double>("materials");
    m.stiffness = r.get<double>("materials");
    m.bond_damping = r.get<double>("materials");
    m.drag = r.get<double>("materials");
    m.friction = r.get<double>("materials");
    m.tolerance = r.get<double>("materials");
    if (version >= 2) {  // version 1: no adhesion, no plastic flow
      m.adhesion = r.get<double>("materials");
      m.yield_strain = r.get<double>("materials");
      m.flow_rate = r.get<double>("materials");
      if (std::isnan(m.adhesion) || !(m.yield_strain >= 0.0) || !(m.flow_rate >= 0.0) ||
          !std::isfinite(m.yield_strain + m.flow_rate)) {
        r.fail("material " + m.name + ": adhesion, yield strain or flow rate out of range");
      }
    } else {
      m.adhesion = -1.0;  // contacts let go at the tolerance, as they did then
      m.yield_strain = 0.0;
      m.flow_rate = 0.0;
    }
    for (int k = 0; k < 3; ++k) m.color[k] = r.get<float>("materials");
    const std::string what = "material " + std::to_string(i);
    checked_setting(r, m.density, (what + ": density").c_str(), 0.0, true);
    checked_setting(r, m.stiffness, (what + ": stiffness").c_str(), 0.0, false);
    checked_setting(r, m.bond_damping, (what + ": bond_damping").c_str(), 0.0, false);
    checked_setting(r, m.drag, (what + ": drag").c_str(), 0.0, false);
    checked_setting(r, m.friction, (what + ": friction").c_str(), 0.0, false);
    if (!(m.tolerance >= 0.0)) r.fail(what + ": tolerance is not a number >= 0 or inf");
    if (!m.color.allFinite()) r.fail(what + ": colour is not finite");
    world.materials.push_back(std::move(m));
  }
  const std::uint32_t ng = r.count("groups", 4);
  for (std::uint32_t i = 0; i < ng; ++i) world.group_names.push_back(r.get_string("group name"));

  ObjectStore& o = world.objects;
  const std::uint32_t n = r.count("objects", 2 * 24 + 8 * 8 + 1 + 4 + 4);
  r.get_array(o.position, n, "object positions");
  r.get_array(o.velocity, n, "object velocities");
  r.get_array(o.mass, n, "object masses");
  r.get_array(o.inv_mass, n, "object inverse masses");
  r.get_array(o.radius, n, "object radii");
  r.get_array(o.stiffness, n, "object stiffness");
  r.get_array(o.bond_damping, n, "object damping");
  r.get_array(o.drag, n, "object drag");
  r.get_array(o.friction, n, "object friction");
  r.get_array(o.tolerance, n, "object tolerance");
  r.get_array(o.fixed, n, "object fixed flags");
  r.get_array(o.material, n, "object materials");
  r.get_array(o.group, n, "object groups");
  for (std::uint32_t i = 0; i < n; ++i) {
    if (o.material[i] >= nm) r.fail("object " + std::to_string(i) + ": material index out of range");
    if (o.group[i] != kNoGroup && o.group[i] >= ng) r.fail("object " + std::to_string(i) + ": group index out of range");
    if (o.fixed[i] > 1) r.fail("object " + std::to_string(i) + ": fixed flag is not 0 or 1");
  }

  ConnectionStore& c = world.connections;
  const std::uint32_t m = r.count("connections", 4 + 4 + 5 * 8 + 1);
  r.get_array(c.a, m, "connection ends");
  r.get_array(c.b, m, "connection ends");
  r.get_array(c.rest_length, m, "connection lengths");
  r.get_array(c.stiffness, m, "connection stiffness");
  r.get_array(c.damping, m, "connection damping");
  r.get_array(c.friction, m, "connection friction");
  r.get_array(c.tolerance, m, "connection tolerance");
  r.get_array(c.kind, m, "connection kinds");
  // Every object's and connection's values (finite, in range; at least one object).
  check_world_values(world, where);
  for (std::uint32_t k = 0; k < m; ++k) {
    if (!(c.a[k] < c.b[k]) || c.b[k] >= n) r.fail("connection " + std::to_string(k) + ": object indices out of range");
    if (static_cast<unsigned>(c.kind[k]) > 2) r.fail("connection " + std::to_string(k) + ": unknown kind");
  }

  const std::uint32_t nv = version >= 2 ? r.count("solver guess", 24) : 0;
  if (nv != 0 && nv != n) r.fail("solver guess: " + std::to_string(nv) + " entries for " + std::to_string(n) + " objects");
  if (nv != 0) {
    r.get_array(world.velocity_change, nv, "solver guess");
    for (const Vec3& v : world.velocity_change) {
      if (!v.allFinite()) r.fail("solver guess: a value is not finite");
    }
  }

  if (version >= 4) read_coarse_level(r, world);

  const std::uint32_t ns = r.count("surfaces", 8);
  for (std::uint32_t si = 0; si < ns; ++si) {
    Surface sf;
    const std::uint32_t nv = r.get<std::uint32_t>("surface");
    const std::uint32_t nt = r.get<std::uint32_t>("surface");
    const std::uint64_t need = static_cast<std::uint64_t>(nv) * (24 + 32 + 32 + 4 + 12) + static_cast<std::uint64_t>(nt) * 12;
    if (need > r.left()) r.fail("surface " + std::to_string(si) + ": counts are more than the file holds");
    r.get_array(sf.rest.positions, nv, "surface vertices");
    r.get_array(sf.rest.triangles, nt, "surface triangles");
    for (const Vec3& p : sf.rest.positions) if (!p.allFinite()) r.fail("surface vertices: a value is not finite");
    for (const auto& t : sf.rest.triangles) {
      for (Index v : t) if (v >= nv) r.fail("surface " + std::to_string(si) + ": triangle index out of range");
    }
    sf.binding.resize(nv);
    for (VertexBinding& b : sf.binding) {
      b.object = r.get<std::array<Index, 8>>("surface binding");
      b.weight = r.get<std::array<float, 8>>("surface binding");
      b.primary = r.get<Index>("surface binding");
      for (int k = 0; k < 3; ++k) b.offset[k] = r.get<float>("surface binding");
      for (float x : b.weight) if (!std::isfinite(x)) r.fail("surface binding: a weight is not finite");
      if (!b.offset.allFinite()) r.fail("surface binding: an offset is not finite");
      for (Index ob : b.object) if (ob != kNoIndex && ob >= n) r.fail("surface binding: object index out of range");
      if (b.primary != kNoIndex && b.primary >= n) r.fail("surface binding: object index out of range");
    }
    for (int k = 0; k < 3; ++k) sf.color[k] = r.get<float>("surface colour");
    if (!sf.color.allFinite()) r.fail("surface " + std::to_string(si) + ": colour is not finite");
    sf.spacing = checked_setting(r, r.get<double>("surface spacing"), "surface spacing", 0.0, true);
    state.surfaces.push_back(std::move(sf));
  }
  if (r.left() != 0) r.fail("corrupt: " + std::to_string(r.left()) + " bytes left after the last section");
  return state;
}

}  // namespace sculpt
