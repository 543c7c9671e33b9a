#pragma once

#include <Eigen/Geometry>
#include <array>
#include <memory>
#include <string>
#include <vector>

namespace cairn::stones {
struct Stone;
}

namespace cairn::physics {

/// Index of a body in a World, stable for the World's lifetime: 0, 1, 2, … in
/// the order bodies were added.
using BodyId = int;
/// The static ground plane z = 0, as the other body of a contact.
inline constexpr BodyId kGround = -1;
/// The optional static plinth, as the other body of a contact.
inline constexpr BodyId kPlinth = -2;

/// Surface properties of a body.
struct Material {
  double friction = 0.6;     ///< Coulomb coefficient (Bullet multiplies the two bodies' values)
  double restitution = 0.0;  ///< stones barely bounce
};

/// Settings of a simulated world. Units are SI (metres, seconds, kg).
struct WorldOptions {
  /// Gravity in the world frame (z up).
  Eigen::Vector3d gravity{0.0, 0.0, -9.81};
  /// Fixed integration step. 1/240 s keeps a 10 cm stone falling at 1 m/s
  /// from moving more than ~4 mm per step, well under its size, and resolves
  /// the rocking of a stone on a 1 cm support (period ~0.1 s) with ~25 steps.
  double time_step = 1.0 / 240.0;
  /// Bullet's default collision margin (4 cm) is a third of a stone and would
  /// round every corner the planner judges support on; 0.5 mm keeps GJK/EPA
  /// robust (it needs a margin > 0) while inflating a convex hull, which
  /// Bullet grows outward by the margin, by less than a scan's accuracy.
  double collision_margin = 0.0005;
  /// Solver iterations per step; 20 settles a 10-stone stack without jitter.
  int solver_iterations = 20;
  /// Manifold points farther apart than this (m) do not count as contacts
  /// (Bullet keeps points a little beyond touching for stability).
  double contact_distance = 0.001;
  Material ground;  ///< the ground plane's (and the plinth's) material
  /// A static box on the ground to build on (like a real base stone).
  bool plinth = false;
  Eigen::Vector3d plinth_half_extents{0.15, 0.15,
                                      0.05};  ///< centred at (0, 0, half z): top at z = 2·half z
};

/// A stone's rigid body prepared once and shared by many worlds (a planner
/// builds one World per task from the same models). Immutable and thread
/// safe after construction.
class StoneBodyModel {
 public:
  /// Builds the body of `stone`: its convex collision parts (mesh frame,
  /// metres; at most `max_hull_points` points each, chosen by farthest-point
  /// sampling, so collision stays fast), its mass, and its inertia in the
  /// body frame at the centre of mass along the principal axes (Bullet needs
  /// a diagonal inertia).
  /// @throws std::invalid_argument when the stone has no collision parts or a
  ///   non-positive mass.
  static std::shared_ptr<const StoneBodyModel> FromStone(const stones::Stone& stone,
                                                         double collision_margin,
                                                         int max_hull_points = 96);
  ~StoneBodyModel();
  StoneBodyModel(const StoneBodyModel&) = delete;
  StoneBodyModel& operator=(const StoneBodyModel&) = delete;

  double mass() const;
  /// Principal moments of inertia, kg·m².
  Eigen::Vector3d principal_moments() const;
  /// The body frame (CoM, principal axes) expressed in the mesh frame.
  const Eigen::Isometry3d& mesh_from_body() const;
  /// Collision points in the body frame (all parts together).
  const std::vector<Eigen::Vector3d>& body_points() const;
  /// The same, one list per convex part (in part order; concatenated they are
  /// body_points()). Each part's collision shape is the hull of its points.
  const std::vector<std::vector<Eigen::Vector3d>>& part_points() const;
  /// Outward face planes (n, d; n·x <= d inside) of the first part's hull,
  /// body frame. For one-part stones, the whole collision shape.
  const std::vector<Eigen::Vector4d>& body_planes() const;
  /// Outward face planes of every part's hull, body frame, one list per part.
  const std::vector<std::vector<Eigen::Vector4d>>& part_planes() const;

  struct Impl;
  const Impl& impl() const { return *impl_; }

