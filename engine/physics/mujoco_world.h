// MuJoCo as the second RigidWorld engine: the independent judge of "does this
// tower stand" and the "reality" of a digital twin. MuJoCo's headers stay in
// mujoco_world.cc; this header needs only Eigen.
#pragma once

#include <Eigen/Geometry>
#include <memory>
#include <vector>

#include "engine/physics/world.h"

namespace cairn::physics {

/// A MuJoCo 2.2 world with the semantics of RigidWorld (see world.h): ground
/// plane z = 0 (and optionally a plinth), bodies framed at their centre of
/// mass along their principal axes, deterministic, not thread safe (one
/// MujocoWorld per thread; different worlds may run on different threads).
///
/// How it differs from Bullet's World, on purpose or because MuJoCo does:
/// - Contacts have many points. MuJoCo 2.2 collides two convex meshes at one
///   point (MPR), which cannot hold a stone lying flat on another. Here the
///   near-phase functions for hull–hull, box–hull, box–box and plane–hull are
///   replaced (MuJoCo's mjCOLLISIONFUNC table, its extension point): every
///   hull vertex inside the other body and both ends of every hull edge's
///   piece inside it become contacts, i.e. the corners of the overlap patch.
///   As in Bullet, a stone's hull is inflated by options.collision_margin and
///   boxes, the ground and the plinth are exact, so poses settled in Bullet
///   start at rest here.
/// - Friction of a contact is the larger of the two bodies' coefficients
///   (MuJoCo's rule); Bullet multiplies them. Two stones of μ = 0.6 touch with
///   μ = 0.6 here and 0.36 in Bullet. Restitution is stored but not used:
///   contacts are critically damped.
/// - Contacts are soft (MuJoCo's constraint model): a resting 1 kg stone sits
///   ~1 µm deep and creeps ~20 µm in 3 s on a 15° incline (see the .cc).
/// - Immobile bodies are MuJoCo mocap bodies (a kinematic twin of each body
///   whose geoms take over while the body is immobile).
///
/// The model is compiled lazily at the first step; adding a body afterwards
/// recompiles it and carries every body's state across (as SaveState and
/// RestoreState would: the solver's warm start is cleared).
class MujocoWorld final : public RigidWorld {
 public:
  /// @throws std::invalid_argument when options.time_step or
  ///   options.collision_margin is not positive, or the plinth has a
  ///   non-positive half extent.
  explicit MujocoWorld(const WorldOptions& options = {});
  ~MujocoWorld() override;
  MujocoWorld(const MujocoWorld&) = delete;
  MujocoWorld& operator=(const MujocoWorld&) = delete;

  Engine engine() const override { return Engine::kMujoco; }
  const WorldOptions& options() const override;

  /// A dynamic box centred at `pose`. @throws std::invalid_argument unless
  /// every half extent and `mass` are positive, or friction is negative.
  BodyId AddBox(const Eigen::Vector3d& half_extents, double mass, const Eigen::Isometry3d& pose,
                const Material& material = {}) override;
  /// A dynamic stone whose mesh-file frame is at `mesh_pose`; its collision
  /// shape is the hull of each of model->part_points().
  /// @throws std::invalid_argument for a null model or negative friction.
  BodyId AddStone(std::shared_ptr<const StoneBodyModel> model, const Eigen::Isometry3d& mesh_pose,
                  const Material& material) override;
  int body_count() const override;

  /// Every accessor taking a BodyId @throws std::out_of_range for an unknown
  /// id. A pose or velocity set and not stepped since reads back bit for bit.
  Eigen::Isometry3d Pose(BodyId body) const override;
  /// `pose` must be a rigid transform (orthonormal rotation).
  void SetPose(BodyId body, const Eigen::Isometry3d& pose) override;
  Eigen::Isometry3d MeshPose(BodyId body) const override;
  void SetMeshPose(BodyId body, const Eigen::Isometry3d& mesh_pose) override;
  Eigen::Vector3d CenterOfMass(BodyId body) const override;
  double Mass(BodyId body) const override;
  std::vector<Eigen::Vector3d> WorldPoints(BodyId body) const override;

  /// World-frame velocities of the centre of mass (as Bullet's).
  Eigen::Vector3d LinearVelocity(BodyId body) const override;
  Eigen::Vector3d AngularVelocity(BodyId body) const override;
  /// Ignored for an immobile body (it does not move).
  void SetVelocity(BodyId body, const Eigen::Vector3d& linear,
                   const Eigen::Vector3d& angular) override;

  /// An immobile body keeps its pose (SetPose moves it), has zero velocity and
  /// pushes what it touches without being pushed. Making it mobile again
  /// starts it at rest.
  void SetMobile(BodyId body, bool mobile) override;
  bool IsMobile(BodyId body) const override;

  /// Advances by `steps` × options().time_step of simulated time (MuJoCo
  /// integrates each step in substeps(), see the .cc). The first step
  /// compiles the model.
  /// @throws std::invalid_argument for negative `steps`; std::runtime_error
  ///   when MuJoCo rejects the model or the simulation diverges.
  void Step(int steps = 1) override;
  long long steps_taken() const override;

  /// Contacts of the last substep involving `body` (as a or b): body_a is
  /// the body with the larger id, so the ground and the plinth are always
  /// body_b and normal_on_b points from b towards a; `distance` is between
  /// the inflated shapes (negative: overlap); `impulse` is the normal force
  /// × options().time_step. An immobile body's contacts are its twin's, with
  /// its own id. Empty before the first step and after RestoreState or a
  /// body addition, until the next step.
  std::vector<Contact> ContactsOf(BodyId body) const override;
  /// Every contact of the last substep (as ContactsOf).
  std::vector<Contact> Contacts() const;
  double KineticEnergy() const override;

  /// applied_force is always zero (MujocoWorld applies none).
  WorldState SaveState() const override;
  /// Sets every body bit for bit from `state` and clears MuJoCo's warm start,
  /// so stepping afterwards equals stepping a freshly built world given the
  /// same state. @throws std::invalid_argument for another body count or a
  /// non-zero applied force.
  void RestoreState(const WorldState& state) override;

  /// Number of MuJoCo integration substeps per Step (for reports and tests).
  int substeps() const;
  /// Times the MuJoCo model was compiled: at the first step, at the next
  /// step after a body was added, and when the contact buffer grew.
  int compile_count() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cairn::physics
