#pragma once

// The sim robot with the cell's arm in it (`cairn simulate --cell`,
// `cairn execute --robot sim --cell`, issue 17): every driver call plans the
// arm's motion as the UR driver does (PlacementMotion, in the scene the
// executor measured), then checks it densely against the sim cell's *truth*
// — every stone where it really lies — before the cell moves the stone. The
// planner and the motion planner never see the truth (measurement.h); this
// check is where an arm that would sweep the stack, clip a stone on the tray
// or set its fingers on the stone below is caught, as a real arm would be by
// its protective stop: the call ends as kFault naming the part and the stone,
// and nothing moves.
//
// The arm is in the physics too: its links and gripper are kinematic bodies
// of the sim cell's reality (RealityWorld::AddRobotParts), posed after every
// motion. A motion clear of the truth needs no physics; one the check finds
// touching is swept through the reality from the sample before the contact,
// one physics step at a time at the arm's speed, so the arm pushes what it
// meets as a real one would, until the contact force passes the arm's
// protective-stop force: the call then ends as kFault naming the part, the
// stone and the force, with the arm where it stopped and the stone where it
// was pushed. A push too light to trip it goes on, as it would on a real
// arm (the executor's measurement then finds the stone moved).
//
// What it does not do: the stone rides in the gripper at its grasp while
// the cell carries it with the planner's placement error (reality_world.h),
// so the two differ by the error, a few millimetres; the links are
// capsule hulls (collision.h's HullPoints), not UR's meshes.
//
// Persistence: with a state file the arm's joints and the grasp of the stone
// in the gripper are written atomically after each motion, beside the sim
// cell's own file, so `cairn execute --resume` continues with the arm where
// it stopped. The arm's file is written after the cell's: a process killed
// between the two leaves the arm one motion behind, and the next motion is
// planned (and checked) from there.

#include <atomic>
#include <filesystem>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "engine/execution/measurement.h"
#include "engine/execution/robot_driver.h"
#include "engine/execution/sim_driver.h"
#include "engine/robot/cell.h"
#include "engine/robot/placement_motion.h"

namespace cairn::robot {

/// Lays the sim cell's stones in `cell`'s tray, where the arm reaches them:
/// two columns along x (the shipped tray, 0.75 m, holds two slots of the
/// largest scanned stones) and three rows along y. RealityWorld refuses
/// stones whose slots do not fit the tray.
void LayStonesInTray(const Cell& cell, execution::RealityOptions& reality);

/// The arm of `cell` as the sim cell's robot parts: each link's capsule and
/// the gripper's solids as convex hulls, in SimArmDriver::PartPoses' order.
/// A sim cell that persists itself must be made with them
/// (execution::SimDriver's robot_parts) so that its saved state restores.
std::vector<execution::RobotPart> ArmParts(const Cell& cell);

/// The schema tag of the sim arm's state file.
inline constexpr const char* kSimArmSchema = "cairn.sim-arm/1";

struct SimArmOptions {
  Cell cell;
  /// The grasp checks and the motion planner's settings (as the UR driver's).
  PlacementMotionOptions placement;
  /// Fraction of the arm's joint limits and the tool's speed limit the
  /// simulated motions are timed at: a quarter is a cautious production
  /// speed (UR10 base and shoulder 30°/s).
  double speed = 0.25;
  /// s the gripper takes to close or open (a Robotiq 3-finger closes its
  /// full stroke in about 1.1 s).
  double gripper_time = 1.2;
  /// The least distance (m) the arm, gripper and carried stone must keep
  /// from the true cell: 0, contact — the motion planner kept its own
  /// clearance from the measured cell; this is the question "would it hit?".
  double truth_clearance = 0.0;
  /// N: the contact force at which the arm's collision detection stops it (a
  /// protective stop): UR's default safety force limit in normal mode.
  double protective_stop_force = 150.0;
  /// Where the arm persists itself (see above). Empty: not kept.
  std::filesystem::path state_file;
};

/// What the arm did in the current placement (since BeginPlacement).
struct SimArmPlacement {
  double robot_time = 0.0;  ///< s of arm motion, gripper included
  /// The least distance (m) of the arm, gripper and carried stone from the
  /// cell's true stones and table over every motion checked (+inf before
  /// the first), and the pair that had it; a motion the check refused
  /// counts at truth_clearance, with the refusal as its `obstacle`.
  CollisionHit nearest{"", "", std::numeric_limits<double>::infinity()};
};

class SimArmDriver : public execution::RobotDriver {
 public:
  using DriverResult = execution::DriverResult;

  /// `cell` (not owned) is the sim cell the arm works in; `stones` are its
  /// stones by the cell's index. The arm's links and gripper join the cell's
  /// reality as its robot parts, unless the cell was made with them
  /// (ArmParts). A state file that exists is loaded at Connect. Throws
  /// nothing; a cell with other robot parts is refused at Connect.
  SimArmDriver(SimArmOptions options, execution::SimDriver& cell,
               std::vector<const stones::Stone*> stones);

