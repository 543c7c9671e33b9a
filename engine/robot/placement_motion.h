#pragma once

// The arm's part of one placement (issue 17), planned in the scene the
// executor measured: the grasp (grasp.h), IK branches whose links clear the
// cell at each end, and the motions of a pick and place as segments — joint
// paths (motion.h), straight TCP lines, the gripper — that a driver runs:
// the UR driver as URScript (engine/robot/ur/ur_driver.h). No I/O.
//
// One placement: Prepare (or PrepareHeld for a stone already in the
// gripper), then Pick, Carry, Place, Release, each planned from the joints
// the arm has when it is called.

#include <Eigen/Geometry>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "engine/robot/cell.h"
#include "engine/robot/grasp.h"
#include "engine/robot/motion.h"

namespace cairn::robot {

struct PlacementMotionOptions {
  /// Grasp checks; approach_distance is how far the straight approach and
  /// retreat run along the grasp's approach.
  ReachOptions reach;
  JointPathOptions motion;
  /// The open gripper stands this far (m) beyond the stone's width while it
  /// approaches and retreats: 1 cm a side, twice the detector's pose error.
  double opening_margin = 0.02;
  /// The gripper opens this far (m) above the target along +z (the
  /// planner's kRobotReleaseHeight).
  double release_height = 0.002;
  /// The first this many m of the lift after the grasp are checked for the
  /// arm and the gripper, not the stone: it leaves its support there by
  /// design, as it comes down onto the stack at the end of the descent. 2 cm
  /// is half the gap between two tray slots.
  double unstick_lift = 0.02;
  /// The transfer starts with a straight lift of this many m (cell +z): the
  /// stone leaves the tray upwards, clear of its neighbours, and the joint
  /// path is searched from free space (a joint-space straight line from
  /// just above the tray dips the stone towards the table).
  double transfer_lift = 0.10;
};

/// One segment of a motion.
struct MotionSegment {
  enum class Kind { kJointPath, kLine, kCloseGripper, kOpenGripper };
  Kind kind = Kind::kJointPath;
  /// kJointPath: the waypoints, start first; kLine: the IK samples along it.
  std::vector<Joints> joints;
  Eigen::Isometry3d tcp_goal = Eigen::Isometry3d::Identity();  ///< kLine: TCP end, cell frame
  double length = 0.0;                                         ///< kLine: m of TCP travel
  /// What the segment was planned against, so that it can be checked again
  /// in another scene (the sim cell's truth: PlacementMotion::CheckMotion):
  /// the gripper's opening (m), whether the prepared stone rides in it, the
  /// stones left out of the scene by design (the one the fingers close round
  /// or that is carried: the cell's indices).
  double opening = 0.0;
  bool carrying = false;
  std::vector<int> ignored;
};

/// UR's safety presets limit the tool to 1.5 m/s (the least restricted CB3
/// preset); Cairn scales from 1 m/s so that even full speed stays below it.
inline constexpr double kToolSpeedLimit = 1.0;  // m/s
/// Cairn's choice: 1 m/s reached in 0.4 s, gentler than UR's movel default
/// of 1.2 m/s² at full speed only because it scales with the speed fraction.
inline constexpr double kToolAccelerationLimit = 2.5;  // m/s²
/// The time (s) of a straight TCP line of `length` m at `speed` (a fraction
/// of the tool limits above): a trapezoid that reaches its cruise speed.
double LineSeconds(double length, double speed);

/// The motion of one driver call.
struct ArmMotion {
  std::vector<MotionSegment> segments;
  std::string reason;  ///< empty when planned; else why not, for the operator
  bool ok() const { return reason.empty(); }
  /// Every joint target the motion moves to, in order (joint waypoints after
  /// the start, each line's end): what a driver checks before sending.
  std::vector<Joints> Targets() const;
  /// The motion's duration (s) at `speed` (a fraction of the arm's joint and
  /// the tool's limits), each gripper segment taking `gripper_time`.
  double Seconds(const ArmModel& model, double speed, double gripper_time) const;
  /// The TCP's path through the cell (for drawing): every line's IK samples,
  /// and each joint-space segment sampled with at most `max_joint_step` rad
  /// between samples in every joint (its TCP path is curved).
  std::vector<Eigen::Vector3d> TcpPath(const ArmModel& model, const ArmMount& mount,
                                       double max_joint_step = 0.05) const;
};

/// "segment 2 of 4 (line)": how refusals name segment `k` of `motion`.
/// @throws std::out_of_range for a bad k.
std::string SegmentLabel(const ArmMotion& motion, int k);

class PlacementMotion {
 public:
  /// `stones` are the cell's (by the executor's index). Throws nothing.
  PlacementMotion(Cell cell, std::vector<const stones::Stone*> stones,
                  PlacementMotionOptions options = {});

  const Cell& cell() const { return cell_; }
  const PlacementMotionOptions& options() const { return options_; }

