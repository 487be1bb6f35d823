// Basic value types shared by every module.
//
// Positions and velocities are Eigen 3-vectors of doubles: the physics runs in
// double precision so that a stiff lattice integrated for millions of steps
// keeps its shape, and so that results are bit-identical across thread counts
// (no mixed precision, no fused multiply-add; see docs/architecture.md).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>

namespace sculpt {

using Vec3 = Eigen::Vector3d;  ///< metres, metres per second or newtons, by context
using Mat3 = Eigen::Matrix3d;  ///< a 3x3 block
using Index = std::uint32_t;   ///< dense index of an object or a connection

inline constexpr Index kNoIndex = std::numeric_limits<Index>::max();  ///< "none"

/// An axis-aligned box, min <= max component-wise (metres).
struct Box {
  Vec3 min = Vec3::Zero();
  Vec3 max = Vec3::Zero();
  /// True when p lies inside the closed box.
  bool contains(const Vec3& p) const {
    return (p.array() >= min.array()).all() && (p.array() <= max.array()).all();
  }
};

}  // namespace sculpt
