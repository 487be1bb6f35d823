// The test data of the paper's timing experiment ("Results"): K copies of its
// aggregate, a 5 x 5 x 17 bar of 425 objects (ours has 3928 connections: the
// 26-neighbour lattice), scattered irregularly in space with differing
// velocities, so that they collide while they are timed.
//
// Placement re-implements the `aggregates` kind of shared/bench/gen_spheres.py
// (random sequential addition): each bar gets a uniformly random centre in a
// cube and a uniformly random rotation, and is kept when its oriented bounding
// box (lattice extent plus the sphere radius) overlaps no box placed before.
// The cube is sized so that the boxes fill `volume_fraction` of it. Because
// the boxes contain every sphere whole, no two bars touch at the start.
//
// Everything is drawn from one std::mt19937_64 (its output is fixed by the
// C++ standard) with our own conversion to doubles, so one seed gives the same
// suite on every platform that rounds the same way.
#pragma once

#include <sculpt/world.h>

#include <array>
#include <cstdint>
#include <vector>

namespace sculpt {

/// Parameters of the suite; the same parameters give the same suite.
struct BenchSuiteParams {
  int aggregates = 1;                   ///< number of bars K, >= 1
  std::uint64_t seed = 1;               ///< random seed
  std::array<int, 3> counts{5, 5, 17};  ///< objects of one bar along its own x, y, z
  double spacing = 0.01;                ///< lattice spacing, m
  double radius = 0.0055;               ///< object radius, m
  double volume_fraction = 0.2;         ///< bars' boxes / placement cube, (0, 0.35]
  double speed = 2.0;                   ///< mean bar speed, m/s; each bar draws U(0.5, 1.5) times it
  double aim = 0.85;                    ///< weight of "towards the nearest bar" in the direction, [0, 1]
  double spin = 0.5;                    ///< spin tip speed as a fraction of the bar's speed, >= 0
  int max_attempts = 200000;            ///< placement tries per bar before giving up
  /// Slows the whole suite down in time by this factor, > 0: stiffness and
  /// tolerance / s^2, damping, drag and the friction slip velocity / s,
  /// speeds / s. The motion is the
  /// same, s times slower, and the stable time step s times longer; 1 is the
  /// suite's clay (bench_clay).
  double time_scale = 1.0;
};

/// One placed bar.
struct BenchBar {
  Vec3 center = Vec3::Zero();                           ///< centre of its box, m
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  ///< columns: the bar's axes in the world
  Vec3 velocity = Vec3::Zero();                         ///< velocity of the centre, m/s
  Vec3 angular_velocity = Vec3::Zero();                 ///< rad/s
  Index first_object = 0;                               ///< its objects are first_object .. + per bar
};

/// A built suite: the world and how it was laid out.
struct BenchSuite {
  World world;                        ///< the bars, clay, no gravity, auto time step
  std::vector<BenchBar> bars;         ///< in placement order; bar b owns objects b*per_bar ..
  Vec3 half_extent = Vec3::Zero();    ///< half size of a bar's box (lattice + radius), m
  double cube_side = 0.0;             ///< placement cube [0, side]^3 of the centres, m
};

/// The material of the suite: the default scene's clay at 1000 kg/m^3 (the default
/// scene's is 2000), soft, sticky, breaks at 4 N.
Material bench_clay();

/// Builds the suite. Throws std::invalid_argument for bad parameters and
/// std::runtime_error when a bar cannot be placed (volume fraction too high).
BenchSuite build_bench_suite(const BenchSuiteParams& params);

/// True when two oriented boxes (centre, rotation columns = axes, half
/// extents) overlap or touch: the separating-axis test over 15 axes.
bool oriented_boxes_overlap(const Vec3& center_a, const Eigen::Matrix3d& rot_a, const Vec3& half_a,
                            const Vec3& center_b, const Eigen::Matrix3d& rot_b, const Vec3& half_b);

}  // namespace sculpt
