#pragma once

// The digital twin's "reality": a Bullet world of its own, separate from
// every world the planner builds, holding the stones as they really are (on
// the table, in the gripper, on the stack). Only the simulated robot and the
// simulated sensors touch it; the planner sees measurements only
// (engine/execution/measurement.h).

#include <Eigen/Geometry>
#include <atomic>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "engine/execution/pose_noise.h"
#include "engine/physics/world.h"
#include "engine/planning/parameters.h"
#include "engine/planning/pose_search.h"

namespace cairn::stones {
struct Stone;
}

namespace cairn::execution {

/// How reality differs from the planner's model of it. Each stone draws its
/// own factors once, uniformly in [1 − spread, 1 + spread].
struct ModelMismatch {
  double friction_spread = 0.0;  ///< relative, of each stone's (and the table's) friction
  double mass_spread = 0.0;      ///< relative, of each stone's mass (inertia scaled alike)
  bool IsZero() const { return friction_spread == 0.0 && mass_spread == 0.0; }
};

/// Parses "friction=0.2,mass=0.05" (relative spreads in [0, 0.9]; "none" for
/// none). @throws cairn::InputError naming the text and the bad part.
ModelMismatch ParseModelMismatch(const std::string& text);

/// The scene at the start of a run.
struct RealityOptions {
  /// Where the tower is built: the planner's origin (it plans the first stone
  /// at x = y = 0). The table stones lie elsewhere.
  Eigen::Vector2d site{0.0, 0.0};
  /// The stones are dropped on a grid of `slot_columns` columns beyond the
  /// site along +y: slots `slot_gap` (m) wider than the largest stone, the
  /// nearest row `site_clearance` (m) from the site plus that size, so no
  /// stone lies within reach of the tower.
  int slot_columns = 3;
  double slot_gap = 0.04;
  /// A robot cell's stone tray (robot::Cell::tray_area): when set, the slot
  /// grid starts at its min corner instead (columns along +x, rows along +y),
  /// where the arm reaches, and every slot must lie inside it.
  std::optional<Eigen::AlignedBox2d> tray;
  double site_clearance = 0.15;
  double drop_height = 0.01;  ///< lowest point above the table when dropped, m
  double settle_time = 3.0;   ///< s of simulated time the dropped stones get to come to rest
  ModelMismatch mismatch;
  /// The engine reality runs in. Bullet is the planner's own; MuJoCo is
  /// not, so the planner meets a world it did not search in, as a real robot
  /// does (docs/stability.md: it also combines two surfaces' friction by
  /// their larger value where Bullet multiplies them).
  physics::Engine engine = physics::Engine::kBullet;
  unsigned long long seed = 1;  ///< yaw of each dropped stone and the mismatch factors
};

/// How many stones the table of `options` holds (three rows of slot_columns).
int TableSlots(const RealityOptions& options);

/// How a stone lies where the table (or tray) has it, before it settles: on
/// its broad face (the principal axis of largest inertia vertical), turned
/// `yaw` about the vertical. The rotation of its mesh-file frame in the
/// world; `body` is the stone's physics body model (its principal axes).
Eigen::Matrix3d LyingRotation(const physics::StoneBodyModel& body, double yaw);

/// How the simulated robot places a stone.
/// The robot's placement error is not here: it is the planner's model of the
/// robot (PlannerParameters::robust_position_sigma, robust_rotation_sigma),
/// given to Place and Carry, so the planner plans for the robot it has.
struct PlacementSettings {
  /// The gripper opens this far (m) above the erroneous target, along +z.
  double release_height = planning::kRobotReleaseHeight;
  /// The final straight descent starts this far (m) above the target.
  double approach_height = 0.06;
  /// The transfer from the table runs this high (m) above the tallest thing
  /// on the way (the stack or the stone's own pick height).
  double transfer_clearance = 0.10;
  /// Descent per simulation step, m (planning::kRobotDescentStep).
  double descent_step = planning::kRobotDescentStep;
  /// Force–torque sensor: the descent stops when the contact force on the
  /// carried stone exceeds this, N (planning::kRobotImpactForce).
  double impact_force = planning::kRobotImpactForce;
  /// s of simulated time the world settles after the release.
  double settle_time = 2.0;
  /// Speed of the robot's transfer motion, m/s (for the simulated robot time).
  double transfer_speed = 0.25;
  /// Time to grasp at the table and to open the gripper, s (robot time).
  double grasp_time = 2.0;
};

/// What happened while placing one stone.
struct PlacementExecution {
  Eigen::Isometry3d target = Eigen::Isometry3d::Identity();     ///< planner's target (mesh frame)
  Eigen::Isometry3d commanded = Eigen::Isometry3d::Identity();  ///< target with the placement error
  Eigen::Isometry3d released = Eigen::Isometry3d::Identity();   ///< where the gripper opened
  Eigen::Isometry3d settled = Eigen::Isometry3d::Identity();    ///< after settle_time
  bool impact_detected = false;          ///< the F/T threshold stopped the descent early
  double peak_contact_force = 0.0;       ///< N, largest contact force felt while descending
  double stopped_above_commanded = 0.0;  ///< m, release height over the commanded pose
  double robot_time = 0.0;               ///< s of simulated robot motion (grasp, transfer, descent)
  long long physics_steps = 0;
};

/// One of the robot's own solids in reality (the arm's links, the gripper).
struct RobotPart {
  std::string name;                          ///< "forearm", "finger_left", …
  std::vector<Eigen::Vector3d> hull_points;  ///< its convex hull, in its own frame, m
};

/// One physics step of a robot motion through reality: every part's pose
/// (cell frame, RealityWorld's part order) and, when the stone in the
/// gripper rides along, its mesh pose.
struct RobotStep {
  std::vector<Eigen::Isometry3d> parts;
  std::optional<Eigen::Isometry3d> held;
};

/// What a robot motion swept through reality did (RealityWorld::SweepRobot).
struct RobotSweep {
  int steps = 0;            ///< physics steps run; the robot stands at the last one's poses
  double peak_force = 0.0;  ///< N, the largest contact force on the robot in one step
  /// The contact force passed the stop force: the robot's collision
  /// detection stopped it (a protective stop) after `steps`.
  bool stopped = false;
  std::string part;  ///< the part (or the held stone's id) that felt the peak, and
  int stone = -1;    ///< the stone it pressed on (-1: none)
};

/// The real scene: every stone of a run lying on the table, then being moved
/// to the stack by the simulated robot. Not thread safe.
class RealityWorld {
 public:
  /// Drops `stones` (the run's stones, in this order: index i is stones[i])
  /// onto the table at the slots of `options`, each lying on its broad face
  /// with a random yaw, and lets them settle. The physics follows the
  /// planner's model `model` (time step, margin, friction) perturbed by
  /// options.mismatch.
  /// @throws cairn::InputError when a stone has no collision model or mass,
  ///   or there are more stones than the table has room for (9 slots).
  RealityWorld(const std::vector<const stones::Stone*>& stones,
               const planning::PlannerParameters& model, const RealityOptions& options);
  ~RealityWorld();
  RealityWorld(const RealityWorld&) = delete;
  RealityWorld& operator=(const RealityWorld&) = delete;

