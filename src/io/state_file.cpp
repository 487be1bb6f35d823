// State files (docs/state-format.md): a header, a payload of little-endian
// fields in a fixed order, and an FNV-1a checksum of the payload.
#include <sculpt/errors.h>
#include <sculpt/state_file.h>

#include <unistd.h>

#include <bit>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <type_traits>

namespace sculpt {
namespace {

static_assert(std::endian::native == std::endian::little, "state files are little-endian");

constexpr char kMagic[8] = {'S', 'C', 'U', 'L', 'P', 'T', 'S', 'T'};
constexpr std::size_t kHeaderBytes = 8 + 4 + 4 + 8;  // magic, version, flags, payload size

std::uint64_t fnv1a(const char* data, std::size_t n) {
  std::uint64_t h = 1469598103934665603ull;
  for (std::size_t i = 0; i < n; ++i) h = (h ^ static_cast<unsigned char>(data[i])) * 1099511628211ull;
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

template <class T>
void check_finite(const Reader& r, const std::vector<T>& v, const char* what) {
  for (const auto& x : v) {
    bool ok;
    if constexpr (std::is_floating_point_v<T>) {
      ok = std::isfinite(x);
    } else {
      ok = x.allFinite();
    }
    if (!ok) r.fail(std::string(what) + ": a value is not finite");
  }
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
  const std::uint64_t sum = fnv1a(payload.data(), payload.size());
  file.append(reinterpret_cast<const char*>(&sum), 8);

  const std::string tmp = path + ".tmp";
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (f == nullptr) throw InputError("cannot save state to '" + path + "': " + std::strerror(errno));
  const bool wrote = std::fwrite(file.data(), 1, file.size(), f) == file.size();
  const int write_errno = errno;
  const bool flushed = std::fflush(f) == 0 && ::fsync(fileno(f)) == 0;
  const bool closed = std::fclose(f) == 0;
  if (!wrote || !flushed || !closed) {
    std::remove(tmp.c_str());
    throw InputError("cannot save state to '" + path + "': " + std::strerror(wrote ? errno : write_errno) +
                     " (the previous file, if any, is unchanged)");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string reason = std::strerror(errno);
    std::remove(tmp.c_str());
    throw InputError("cannot save state to '" + path + "': " + reason);
  }
}

SimulationState load_state(const std::string& path) {
  const std::string where = "state file '" + path + "'";
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot open " + where + ": " + std::strerror(errno));
  std::string file((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (file.empty()) throw InputError(where + ": the file is empty");
  if (file.size() < sizeof kMagic || std::memcmp(file.data(), kMagic, sizeof kMagic) != 0) {
    throw InputError(where + ": not a sculpt state file (it does not start with SCULPTST)");
  }
  if (file.size() < kHeaderBytes) throw InputError(where + ": truncated: the header is incomplete");
  std::uint32_t version = 0;
  std::uint64_t size = 0;
  std::memcpy(&version, file.data() + 8, 4);
  std::memcpy(&size, file.data() + 16, 8);
  if (version != kStateFormatVersion) {
    throw InputError(where + ": format version " + std::to_string(version) + ", this sculpt reads version " +
                     std::to_string(kStateFormatVersion));
  }
  if (file.size() - kHeaderBytes < 8 || size != file.size() - kHeaderBytes - 8) {
    throw InputError(where + ": truncated or padded: the header announces " + std::to_string(size) +
                     " bytes of data, the file holds " +
                     std::to_string(file.size() > kHeaderBytes + 8 ? file.size() - kHeaderBytes - 8 : 0));
  }
  std::uint64_t stored_sum = 0;
  std::memcpy(&stored_sum, file.data() + kHeaderBytes + size, 8);
  if (fnv1a(file.data() + kHeaderBytes, size) != stored_sum) {
    throw InputError(where + ": corrupt: the checksum does not match the data");
  }

  Reader r(file.data() + kHeaderBytes, size, where);
  SimulationState state;
  World& world = state.world;
  WorldSettings& s = world.settings;
  s.dt = r.get<double>("settings");
  s.dt_safety = r.get<double>("settings");
  const auto integrator = r.get<std::uint8_t>("settings");
  if (integrator > 2) r.fail("settings: unknown integrator " + std::to_string(integrator));
  s.integrator = static_cast<Integrator>(integrator);
  for (int k = 0; k < 3; ++k) s.gravity[k] = r.get<double>("settings");
  s.duration = r.get<double>("settings");
  s.slip_velocity = r.get<double>("settings");
  const auto vicinity = r.get<std::uint8_t>("settings");
  if (vicinity > 2) r.fail("settings: unknown vicinity method " + std::to_string(vicinity));
  s.vicinity = static_cast<VicinityMethod>(vicinity);
  s.leaf_size = r.get<std::int32_t>("settings");
  if (s.leaf_size < 1) r.fail("settings: leaf size below 1");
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
      s.solver_iterations < 1 || !(s.max_travel > 0.0 && s.max_travel <= 1.0)) {
    r.fail("settings: substeps, solver tolerance, solver iterations or max travel out of range");
  }
  world.time = r.get<double>("time");
  world.step_count = r.get<std::uint64_t>("step count");
  state.time_step = r.get<double>("time step");

  const std::uint32_t nm = r.count("materials", 4 + 9 * 8 + 12);
  for (std::uint32_t i = 0; i < nm; ++i) {
    Material m;
    m.name = r.get_string("material name");
    m.density = r.get<double>("materials");
    m.stiffness = r.get<double>("materials");
    m.bond_damping = r.get<double>("materials");
    m.drag = r.get<double>("materials");
    m.friction = r.get<double>("materials");
    m.tolerance = r.get<double>("materials");
    m.adhesion = r.get<double>("materials");
    m.yield_strain = r.get<double>("materials");
    m.flow_rate = r.get<double>("materials");
    if (!(m.yield_strain >= 0.0) || !(m.flow_rate >= 0.0) || !std::isfinite(m.yield_strain + m.flow_rate)) {
      r.fail("material " + m.name + ": yield strain or flow rate out of range");
    }
    for (int k = 0; k < 3; ++k) m.color[k] = r.get<float>("materials");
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
  check_finite(r, o.position, "object positions");
  check_finite(r, o.velocity, "object velocities");
  check_finite(r, o.mass, "object masses");
  check_finite(r, o.radius, "object radii");
  for (std::uint32_t i = 0; i < n; ++i) {
    if (o.material[i] >= nm) r.fail("object " + std::to_string(i) + ": material index out of range");
    if (o.group[i] != kNoGroup && o.group[i] >= ng) r.fail("object " + std::to_string(i) + ": group index out of range");
    if (!(o.mass[i] > 0.0) || !(o.radius[i] > 0.0)) r.fail("object " + std::to_string(i) + ": mass and radius must be > 0");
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
  check_finite(r, c.rest_length, "connection lengths");
  for (std::uint32_t k = 0; k < m; ++k) {
    if (!(c.a[k] < c.b[k]) || c.b[k] >= n) r.fail("connection " + std::to_string(k) + ": object indices out of range");
    if (static_cast<unsigned>(c.kind[k]) > 2) r.fail("connection " + std::to_string(k) + ": unknown kind");
  }

  const std::uint32_t nv = r.count("solver guess", 24);
  if (nv != 0 && nv != n) r.fail("solver guess: " + std::to_string(nv) + " entries for " + std::to_string(n) + " objects");
  if (nv != 0) {
    r.get_array(world.velocity_change, nv, "solver guess");
    check_finite(r, world.velocity_change, "solver guess");
  }

  const std::uint32_t ns = r.count("surfaces", 8);
  for (std::uint32_t si = 0; si < ns; ++si) {
    Surface sf;
    const std::uint32_t nv = r.get<std::uint32_t>("surface");
    const std::uint32_t nt = r.get<std::uint32_t>("surface");
    const std::uint64_t need = static_cast<std::uint64_t>(nv) * (24 + 32 + 32 + 4 + 12) + static_cast<std::uint64_t>(nt) * 12;
    if (need > r.left()) r.fail("surface " + std::to_string(si) + ": counts are more than the file holds");
    r.get_array(sf.rest.positions, nv, "surface vertices");
    r.get_array(sf.rest.triangles, nt, "surface triangles");
    check_finite(r, sf.rest.positions, "surface vertices");
    for (const auto& t : sf.rest.triangles) {
      for (Index v : t) if (v >= nv) r.fail("surface " + std::to_string(si) + ": triangle index out of range");
    }
    sf.binding.resize(nv);
    for (VertexBinding& b : sf.binding) {
      b.object = r.get<std::array<Index, 8>>("surface binding");
      b.weight = r.get<std::array<float, 8>>("surface binding");
      b.primary = r.get<Index>("surface binding");
      for (int k = 0; k < 3; ++k) b.offset[k] = r.get<float>("surface binding");
      for (Index ob : b.object) if (ob != kNoIndex && ob >= n) r.fail("surface binding: object index out of range");
      if (b.primary != kNoIndex && b.primary >= n) r.fail("surface binding: object index out of range");
    }
    for (int k = 0; k < 3; ++k) sf.color[k] = r.get<float>("surface colour");
    sf.spacing = r.get<double>("surface spacing");
    state.surfaces.push_back(std::move(sf));
  }
  if (r.left() != 0) r.fail("corrupt: " + std::to_string(r.left()) + " bytes left after the last section");
  return state;
}

}  // namespace sculpt