  /// Chooses the grasp of `stone` for moving it from its measured pose to
  /// `target`: the best-scored candidate that works at both ends (grasp.h)
  /// and has IK branches whose links clear the cell above the stone, at the
  /// grasp, above the target and at the release, each the branch nearest
  /// `options().reach.home` that clears (wherever the arm stands: the same
  /// measured cell gives the same placement). Empty when found; else the
  /// reason ("no grasp of stone_004: ...", "no grasp of stone_004 leaves
  /// the arm clear: above the target: forearm hits stone_002 (...)").
  std::string Prepare(int stone, const Eigen::Isometry3d& target,
                      const std::vector<Eigen::Isometry3d>& measured,
                      const std::vector<bool>& on_stack);
  /// A driver's answer to RobotDriver::CanPlace: "" when `stone` is the one
  /// already in the gripper (`held`, the cell's; it keeps the grasp it was
  /// picked with, which PrepareHeld plans), else Prepare's answer.
  std::string CanPlace(int stone, const Eigen::Isometry3d& target,
                       const std::vector<Eigen::Isometry3d>& measured,
                       const std::vector<bool>& on_stack, int held);
  /// The same for a stone already in the gripper with `grasp` (a placement
  /// interrupted after its pick): only the tower end is planned.
  std::string PrepareHeld(int stone, const GraspCandidate& grasp, const Eigen::Isometry3d& target,
                          const std::vector<Eigen::Isometry3d>& measured, const Joints& current);

  /// A joint path to above the stone, the line down, close, the line up.
  ArmMotion Pick(const Joints& current, const Eigen::Isometry3d& measured_pose) const;
  /// A straight lift, then a joint path, carrying the stone, to above the target.
  ArmMotion Carry(const Joints& current) const;
  /// The line down to the release pose.
  ArmMotion Place(const Joints& current) const;
  /// Open, and the line back out along the approach. The gripper opens to
  /// the least of width + opening_margin, + 2 × margin, …, the stroke at
  /// which its fingers clear the placed stone where it was planned (an
  /// irregular stone is wider under the fingers than at its contacts).
  ArmMotion Release(const Joints& current) const;
  /// A joint path to `home` (carrying the stone when one is held).
  ArmMotion Home(const Joints& current, const Joints& home, bool carrying) const;
  /// A joint path, the gripper open and empty, from `current` to `goal`
  /// among the stones at `believed` (every stone's mesh pose, the cell's
  /// index; none left out): the wrist camera's way to a view.
  ArmMotion MoveTo(const Joints& current, const Joints& goal,
                   const std::vector<Eigen::Isometry3d>& believed) const;
  /// After the release: no stone in the gripper any more; it stands at the
  /// target, where the next Home keeps clear of it.
  void Released() {
    grasp_.reset();
    released_ = true;
  }

  /// Checks a motion this object planned again, densely, in the scene of
  /// `poses` (every stone's mesh pose in the cell, by the cell's index — the
  /// sim cell's truth rather than what was measured): each segment with the
  /// opening and carried stone it was planned with, against the table and
  /// every stone but those it ignores by design, within `clearance` (m; 0:
  /// contact). `motion.reason` must be empty. The result's reason names the
  /// segment ("segment 2 of 4 (line): ..."); `nearest` is the least distance
  /// over all segments.
  PathValidation CheckMotion(const ArmMotion& motion, const std::vector<Eigen::Isometry3d>& poses,
                             double clearance = 0.0) const;
  /// CheckMotion for one segment with joints (precondition: not a gripper
  /// segment); its reason names the sample, not the segment.
  PathValidation CheckSegment(const MotionSegment& segment,
                              const std::vector<Eigen::Isometry3d>& poses,
                              double clearance = 0.0) const;

  /// The grasp of the prepared placement (stone frame -> TCP).
  const std::optional<GraspCandidate>& grasp() const { return grasp_; }
  int stone() const { return stone_; }
  /// The arm with the gripper open to `opening` and, when `carrying`, the
  /// prepared stone in it.
  ArmSetup Arm(double opening, bool carrying) const;

 private:
  CollisionScene SceneWithout(int skip, bool include_target) const;
  // `segment`, planned with this opening and load in a scene with the
  // prepared stone at its target or without it.
  MotionSegment Annotated(MotionSegment segment, double opening, bool carrying,
                          bool target_in_scene) const;
  std::string ChooseBranches(const Eigen::Isometry3d& pose);
  // A joint path from `current` to `goal`, as motion segments planned with
  // `opening`; when the sampler finds none, the TCP first rises straight up
  // by transfer_lift and the path starts there (next to a stone the gripper
  // just let go of, the way out can be too narrow for the sampler). Empty
  // with `why` set when neither works.
  // PlanTransit to `preferred` (the branch Prepare chose for `pose`), else a
  // joint path to another IK branch of `pose` (nearest `current` first)
  // whose arm clears `scene`: what follows (a straight line from `pose`)
  // keeps whichever branch the transit ends in.
  std::vector<MotionSegment> TransitToPose(const ArmSetup& arm, const CollisionScene& scene,
                                           const Joints& current, const Joints& preferred,
                                           const Eigen::Isometry3d& pose, double opening,
                                           bool carrying, std::string* why) const;
  std::vector<MotionSegment> PlanTransit(const ArmSetup& arm, const CollisionScene& scene,
                                         const Joints& current, const Joints& goal, double opening,
                                         bool carrying, bool target_in_scene,
                                         std::string* why) const;
  double Opening() const;
  Eigen::Isometry3d ReleaseTcp() const;

  Cell cell_;
  std::vector<const stones::Stone*> stones_;
  PlacementMotionOptions options_;
  std::map<int, GraspSet> grasp_sets_;  // computed on first use, per stone
  int stone_ = -1;
  Eigen::Isometry3d target_ = Eigen::Isometry3d::Identity();
  std::vector<Eigen::Isometry3d> measured_;
  std::optional<GraspCandidate> grasp_;
  bool released_ = false;  // the prepared stone stands at the target
  GraspReach reach_;       // the joints chosen for the four poses
};

}  // namespace cairn::robot