  int stone_count() const;
  /// The engine reality runs in (RealityOptions::engine).
  physics::Engine engine() const;
  /// Every accessor taking a stone index @throws std::out_of_range for a bad one.
  const stones::Stone& stone(int index) const;
  /// The true pose of the stone's mesh-file frame, world, m.
  Eigen::Isometry3d TrueMeshPose(int index) const;
  /// The true centre of mass, world.
  Eigen::Vector3d TrueCenterOfMass(int index) const;
  /// Reality's friction coefficient and mass of the stone (after the mismatch).
  double friction(int index) const;
  double mass(int index) const;
  /// Highest collision point of all stones, m (0 for an empty world).
  double TopHeight() const;
  /// Where stone `index` was dropped (the centre of its table slot), world xy.
  Eigen::Vector2d TableSlot(int index) const;

  /// The frame the planner describes stone `index` in: the pose of the
  /// stone's mesh-file frame in it. Identity, unless the planner knows the
  /// stone only by an estimated shape (a stone never scanned, in the
  /// estimate's own frame); the gripper then carries the true stone rigidly
  /// from where it was seen, so a target T for the planner's frame puts the
  /// mesh-file frame at T · PlannerFrame(index) (Carry, Place, and the
  /// twin's judge use it). Set by whoever made the estimate, from the pose
  /// it measured: planner_pose⁻¹ · TrueMeshPose at that moment.
  void SetPlannerFrame(int index, const Eigen::Isometry3d& mesh_in_planner_frame);
  Eigen::Isometry3d PlannerFrame(int index) const;