 private:
  StoneBodyModel();
  std::unique_ptr<Impl> impl_;
};

/// One contact point between two bodies after the last step.
struct Contact {
  BodyId body_a = 0;  ///< a dynamic or static body (never the ground)
  BodyId body_b = 0;  ///< the other one: a body, kGround or kPlinth
  Eigen::Vector3d point_on_a = Eigen::Vector3d::Zero();    ///< world
  Eigen::Vector3d point_on_b = Eigen::Vector3d::Zero();    ///< world
  Eigen::Vector3d position = Eigen::Vector3d::Zero();      ///< midpoint, world
  Eigen::Vector3d normal_on_b = Eigen::Vector3d::UnitZ();  ///< unit, from b towards a
  double distance = 0.0;                                   ///< m, negative when penetrating
  double impulse = 0.0;  ///< N·s, normal impulse applied in the last step
};

/// Everything that determines how a body moves next, stored bit for bit.
struct BodyState {
  std::array<double, 12> transform{};  ///< body frame: basis row-major (9), origin (3)
  std::array<double, 3> linear_velocity{};
  std::array<double, 3> angular_velocity{};
  std::array<double, 3> applied_force{};  ///< persistent force at the CoM, N
  bool mobile = true;
  double friction = 0.0;
  double restitution = 0.0;
  bool operator==(const BodyState& other) const;
};

/// A snapshot of every body in a World (SaveState / RestoreState).
struct WorldState {
  std::vector<BodyState> bodies;
  bool operator==(const WorldState& other) const { return bodies == other.bodies; }
};

/// The physics engines a RigidWorld can be.
enum class Engine { kBullet, kMujoco };

/// "bullet" or "mujoco".
const char* EngineName(Engine engine);
/// Parses "bullet" or "mujoco". @throws cairn::InputError "unknown physics
/// engine 'x' (bullet or mujoco)".
Engine ParseEngine(const std::string& name);

/// What a judge or a digital twin needs from a rigid-body physics engine, so
/// that "it stands" and "reality" need not come from the engine the planner
/// searched in (issue 16). Two engines implement it: Bullet (World, the
/// planner's) and MuJoCo (MujocoWorld in mujoco_world.h, the independent
/// one). The planner's search itself stays on World, whose extra queries
/// (SignedDistance, ContactRegion, applied forces) only it needs.
///
/// A world of rigid bodies on the ground plane z = 0 (optionally a plinth),
/// gravity along WorldOptions::gravity, stepped at WorldOptions::time_step.
/// Deterministic: the same calls in the same order give bit-identical
/// results. Not thread safe. Every accessor taking a BodyId @throws
/// std::out_of_range for an unknown id.
class RigidWorld {
 public:
  virtual ~RigidWorld() = default;

  virtual Engine engine() const = 0;
  virtual const WorldOptions& options() const = 0;

  /// A dynamic box of `half_extents` (all > 0) and `mass` (> 0) centred at `pose`.
  /// @throws std::invalid_argument when a precondition does not hold.
  virtual BodyId AddBox(const Eigen::Vector3d& half_extents, double mass,
                        const Eigen::Isometry3d& pose, const Material& material = {}) = 0;
  /// A dynamic stone whose mesh-file frame is at `mesh_pose`. `model` non-null.
  virtual BodyId AddStone(std::shared_ptr<const StoneBodyModel> model,
                          const Eigen::Isometry3d& mesh_pose, const Material& material) = 0;
  virtual int body_count() const = 0;

  /// Pose of the body frame (centre of mass, principal axes) in the world.
  virtual Eigen::Isometry3d Pose(BodyId body) const = 0;
  virtual void SetPose(BodyId body, const Eigen::Isometry3d& pose) = 0;
  /// Pose of the mesh-file frame (for a box: its centre frame).
  virtual Eigen::Isometry3d MeshPose(BodyId body) const = 0;
  virtual void SetMeshPose(BodyId body, const Eigen::Isometry3d& mesh_pose) = 0;
  virtual Eigen::Vector3d CenterOfMass(BodyId body) const = 0;
  virtual double Mass(BodyId body) const = 0;
  /// Body-frame collision points moved to the world.
  virtual std::vector<Eigen::Vector3d> WorldPoints(BodyId body) const = 0;

  virtual Eigen::Vector3d LinearVelocity(BodyId body) const = 0;
  virtual Eigen::Vector3d AngularVelocity(BodyId body) const = 0;
  virtual void SetVelocity(BodyId body, const Eigen::Vector3d& linear,
                           const Eigen::Vector3d& angular) = 0;

  /// An immobile body is kinematic: it does not move unless posed, and what
  /// it touches cannot push it (infinite mass), like a stone in the gripper.
  virtual void SetMobile(BodyId body, bool mobile) = 0;
  virtual bool IsMobile(BodyId body) const = 0;

  virtual void Step(int steps = 1) = 0;
  virtual long long steps_taken() const = 0;

  /// Contact points of the last step involving `body` (as a or b), each with
  /// its normal impulse of that step (N·s).
  virtual std::vector<Contact> ContactsOf(BodyId body) const = 0;
  /// Total kinetic energy of all mobile bodies, J.
  virtual double KineticEnergy() const = 0;

  /// Every body's full state, and back: stepping after RestoreState gives
  /// exactly what stepping from the saved moment gives in a freshly built
  /// world. @throws std::invalid_argument for another body count.
  virtual WorldState SaveState() const = 0;
  virtual void RestoreState(const WorldState& state) = 0;
};

/// A fresh world of `engine` with `options`.
/// @throws cairn::InputError when the engine is not built into this binary.
std::unique_ptr<RigidWorld> MakeWorld(Engine engine, const WorldOptions& options);

/// A Bullet rigid-body world in double precision with a static ground plane at
/// z = 0 (and optionally a plinth). Deterministic: the same calls in the same
/// order give bit-identical results. Not thread safe: use one World per task.
class World final : public RigidWorld {
 public:
  explicit World(const WorldOptions& options = {});
  ~World() override;
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  Engine engine() const override { return Engine::kBullet; }

