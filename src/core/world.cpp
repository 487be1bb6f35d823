// World stores, contact parameter combination, energies and diagnostics.
#include <sculpt/world.h>

#include <sculpt/hash.h>
#include <sculpt/solids.h>

#include <algorithm>
#include <functional>
#include <cmath>
#include <cstring>
#include <iterator>
#include <limits>
#include <numeric>

namespace sculpt {

Index ObjectStore::add(const Vec3& p, const Vec3& v, double mass_kg, double radius_m,
                       const Material& m, Index material_index, bool is_fixed,
                       Index group_index) {
  const Index i = size();
  position.push_back(p);
  velocity.push_back(is_fixed ? Vec3::Zero() : v);
  mass.push_back(mass_kg);
  inv_mass.push_back(is_fixed ? 0.0 : 1.0 / mass_kg);
  radius.push_back(radius_m);
  stiffness.push_back(m.stiffness);
  bond_damping.push_back(m.bond_damping);
  drag.push_back(m.drag);
  friction.push_back(m.friction);
  tolerance.push_back(m.adhesion >= 0.0 ? m.adhesion : m.tolerance);
  fixed.push_back(is_fixed ? 1 : 0);
  material.push_back(material_index);
  group.push_back(group_index);
  return i;
}

void ObjectStore::set_fixed(Index i, bool is_fixed) {
  fixed[i] = is_fixed ? 1 : 0;
  inv_mass[i] = is_fixed ? 0.0 : 1.0 / mass[i];
  if (is_fixed) velocity[i].setZero();
}

void ObjectStore::reserve(std::size_t n) {
  position.reserve(n);
  velocity.reserve(n);
  mass.reserve(n);
  inv_mass.reserve(n);
  radius.reserve(n);
  stiffness.reserve(n);
  bond_damping.reserve(n);
  drag.reserve(n);
  friction.reserve(n);
  tolerance.reserve(n);
  fixed.reserve(n);
  material.reserve(n);
  group.reserve(n);
}

Index ConnectionStore::add(Index i, Index j, double rest, double k, double damping_b,
                           double friction_u, double tolerance_t, ConnectionKind origin) {
  const Index c = size();
  a.push_back(std::min(i, j));
  b.push_back(std::max(i, j));
  rest_length.push_back(rest);
  stiffness.push_back(k);
  damping.push_back(damping_b);
  friction.push_back(friction_u);
  tolerance.push_back(tolerance_t);
  kind.push_back(origin);
  return c;
}

namespace {
template <class T>
void compact_field(std::vector<T>& field, const std::vector<std::uint8_t>& keep) {
  std::size_t out = 0;
  for (std::size_t c = 0; c < field.size(); ++c) {
    if (keep[c]) field[out++] = field[c];
  }
  field.resize(out);
}
}  // namespace

void ConnectionStore::compact(const std::vector<std::uint8_t>& keep) {
  compact_field(a, keep);
  compact_field(b, keep);
  compact_field(rest_length, keep);
  compact_field(stiffness, keep);
  compact_field(damping, keep);
  compact_field(friction, keep);
  compact_field(tolerance, keep);
  compact_field(kind, keep);
}

namespace {
template <class T>
void remove_sorted(std::vector<T>& field, std::span<const Index> removed) {
  std::size_t out = removed[0];
  for (std::size_t k = 0; k < removed.size(); ++k) {
    const std::size_t begin = static_cast<std::size_t>(removed[k]) + 1;
    const std::size_t end = k + 1 < removed.size() ? static_cast<std::size_t>(removed[k + 1]) : field.size();
    std::copy(field.begin() + static_cast<std::ptrdiff_t>(begin), field.begin() + static_cast<std::ptrdiff_t>(end),
              field.begin() + static_cast<std::ptrdiff_t>(out));
    out += end - begin;
  }
  field.resize(out);
}
}  // namespace

void ConnectionStore::compact(std::span<const Index> removed) {
  if (removed.empty()) return;
  remove_sorted(a, removed);
  remove_sorted(b, removed);
  remove_sorted(rest_length, removed);
  remove_sorted(stiffness, removed);
  remove_sorted(damping, removed);
  remove_sorted(friction, removed);
  remove_sorted(tolerance, removed);
  remove_sorted(kind, removed);
}

void ConnectionStore::reserve(std::size_t n) {
  a.reserve(n);
  b.reserve(n);
  rest_length.reserve(n);
  stiffness.reserve(n);
  damping.reserve(n);
  friction.reserve(n);
  tolerance.reserve(n);
  kind.reserve(n);
}

void ConnectionStore::clear() {
  a.clear();
  b.clear();
  rest_length.clear();
  stiffness.clear();
  damping.clear();
  friction.clear();
  tolerance.clear();
  kind.clear();
}

Material default_clay() { return material_preset("clay"); }

namespace {

// The presets, one row each; measured behaviour of each in
// docs/scene-format.md ("Material presets"). adhesion < 0: the tolerance.
struct PresetRow {
  const char* name;
  double density, stiffness, bond_damping, drag, friction, tolerance, adhesion, yield_strain, flow_rate;
  float red, green, blue;
};

constexpr double kNeverBreaks = std::numeric_limits<double>::infinity();

constexpr PresetRow kPresets[] = {
    // soft, flows past 1% strain, a little sticky
    {"clay", 2000.0, 5000.0, 0.3, 0.001, 0.3, 4.0, -1.0, 0.01, 10.0, 0.85f, 0.55f, 0.35f},
    // stiffer and tougher than clay, flows more slowly
    {"plasticine", 1800.0, 8000.0, 0.4, 0.001, 0.4, 8.0, 2.0, 0.015, 15.0, 0.35f, 0.55f, 0.8f},
    // very plastic and sticky
    {"dough", 1200.0, 2000.0, 0.4, 0.002, 0.6, 3.0, 3.0, 0.005, 80.0, 0.93f, 0.85f, 0.65f},
    // elastic, springs back, does not stick
    {"rubber", 1100.0, 3000.0, 0.1, 0.0, 0.8, 20.0, 0.0, 0.0, 0.0, 0.25f, 0.25f, 0.28f},
    // tools and walls: stiff (400x clay: a bar of it sags under 0.1 mm where
    // clay's sags 9 mm), never breaks, never sticks; also what an unknown name gets
    {"steel", 8000.0, 2e6, 1.0, 0.0, 0.3, kNeverBreaks, 0.0, 0.0, 0.0, 0.55f, 0.6f, 0.68f},
};

}  // namespace

std::vector<std::string> material_preset_names() {
  std::vector<std::string> names;
  for (const PresetRow& row : kPresets) names.emplace_back(row.name);
  return names;
}

Material material_preset(const std::string& name) {
  const PresetRow* row = &kPresets[std::size(kPresets) - 1];
  for (const PresetRow& r : kPresets) {
    if (name == r.name) row = &r;
  }
  Material m;
  m.name = name;
  m.density = row->density;
  m.stiffness = row->stiffness;
  m.bond_damping = row->bond_damping;
  m.drag = row->drag;
  m.friction = row->friction;
  m.tolerance = row->tolerance;
  m.adhesion = row->adhesion;
  m.yield_strain = row->yield_strain;
  m.flow_rate = row->flow_rate;
  m.color = Eigen::Vector3f(row->red, row->green, row->blue);
  return m;
}

Index World::find_material(const std::string& name) const {
  for (std::size_t m = 0; m < materials.size(); ++m) {
    if (materials[m].name == name) return static_cast<Index>(m);
  }
  return kNoIndex;
}

Index World::group_index(const std::string& name) {
  for (std::size_t g = 0; g < group_names.size(); ++g) {
    if (group_names[g] == name) return static_cast<Index>(g);
  }
  group_names.push_back(name);
  return static_cast<Index>(group_names.size() - 1);
}

ContactParameters combine_contact(const ObjectStore& objects, Index i, Index j) {
  // Springs in series (harmonic mean, equal to either value when both are
  // equal), damping alike; the weaker surface decides when the contact lets
  // go; friction by the geometric mean, which is 0 when either side is
  // frictionless.
  ContactParameters p{};
  p.rest_length = objects.radius[i] + objects.radius[j];
  p.stiffness = harmonic_mean(objects.stiffness[i], objects.stiffness[j]);
  p.damping = harmonic_mean(objects.bond_damping[i], objects.bond_damping[j]);
  p.friction = std::sqrt(objects.friction[i] * objects.friction[j]);
  p.tolerance = std::min(objects.tolerance[i], objects.tolerance[j]);
  return p;
}

double auto_time_step(const World& world) {
  return world.settings.dt_safety * explicit_stability_limit(world);
}

double explicit_stability_limit(const World& world) {
  const ObjectStore& obj = world.objects;
  const ConnectionStore& con = world.connections;
  const Index n = obj.size();
  // Per object: the sum of stiffness and damping of its connections. An
  // object with no connection yet is charged one contact of its own material,
  // so that the step stays stable when it first touches something.
  std::vector<double> k_sum(n, 0.0), b_sum(n, 0.0);
  for (Index c = 0; c < con.size(); ++c) {
    k_sum[con.a[c]] += con.stiffness[c];
    k_sum[con.b[c]] += con.stiffness[c];
    b_sum[con.a[c]] += con.damping[c];
    b_sum[con.b[c]] += con.damping[c];
  }
  // Each solid (solids.h) an object may touch is one more contact.
  std::vector<Solid> solids;
  find_solids(world, solids);
  double limit = 1.0;  // s; a world with nothing that moves
  for (Index i = 0; i < n; ++i) {
    if (obj.fixed[i]) continue;
    const double h = object_stability_limit(world, i, k_sum[i], b_sum[i], solids);
    if (h > 0.0) limit = std::min(limit, h);
  }
  return limit;
}

double object_stability_limit(const World& world, Index i, double connection_stiffness,
                              double connection_damping, const std::vector<Solid>& solids) {
  const ObjectStore& obj = world.objects;
  double k = std::max(connection_stiffness, obj.stiffness[i]);
  double b = std::max(connection_damping, obj.bond_damping[i]) + obj.drag[i];
  if (world.settings.floor.enabled) {  // the floor is one more spring to an immovable point
    k += world.settings.floor.stiffness;
    b += world.settings.floor.damping;
  }
  for (const Solid& s : solids) {  // each solid it may touch, as one more contact
    const SolidContactParameters p = combine_solid_contact(obj, i, s);
    k += p.stiffness;
    b += p.damping;
  }
  // Symplectic Euler on x'' = -w^2 x - c x' is stable when w^2 h^2 + 2 c h < 4,
  // that is h < 4 / (c + sqrt(c^2 + 4 w^2)). Block Gershgorin: every
  // connection adds at most 2k/m to the largest eigenvalue of M^-1 K in the
  // rows of its two objects (and 2b/m to M^-1 B).
  const double w2 = 2.0 * k * obj.inv_mass[i];
  const double c = 2.0 * b * obj.inv_mass[i];
  return 4.0 / (c + std::sqrt(c * c + 4.0 * w2));
}

double effective_time_step(const World& world) {
  if (world.settings.dt > 0.0) return world.settings.dt;
  if (world.settings.integrator == Integrator::kImplicitEuler) return kImplicitFrameStep;
  return auto_time_step(world);
}

Index renormalize(World& world, const Box* region) {
  Index changed = 0;
  ConnectionStore& con = world.connections;
  const auto& p = world.objects.position;
  for (Index c = 0; c < con.size(); ++c) {
    const Index i = con.a[c], j = con.b[c];
    if (region && !(region->contains(p[i]) && region->contains(p[j]))) continue;
    con.rest_length[c] = (p[i] - p[j]).norm();
    ++changed;
  }
  return changed;
}

double kinetic_energy(const World& world) {
  const ObjectStore& obj = world.objects;
  double e = 0.0;
  for (Index i = 0; i < obj.size(); ++i) {
    if (!obj.fixed[i]) e += 0.5 * obj.mass[i] * obj.velocity[i].squaredNorm();
  }
  return e;
}

double elastic_energy(const World& world) {
  const ConnectionStore& con = world.connections;
  const auto& p = world.objects.position;
  double e = 0.0;
  for (Index c = 0; c < con.size(); ++c) {
    const double stretch = (p[con.a[c]] - p[con.b[c]]).norm() - con.rest_length[c];
    e += 0.5 * con.stiffness[c] * stretch * stretch;
  }
  return e;
}

Vec3 total_momentum(const World& world) {
  const ObjectStore& obj = world.objects;
  Vec3 m = Vec3::Zero();
  for (Index i = 0; i < obj.size(); ++i) {
    if (!obj.fixed[i]) m += obj.mass[i] * obj.velocity[i];
  }
  return m;
}

namespace {

// The pieces of label_pieces, into `piece` (of Index or std::int32_t: `none`
// for a non-member), with `parent` as the union-find's scratch.
template <class Member, class Joins, class Label>
Index label_pieces_into(const World& world, const Member& member, const Joins& joins, std::vector<Index>& parent,
                        std::vector<Label>& piece, Label none) {
  const ObjectStore& obj = world.objects;
  const ConnectionStore& con = world.connections;
  parent.resize(obj.size());
  std::iota(parent.begin(), parent.end(), Index{0});
  const auto find = [&](Index x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (Index c = 0; c < con.size(); ++c) {
    const Index i = con.a[c], j = con.b[c];
    if (!member(i) || !member(j) || !joins(c)) continue;
    const Index ri = find(i), rj = find(j);
    if (ri != rj) parent[std::max(ri, rj)] = std::min(ri, rj);
  }
  // A root is its piece's smallest object, so it is numbered before the rest:
  // pieces are numbered in the order of their smallest objects.
  piece.resize(obj.size());
  Index count = 0;
  for (Index i = 0; i < obj.size(); ++i) {
    if (!member(i)) {
      piece[i] = none;
      continue;
    }
    const Index r = find(i);
    piece[i] = r == i ? static_cast<Label>(count++) : piece[r];
  }
  return count;
}

}  // namespace

Index label_pieces(const World& world, const std::function<bool(Index)>& member,
                   const std::function<bool(Index)>& joins, std::vector<Index>& piece) {
  std::vector<Index> parent;
  return label_pieces_into(world, member, joins, parent, piece, kNoIndex);
}

Index label_components(const World& world, std::vector<std::int32_t>& label, std::vector<Index>& parent) {
  const std::vector<std::uint8_t>& fixed = world.objects.fixed;
  return label_pieces_into(
      world, [&](Index i) { return fixed[i] == 0; }, [](Index) { return true; }, parent, label, std::int32_t{-1});
}

Index label_components(const World& world, std::vector<std::int32_t>& label) {
  std::vector<Index> parent;
  return label_components(world, label, parent);
}

Index count_components(const World& world) {
  std::vector<std::int32_t> label;
  return label_components(world, label);
}

// FNV-1a over the raw bytes (hash.h): the hash changes with any bit of any value.
std::uint64_t state_hash(const World& world) {
  std::uint64_t h = kFnvOffsetBasis;
  const ObjectStore& obj = world.objects;
  fnv1a_append(h, obj.position.data(), obj.position.size() * sizeof(Vec3));
  fnv1a_append(h, obj.velocity.data(), obj.velocity.size() * sizeof(Vec3));
  const ConnectionStore& con = world.connections;
  fnv1a_append(h, con.a.data(), con.a.size() * sizeof(Index));
  fnv1a_append(h, con.b.data(), con.b.size() * sizeof(Index));
  fnv1a_append(h, con.rest_length.data(), con.rest_length.size() * sizeof(double));
  return h;
}

}  // namespace sculpt