  /// Picks stone `index` where it lies, carries it kinematically (immobile,
  /// nothing simulated in the air) to `approach_height` above the target with
  /// the placement error applied, descends step by step with the physics
  /// running so the stack reacts, stops at `release_height` above the
  /// commanded pose or earlier when the contact force exceeds
  /// `impact_force`, releases (mobile, at rest) and lets the world settle
  /// for `settle_time`. Draws the error from `random`.
  /// It is exactly Grasp, Carry, Descend, Release and Simulate(settle_time)
  /// in that order — the phases the sim driver runs one call at a time.
  /// `target_mesh_pose` is in the planner's frame of the stone (PlannerFrame).
  PlacementExecution Place(int index, const Eigen::Isometry3d& target_mesh_pose,
                           const PlacementSettings& settings, const PoseNoise& error,
                           planning::CandidateRandom& random);

  /// The gripper closes on stone `index`: from now on it is immobile, moved by poses.
  void Grasp(int index);
  /// Draws the placement error (`error`) from `random`, computes the transfer's robot
  /// time and puts the held stone `approach_height` above the commanded pose.
  /// The returned record is filled further by Descend.
  PlacementExecution Carry(int index, const Eigen::Isometry3d& target_mesh_pose,
                           const PlacementSettings& settings, const PoseNoise& error,
                           planning::CandidateRandom& random);
  /// The final descent with the physics running, until the release height or
  /// the impact. Returns false when `stop` turned true first (the stone is
  /// then still held where the descent stopped).
  bool Descend(int index, const PlacementSettings& settings, PlacementExecution& placement,
               const std::atomic<bool>* stop = nullptr);
  /// The gripper opens: the stone is mobile again, at rest.
  void Release(int index);
  /// A fault (fault_injection.h): the held stone slips out of the gripper
  /// `fraction` (0–1) of the way across the transfer towards
  /// `target_mesh_pose` (the planner's frame), at the transfer's height, and
  /// falls; the world then settles for settings.settle_time. Returns the
  /// robot time up to the slip, s.
  double Slip(int index, const Eigen::Isometry3d& target_mesh_pose, double fraction,
              const PlacementSettings& settings);
  /// The stone in the gripper, -1 for none.
  int held_stone() const;
  /// s of simulated time one physics step takes.
  double time_step() const;
  /// Physics steps taken since the world was made.
  long long steps_taken() const;
  /// Every body bit for bit (physics::World::SaveState) and, on restore,
  /// which stone the gripper holds: what the sim driver persists between
  /// processes. @throws std::invalid_argument for another body count.
  physics::WorldState SaveState() const;
  void RestoreState(const physics::WorldState& state, int held_stone);

  /// Advances the world by `seconds` of simulated time.
  void Simulate(double seconds);
  /// Stones and supports `index` touches after the last step: run indices,
  /// physics::kGround for the table. Sorted. The robot's parts are not listed.
  std::vector<int> Touching(int index) const;

  /// The robot's own solids (issue 17): kinematic bodies — posed by the
  /// robot, never pushed, pushing every stone they meet — so that an arm
  /// that sweeps the stack moves it here as it would move a real one. They
  /// are not stones: stone indices, TopHeight, Touching and the twin's judge
  /// see only stones (the parts' bodies follow the stones'). SaveState
  /// includes them: a state saved with parts restores only into a world
  /// with as many parts.
  /// Adds `parts` at `poses` (cell frame). @throws std::invalid_argument
  ///   when parts were added before, the two lists differ in length, or a
  ///   part's hull has fewer than 4 points.
  void AddRobotParts(const std::vector<RobotPart>& parts,
                     const std::vector<Eigen::Isometry3d>& poses);
  int robot_part_count() const;
  /// Puts the parts at `poses` at once, nothing simulated: for a motion
  /// known to touch nothing real. @throws std::invalid_argument for a pose
  ///   count other than robot_part_count().
  void PoseRobotParts(const std::vector<Eigen::Isometry3d>& poses);
  /// Where part `part` is (its frame in the cell). @throws std::out_of_range.
  Eigen::Isometry3d RobotPartPose(int part) const;
  /// Moves the parts (and the held stone, where a step gives its pose)
  /// through `steps`, one physics step each, with the physics running, and
  /// stops after the first step whose contact force on the robot (the
  /// parts and the held stone, summed) passes `stop_force` (N): a robot's
  /// collision detection. @throws std::invalid_argument for a step with
  ///   another pose count, or a held pose while no stone is held.
  RobotSweep SweepRobot(const std::vector<RobotStep>& steps, double stop_force);
  /// Total kinetic energy of the stones, J.
  double KineticEnergy() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cairn::execution
