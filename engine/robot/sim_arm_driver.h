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
// What the check does not do: the arm's links are not bodies in the physics
// world, so a hit is reported, not simulated (the stone is not pushed), and
// the stone rides in the gripper at its grasp while the cell carries it with
// the planner's placement error (reality_world.h) — the two differ by the
// error, a few millimetres.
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
  /// stones by the cell's index. A state file that exists is loaded at
  /// Connect. Throws nothing.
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

 private:
  // Checks `motion` against the truth and, when clear, moves the arm to its
  // end. A refusal (not planned) or a hit returns before anything moves.
  DriverResult RunMotion(const std::string& name, const ArmMotion& motion);
  void Persist() const;
  std::string Load();

  SimArmOptions options_;
  execution::SimDriver& cell_;
  std::vector<const stones::Stone*> stones_;
  PlacementMotion motion_;
  Joints joints_ = HomeJoints();
  SimArmPlacement placement_record_;
  std::optional<GraspCandidate> held_grasp_;  // the stone in the gripper's grasp
  int held_stone_ = -1;
  int truth_hits_ = 0;
  ArmMotion last_motion_;
  std::atomic<bool> stopped_{false};
};

}  // namespace cairn::robot
