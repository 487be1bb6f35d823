// Solid bodies (include/sculpt/solids.h).
#include <sculpt/solids.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace sculpt {

void find_box_groups(const World& world, std::vector<std::uint8_t>& is_box) {
  const ObjectStore& obj = world.objects;
  const std::size_t groups = world.group_names.size();
  is_box.assign(groups, 0);
  std::vector<std::vector<Index>> members(groups);
  for (Index i = 0; i < obj.size(); ++i) {
    if (obj.group[i] < groups) members[obj.group[i]].push_back(i);
  }
  for (std::size_t g = 0; g < groups; ++g) {
    const std::vector<Index>& m = members[g];
    if (m.empty()) continue;
    const double r = obj.radius[m.front()];
    bool box = true;
    for (Index i : m) box = box && obj.radius[i] == r;
    // The distinct coordinates along each axis (equal within a
    // millionth of a radius), their neighbours at most a diameter apart.
    std::size_t cells = 1;
    for (int a = 0; a < 3 && box; ++a) {
      std::vector<double> c;
      c.reserve(m.size());
      for (Index i : m) c.push_back(obj.position[i][a]);
      std::sort(c.begin(), c.end());
      std::size_t distinct = 1;
      for (std::size_t k = 1; k < c.size(); ++k) {
        const double gap = c[k] - c[k - 1];
        if (gap <= 1e-6 * r) continue;
        if (gap > 2.0 * r * (1.0 + 1e-9)) box = false;
        ++distinct;
      }
      cells *= distinct;
    }
    // A full grid: as many objects as cells, none two in one cell.
    if (box && cells == m.size()) {
      std::vector<Vec3> p;
      p.reserve(m.size());
      for (Index i : m) p.push_back(obj.position[i]);
      std::sort(p.begin(), p.end(), [](const Vec3& x, const Vec3& y) {
        return std::lexicographical_compare(x.data(), x.data() + 3, y.data(), y.data() + 3);
      });
      for (std::size_t k = 1; k < p.size() && box; ++k) box = (p[k] - p[k - 1]).cwiseAbs().maxCoeff() > 1e-6 * r;
    } else {
      box = false;
    }
    is_box[g] = box ? 1 : 0;
  }
}

void find_solids(const World& world, std::vector<Solid>& out) {
  std::vector<std::uint8_t> is_box, scratch;
  find_box_groups(world, is_box);
  find_solids(world, is_box, out, scratch);
}

void find_solids(const World& world, const std::vector<std::uint8_t>& is_box, std::vector<Solid>& out,
                 std::vector<std::uint8_t>& scratch) {
  const ObjectStore& obj = world.objects;
  const std::size_t groups = world.group_names.size();
  out.clear();
  if (groups == 0) return;
  // Per group: 0 no object seen, 1 solid so far, 2 not a solid. `out` holds
  // one slot per group while the objects are scanned, then only the solids.
  scratch.assign(groups, 0);
  out.resize(groups);
  constexpr double kInf = std::numeric_limits<double>::infinity();
  for (Index i = 0; i < obj.size(); ++i) {
    const Index g = obj.group[i];
    if (g == kNoGroup || g >= groups || g >= is_box.size() || !is_box[g] || scratch[g] == 2) continue;
    Solid& s = out[g];
    if (scratch[g] == 0) {
      scratch[g] = 1;
      s.group = g;
      s.box = Box{Vec3::Constant(kInf), Vec3::Constant(-kInf)};
      s.velocity = obj.velocity[i];
      s.stiffness = obj.stiffness[i];
      s.damping = obj.bond_damping[i];
      s.friction = obj.friction[i];
    }
    if (obj.inv_mass[i] != 0.0 || obj.velocity[i] != s.velocity) {
      scratch[g] = 2;  // something in it moves on its own: not a rigid solid
      continue;
    }
    const Vec3 r = Vec3::Constant(obj.radius[i]);
    s.box.min = s.box.min.cwiseMin(obj.position[i] - r);
    s.box.max = s.box.max.cwiseMax(obj.position[i] + r);
  }
  std::size_t kept = 0;
  for (std::size_t g = 0; g < groups; ++g) {
    if (scratch[g] == 1) out[kept++] = out[g];
  }
  out.resize(kept);
}

double box_penetration(const Box& b, const Vec3& p, double r, Vec3& normal) {
  const Vec3 nearest = p.cwiseMax(b.min).cwiseMin(b.max);
  const Vec3 d = p - nearest;
  const double distance2 = d.squaredNorm();
  if (distance2 > 0.0) {
    const double distance = std::sqrt(distance2);
    normal = d / distance;
    return r - distance;
  }
  // The centre is inside: out through the nearest face (the first of equals).
  double best = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    const double below = p[a] - b.min[a], above = b.max[a] - p[a];
    if (below < best) {
      best = below;
      normal = -Vec3::Unit(a);
    }
    if (above < best) {
      best = above;
      normal = Vec3::Unit(a);
    }
  }
  return r + best;
}

SolidContactParameters combine_solid_contact(const ObjectStore& objects, Index i, const Solid& s) {
  return SolidContactParameters{harmonic_mean(objects.stiffness[i], s.stiffness),
                                harmonic_mean(objects.bond_damping[i], s.damping),
                                std::sqrt(objects.friction[i] * s.friction)};
}

}  // namespace sculpt
