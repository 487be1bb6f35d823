// Keyboard manipulators: rigid blocks of a hard material that the user moves
// (the paper's "three very basic manipulators ... navigable through keyboard
// input").
//
// A manipulator is a rigid group whose objects are immovable (inverse mass 0)
// and kinematic: the stepper moves an object of inverse mass 0 with its
// velocity, so giving the group's objects one velocity moves the block
// rigidly. It acts on the material only through the contact connections the
// vicinity phase makes, and it "feels" the material through those contacts'
// forces (Stepper::contact_forces summed over its objects).
//
// Everything here is plain core code (no SDL, no clock): tests drive it
// directly, and the session applies key events to it at step boundaries.
#pragma once

#include <sculpt/stepper.h>
#include <sculpt/types.h>
#include <sculpt/world.h>

#include <string>
#include <vector>

namespace sculpt {

/// Prefix of the rigid-group names that are manipulators ("manipulator-1", ...).
inline constexpr const char* kManipulatorPrefix = "manipulator";

/// One block manipulator: a rigid group moved kinematically.
class Manipulator {
 public:
  /// The manipulator made of the objects of rigid group `group` of `world`;
  /// makes them immovable (fixed) so they move only with their velocity.
  Manipulator(World& world, Index group);

  /// Name of its rigid group.
  const std::string& name() const { return m_name; }
  /// Its rigid group.
  Index group() const { return m_group; }
  /// Its objects, ascending.
  const std::vector<Index>& members() const { return m_members; }

  /// Gives every object of the block velocity v (m/s); zero stops it.
  void set_velocity(World& world, const Vec3& v);
  /// Before a step of dt seconds: lowers the block's downward speed so that its
  /// lowest sphere stops on the floor instead of passing into it (the
  /// velocity set by set_velocity is kept and applies again once it rises).
  void keep_above_floor(World& world, double dt) const;
  /// The velocity last set, m/s.
  const Vec3& velocity() const { return m_velocity; }

  /// Bounds of its objects' centres grown by one largest diameter of them, m:
  /// the region F acts on (material touching the block is inside it).
  Box box(const World& world) const;

  /// Fixes the material objects (not in a rigid group) whose centres lie in
  /// box() and remembers them; returns how many were fixed.
  Index fix_inside(World& world);
  /// Frees the objects fix_inside fixed; returns how many.
  Index free_held(World& world);
  /// F: frees what it holds when it holds anything, else fixes what lies inside.
  /// Returns the number of objects whose flag changed.
  Index toggle_fix(World& world);
  /// Objects fixed by fix_inside and not freed yet.
  const std::vector<Index>& held() const { return m_held; }

  /// What the material pushed it with over the last substep of `stepper`, N:
  /// the contact forces on its objects plus the push on its solid box.
  Vec3 contact_force(const Stepper& stepper) const;

 private:
  std::string m_name;
  Index m_group = kNoGroup;
  std::vector<Index> m_members;
  std::vector<Index> m_held;
  Vec3 m_velocity = Vec3::Zero();
};

/// The rigid groups of `world` whose name starts with kManipulatorPrefix,
/// in key order: by name, so "manipulator-1" is key 1.
std::vector<Index> manipulator_groups(const World& world);

/// Per rigid group of `world`, the key order of its manipulator
/// (manipulator_groups), or kNoIndex for a group that is none.
std::vector<Index> manipulator_of_group(const World& world);

/// The manipulators of `world`, one per manipulator_groups entry, in key order.
std::vector<Manipulator> find_manipulators(World& world);

}  // namespace sculpt