  /// Adds a dynamic box. `half_extents` in metres, all > 0; `mass` > 0 kg;
  /// `pose` of its centre.
  /// @throws std::invalid_argument when a precondition does not hold.
  BodyId AddBox(const Eigen::Vector3d& half_extents, double mass, const Eigen::Isometry3d& pose,
                const Material& material = {}) override;

  /// Adds a dynamic stone whose mesh-file frame is at `mesh_pose`.
  /// @throws std::invalid_argument as StoneBodyModel::FromStone.
  BodyId AddStone(const stones::Stone& stone, const Eigen::Isometry3d& mesh_pose,
                  const Material& material);
  /// The same from a prepared model (shared between worlds). `model` non-null.
  BodyId AddStone(std::shared_ptr<const StoneBodyModel> model, const Eigen::Isometry3d& mesh_pose,
                  const Material& material) override;

  int body_count() const override;

  /// Pose of the body frame (centre of mass, principal axes) in the world.
  /// Every accessor taking a BodyId @throws std::out_of_range for an unknown id.
  Eigen::Isometry3d Pose(BodyId body) const override;
  void SetPose(BodyId body, const Eigen::Isometry3d& pose) override;
  /// Pose of the mesh-file frame (for a box: its centre frame).
  Eigen::Isometry3d MeshPose(BodyId body) const override;
  void SetMeshPose(BodyId body, const Eigen::Isometry3d& mesh_pose) override;
  /// The body frame expressed in the mesh frame (constant per body).
  Eigen::Isometry3d MeshFromBody(BodyId body) const;
  Eigen::Vector3d CenterOfMass(BodyId body) const override;
  double Mass(BodyId body) const override;
  /// Body-frame collision points moved to the world (for extents and tests).
  std::vector<Eigen::Vector3d> WorldPoints(BodyId body) const override;

  Eigen::Vector3d LinearVelocity(BodyId body) const override;
  Eigen::Vector3d AngularVelocity(BodyId body) const override;
  void SetVelocity(BodyId body, const Eigen::Vector3d& linear,
                   const Eigen::Vector3d& angular) override;

  /// An immobile body is static (infinite mass, zero velocity) until made
  /// mobile again. Switching clears all contact caches.
  void SetMobile(BodyId body, bool mobile) override;
  bool IsMobile(BodyId body) const override;
  void SetAllMobile(bool mobile);

  void SetMaterial(BodyId body, const Material& material);

  /// Bullet's velocity damping of a body: each second the linear and angular
  /// velocities keep (1 - linear) and (1 - angular) of themselves; 0 (the
  /// default) is none. Not part of the saved state.
  /// Precondition: both in [0, 1].
  void SetDamping(BodyId body, double linear, double angular);

  /// A force (N, world frame) applied at the centre of mass in every step
  /// until changed or cleared.
  void SetAppliedForce(BodyId body, const Eigen::Vector3d& force);
  void ClearAppliedForces();

  /// Advances the simulation by `steps` fixed steps of options().time_step.
  void Step(int steps = 1) override;
  /// Steps taken since construction.
  long long steps_taken() const override;

  /// Contact points of the last step closer than options().contact_distance.
  std::vector<Contact> Contacts() const;
  /// Those involving `body` (as a or b).
  std::vector<Contact> ContactsOf(BodyId body) const override;

  /// Signed distance (m, negative inside) of a world point from the raw
  /// collision hull of `body` (kGround, kPlinth allowed), without margin.
  /// Exact inside and near faces; a lower bound farther out.
  double SignedDistance(BodyId body, const Eigen::Vector3d& point) const;

  /// The region where `a` bears on `b` after the last step, as world points:
  /// the contact points Bullet reports between them plus every collision
  /// vertex of either body within `band` (m) of the other's raw hull. Bullet
  /// keeps at most 4 manifold points per pair, placed by GJK wherever it
  /// converged, which is not enough to outline a face lying on a face; the
  /// vertices are. Empty when the bodies do not touch.
  std::vector<Eigen::Vector3d> ContactRegion(BodyId a, BodyId b, double band) const;

  /// Total kinetic energy (translational + rotational) of all mobile bodies, J.
  double KineticEnergy() const override;
  /// Kinetic energy of one body (0 when immobile), J.
  double KineticEnergy(BodyId body) const;

  /// Every body's full state.
  WorldState SaveState() const override;
  /// Puts every body back into `state` bit for bit and clears every contact
  /// manifold, the broadphase's pair cache and the solver's warm-start data,
  /// so that stepping afterwards gives exactly what stepping from the saved
  /// moment would have given in a freshly built world.
  /// @throws std::invalid_argument when `state` has another body count.
  void RestoreState(const WorldState& state) override;

  const WorldOptions& options() const override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cairn::physics