  std::string name() const override { return "sim"; }
  /// Connects the cell and loads the arm's state file when there is one
  /// (refused, naming the file, when it is unreadable or for other stones).
  DriverResult Connect() override;
  DriverResult Home() override;
  execution::RobotState ReadState() const override;
  void BeginPlacement(int step, std::uint64_t error_seed) override;
  DriverResult PrepareScene(int stone, const Eigen::Isometry3d& target,
                            const std::vector<Eigen::Isometry3d>& measured,
                            const std::vector<bool>& on_stack) override;
  /// PlacementMotion::Prepare's answer (a grasp at both ends, the arm clear).
  std::string CanPlace(int stone, const Eigen::Isometry3d& target,
                       const std::vector<Eigen::Isometry3d>& measured,
                       const std::vector<bool>& on_stack) override;
  DriverResult Pick(int stone, const Eigen::Isometry3d& measured_mesh_pose) override;
  DriverResult Carry(const Eigen::Isometry3d& target_mesh_pose) override;
  DriverResult Place(const Eigen::Isometry3d& target_mesh_pose) override;
  DriverResult OpenGripper() override;
  DriverResult CloseGripper() override;
  DriverResult WaitForCompletion(double settle_seconds) override;
  void Stop() override;
  void ClearStop() override;

  /// The joints the arm starts at and homes to: UR's home pose, tool down.
  static Joints HomeJoints() { return ReachOptions{}.home; }
  const Joints& joints() const { return joints_; }
  /// The robot cell the arm stands in.
  const Cell& robot_cell() const { return options_.cell; }
  const SimArmPlacement& current_placement() const { return placement_record_; }
  /// Motions the truth check refused over the driver's life.
  int truth_hits() const { return truth_hits_; }
  /// The last motion planned (run, or refused by the truth check); empty
  /// before the first. For drawing the arm's path.
  const ArmMotion& last_motion() const { return last_motion_; }
  /// The opening (m) of the gripper now: the held stone's grasp width, else
  /// fully open.
  double opening() const;
  /// Each link's and the gripper's pose (cell frame) for joints `q` and the
  /// gripper open to `opening`: the sim cell's robot parts, in their order.
  std::vector<Eigen::Isometry3d> PartPoses(const Joints& q, double opening) const;

  /// The eye-in-hand camera as the sim arm has it: the view ReachCameraView
  /// gives for `wanted` among the believed stones (`priors`, the cell's
  /// index), and a motion there planned in that believed cell and run as
  /// every motion is (checked against the truth, swept through it on a hit).
  /// Refused, with the reason, when the view is out of reach, the way there
  /// is blocked or hits, the arm holds a stone, or it is stopped. The next
  /// motion starts from the view.
  execution::SensorView LookFrom(const Eigen::Isometry3d& wanted,
                                 const std::vector<Eigen::Isometry3d>& priors);

 private:
  // Runs `motion` segment by segment: each is checked against the truth;
  // one clear of it moves the arm to its end; one that touches it is swept
  // through the reality (SweepSegment). A refusal (not planned) returns
  // before anything moves.
  DriverResult RunMotion(const std::string& name, const ArmMotion& motion);
  // Moves the arm along `segment` (`duration` s long) through the reality
  // from the sample before `failed_sample` (PathValidation's) to its end, or
  // to where the force stopped it; joints_ ends there, and `seconds` is the
  // time into the segment it took to get there.
  execution::RobotSweep SweepSegment(const MotionSegment& segment, int failed_sample,
                                     double duration, double& seconds);
  // The truth: where every stone of the sim cell really lies now.
  std::vector<Eigen::Isometry3d> TruthPoses() const;
  // Poses the sim cell's robot parts at joints_ and opening_.
  void PoseArm();
  // After the cell's descent: joints_ to the sample of `descent` (the line
  // down) where the force–torque check stopped the stone.
  void StopDescentWhereTheStoneStopped(const ArmMotion& descent);
  void Persist() const;
  std::string Load();

  SimArmOptions options_;
  execution::SimDriver& cell_;
  std::vector<const stones::Stone*> stones_;
  PlacementMotion motion_;
  Joints joints_ = HomeJoints();
  SimArmPlacement placement_record_;
  double opening_ = 0.0;                      // m, the gripper's opening now
  std::string parts_refusal_;                 // the cell's robot parts are not this arm's
  std::optional<GraspCandidate> held_grasp_;  // the stone in the gripper's grasp
  int held_stone_ = -1;
  int truth_hits_ = 0;
  ArmMotion last_motion_;
  std::atomic<bool> stopped_{false};
};

}  // namespace cairn::robot
