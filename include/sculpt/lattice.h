// Building blocks: cubic lattices of objects joined to their 26 neighbours.
#pragma once

#include <sculpt/world.h>

#include <array>
#include <string>
#include <vector>

namespace sculpt {

/// Faces of a block, in its own (unrotated) frame.
enum BlockFace : std::uint8_t {
  kFaceMinX = 1, kFaceMaxX = 2, kFaceMinY = 4, kFaceMaxY = 8, kFaceMinZ = 16, kFaceMaxZ = 32,
};

/// Description of a lattice block (settings; the objects it makes are state).
struct BlockDesc {
  std::array<int, 3> counts{5, 5, 17};  ///< objects along x, y, z, each >= 1
  double spacing = 0.01;                ///< distance of lattice neighbours, m, > 0
  double radius = 0.0055;               ///< object radius, m, > 0
  Vec3 center = Vec3::Zero();           ///< centre of the block, m
  Vec3 rotation_deg = Vec3::Zero();     ///< rotation about x, then y, then z, degrees
  Vec3 velocity = Vec3::Zero();         ///< initial velocity of every object, m/s
  Index material = 0;                   ///< index into World::materials
  std::uint8_t fixed_faces = 0;         ///< BlockFace bits: objects on these faces are fixed
  std::vector<Box> fixed_boxes;         ///< world-space boxes: objects inside are fixed
  bool fixed = false;                   ///< every object of the block is fixed
  bool connect = true;                  ///< join lattice neighbours with connections
  Index group = kNoGroup;               ///< rigid group of every object, or kNoGroup
};

/// The first object and the number of objects a block added.
struct BlockRange {
  Index first = 0;
  Index count = 0;
};

/// Adds the block's objects (and, with desc.connect, its 26-neighbour lattice
/// connections with rest length = current distance) to `world`.
BlockRange add_block(World& world, const BlockDesc& desc);

/// Rotation matrix of rotation_deg (about x, then y, then z).
Eigen::Matrix3d rotation_from_degrees(const Vec3& rotation_deg);

}  // namespace sculpt
