// Lattice blocks: a cubic grid of objects joined to its 26 neighbours.
#include <sculpt/lattice.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>

namespace sculpt {

Eigen::Matrix3d rotation_from_degrees(const Vec3& rotation_deg) {
  constexpr double kRadPerDeg = std::numbers::pi / 180.0;
  const Vec3 r = rotation_deg * kRadPerDeg;
  // Rotate about x first, then y, then z: R = Rz * Ry * Rx.
  return (Eigen::AngleAxisd(r.z(), Vec3::UnitZ()) * Eigen::AngleAxisd(r.y(), Vec3::UnitY()) *
          Eigen::AngleAxisd(r.x(), Vec3::UnitX()))
      .toRotationMatrix();
}

BlockRange add_block(World& world, const BlockDesc& desc) {
  const int nx = desc.counts[0], ny = desc.counts[1], nz = desc.counts[2];
  const Material& material = world.materials[desc.material];
  const double mass = material.density * desc.spacing * desc.spacing * desc.spacing;
  const Eigen::Matrix3d rot = rotation_from_degrees(desc.rotation_deg);
  const Vec3 half_extent(0.5 * (nx - 1) * desc.spacing, 0.5 * (ny - 1) * desc.spacing,
                         0.5 * (nz - 1) * desc.spacing);
  const Index first = world.objects.size();
  const auto index_of = [&](int x, int y, int z) {
    return first + static_cast<Index>((z * ny + y) * nx + x);
  };

  // Room grows geometrically: a scene of many blocks must not copy the
  // stores once per block.
  const auto grow = [](auto& store, std::size_t capacity, std::size_t need) {
    if (capacity < need) store.reserve(std::max(need, 2 * capacity));
  };
  const std::size_t count = static_cast<std::size_t>(nx) * ny * nz;
  grow(world.objects, world.objects.position.capacity(), first + count);

  // Objects, x fastest.
  for (int z = 0; z < nz; ++z) {
    for (int y = 0; y < ny; ++y) {
      for (int x = 0; x < nx; ++x) {
        const Vec3 local = Vec3(x, y, z) * desc.spacing - half_extent;
        const Vec3 p = desc.center + rot * local;
        std::uint8_t faces = 0;
        if (x == 0) faces |= kFaceMinX;
        if (x == nx - 1) faces |= kFaceMaxX;
        if (y == 0) faces |= kFaceMinY;
        if (y == ny - 1) faces |= kFaceMaxY;
        if (z == 0) faces |= kFaceMinZ;
        if (z == nz - 1) faces |= kFaceMaxZ;
        bool is_fixed = desc.fixed || (faces & desc.fixed_faces) != 0;
        for (const Box& box : desc.fixed_boxes) is_fixed = is_fixed || box.contains(p);
        world.objects.add(p, desc.velocity, mass, desc.radius, material, desc.material,
                          is_fixed, desc.group);
      }
    }
  }

  // Connections to the 13 "forward" neighbours of each object, so each of
  // the 26-neighbour links is made once; rest length = the lattice distance.
  if (desc.connect) {
    const std::size_t per_object = 13;
    grow(world.connections, world.connections.a.capacity(),
         world.connections.size() + per_object * count);
    for (int z = 0; z < nz; ++z) {
      for (int y = 0; y < ny; ++y) {
        for (int x = 0; x < nx; ++x) {
          const Index i = index_of(x, y, z);
          for (int dz = -1; dz <= 1; ++dz) {
            for (int dy = -1; dy <= 1; ++dy) {
              for (int dx = -1; dx <= 1; ++dx) {
                // Forward half: the first non-zero offset of (dz, dy, dx) is positive.
                const bool forward = dz > 0 || (dz == 0 && (dy > 0 || (dy == 0 && dx > 0)));
                if (!forward) continue;
                const int qx = x + dx, qy = y + dy, qz = z + dz;
                if (qx < 0 || qy < 0 || qz < 0 || qx >= nx || qy >= ny || qz >= nz) continue;
                const Index j = index_of(qx, qy, qz);
                const double rest = desc.spacing * std::sqrt(double(dx * dx + dy * dy + dz * dz));
                world.connections.add(i, j, rest, material.stiffness, material.bond_damping,
                                      0.0 /* friction: contacts only (docs/model.md) */, material.tolerance,
                                      ConnectionKind::kLattice);
              }
            }
          }
        }
      }
    }
  }
  return BlockRange{first, world.objects.size() - first};
}

}  // namespace sculpt
