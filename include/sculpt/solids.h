// Solid bodies: the tools and walls of a scene as shapes the material cannot
// enter.
//
// A rigid group whose objects are all immovable (a wall, a clamp, a block
// manipulator, which moves kinematically) is, besides its spheres, a solid
// box: the bounds of its spheres. Its spheres make contact connections with
// the material as any object does (adhesion, friction, what the tool feels);
// the box closes the gaps between them. A material object whose sphere
// reaches into the box is pushed back out of it along the box's nearest
// face, as by a contact with the box's surface: the same law as the floor's,
// with the stiffness, damping and friction a contact of the two materials
// would have (combine_contact), the damping raised to half the critical.
// An object pinched between two solids is left to their spheres' contacts.
// So no object is left inside a tool, and a tool that has been withdrawn
// from the material feels nothing (docs/model.md, "Solid tools and walls").
//
// Only a group that is a box is a solid: its centres fill an axis-aligned
// grid (an unrotated [[block]]) whose neighbours are no farther apart than
// a diameter, so its spheres touch or overlap. Any other rigid group (a
// rotated block, an imported mesh, loose spheres, two blocks in one group)
// acts through its spheres' contacts alone.
#pragma once

#include <sculpt/types.h>
#include <sculpt/world.h>

#include <vector>

namespace sculpt {

/// One solid: a rigid group of immovable objects taken as a box.
struct Solid {
  Index group = kNoGroup;   ///< the rigid group
  Box box;                  ///< bounds of its spheres (centre +- radius), m
  Vec3 velocity = Vec3::Zero();  ///< its objects' common velocity, m/s
  double stiffness = 0.0;   ///< its objects' contact stiffness k, N/m
  double damping = 0.0;     ///< its objects' contact damping b, N s/m
  double friction = 0.0;    ///< its objects' friction coefficient u
};

/// is_box[g] = 1 when rigid group g of `world` is box-shaped (see above),
/// else 0; one entry per group. The shape of a rigid group does not change
/// as it moves, so callers keep this until the objects change.
void find_box_groups(const World& world, std::vector<std::uint8_t>& is_box);

/// Fills `out` with the solids of `world`: every box-shaped rigid group
/// (is_box, from find_box_groups) whose objects are all immovable (inverse
/// mass 0) and share one velocity, in group order. Material parameters are
/// those of each group's first object. Allocation-free once `out` and
/// `scratch` have room for the group count.
void find_solids(const World& world, const std::vector<std::uint8_t>& is_box, std::vector<Solid>& out,
                 std::vector<std::uint8_t>& scratch);
/// The same, finding the box-shaped groups first (allocates).
void find_solids(const World& world, std::vector<Solid>& out);

/// How far a sphere at p of radius r reaches into box b, m (> 0: it
/// penetrates), and the box's outward normal there: from the nearest point
/// of the box when the centre is outside, the nearest face when inside.
double box_penetration(const Box& b, const Vec3& p, double r, Vec3& normal);

/// The contact parameters of object i of `objects` against solid s, combined
/// as two objects' are (combine_contact): stiffness, damping, friction.
struct SolidContactParameters {
  double stiffness, damping, friction;
};
SolidContactParameters combine_solid_contact(const ObjectStore& objects, Index i, const Solid& s);

}  // namespace sculpt
