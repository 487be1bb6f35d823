// Keyboard manipulators (include/sculpt/manipulator.h).
#include <sculpt/manipulator.h>

#include <algorithm>
#include <limits>
#include <cstring>

namespace sculpt {

Manipulator::Manipulator(World& world, Index group) : m_group(group) {
  m_name = group < world.group_names.size() ? world.group_names[group] : std::string();
  ObjectStore& obj = world.objects;
  for (Index i = 0; i < obj.size(); ++i) {
    if (obj.group[i] != group) continue;
    m_members.push_back(i);
    if (!obj.fixed[i]) obj.set_fixed(i, true);
  }
  // A block keeps the velocity the scene gave its first object.
  if (!m_members.empty()) m_velocity = obj.velocity[m_members.front()];
}

void Manipulator::set_velocity(World& world, const Vec3& v) {
  m_velocity = v;
  for (Index i : m_members) world.objects.velocity[i] = v;
}

void Manipulator::keep_above_floor(World& world, double dt) const {
  const Floor& floor = world.settings.floor;
  if (!floor.enabled || m_members.empty() || !(dt > 0.0)) return;
  Vec3 v = m_velocity;
  if (v.z() < 0.0) {
    double bottom = std::numeric_limits<double>::infinity();
    for (Index i : m_members) bottom = std::min(bottom, world.objects.position[i].z() - world.objects.radius[i]);
    const double room = std::max(0.0, bottom - floor.height);
    v.z() = std::max(v.z(), -room / dt);
  }
  for (Index i : m_members) world.objects.velocity[i] = v;
}

Box Manipulator::box(const World& world) const {
  Box b;
  if (m_members.empty()) return b;
  const ObjectStore& obj = world.objects;
  b.min = b.max = obj.position[m_members.front()];
  double r = 0.0;
  for (Index i : m_members) {
    b.min = b.min.cwiseMin(obj.position[i]);
    b.max = b.max.cwiseMax(obj.position[i]);
    r = std::max(r, obj.radius[i]);
  }
  b.min.array() -= 2.0 * r;
  b.max.array() += 2.0 * r;
  return b;
}

Index Manipulator::fix_inside(World& world) {
  const Box b = box(world);
  ObjectStore& obj = world.objects;
  Index count = 0;
  for (Index i = 0; i < obj.size(); ++i) {
    if (obj.group[i] != kNoGroup || obj.fixed[i] || !b.contains(obj.position[i])) continue;
    obj.set_fixed(i, true);
    m_held.push_back(i);
    ++count;
  }
  return count;
}

Index Manipulator::free_held(World& world) {
  const Index count = static_cast<Index>(m_held.size());
  for (Index i : m_held) world.objects.set_fixed(i, false);
  m_held.clear();
  return count;
}

Index Manipulator::toggle_fix(World& world) {
  return m_held.empty() ? fix_inside(world) : free_held(world);
}

Vec3 Manipulator::contact_force(const Stepper& stepper) const {
  const std::vector<Vec3>& contact_forces = stepper.contact_forces();
  Vec3 sum = stepper.solid_force(m_group);
  for (Index i : m_members) {
    if (i < contact_forces.size()) sum += contact_forces[i];
  }
  return sum;
}

std::vector<Index> manipulator_groups(const World& world) {
  std::vector<Index> groups;
  const std::size_t prefix = std::strlen(kManipulatorPrefix);
  for (Index g = 0; g < world.group_names.size(); ++g) {
    if (world.group_names[g].compare(0, prefix, kManipulatorPrefix) == 0) groups.push_back(g);
  }
  std::sort(groups.begin(), groups.end(),
            [&](Index a, Index b) { return world.group_names[a] < world.group_names[b]; });
  return groups;
}

std::vector<Index> manipulator_of_group(const World& world) {
  std::vector<Index> order(world.group_names.size(), kNoIndex);
  const std::vector<Index> groups = manipulator_groups(world);
  for (std::size_t k = 0; k < groups.size(); ++k) order[groups[k]] = static_cast<Index>(k);
  return order;
}

std::vector<Manipulator> find_manipulators(World& world) {
  std::vector<Manipulator> out;
  for (Index g : manipulator_groups(world)) out.emplace_back(world, g);
  return out;
}

}  // namespace sculpt
