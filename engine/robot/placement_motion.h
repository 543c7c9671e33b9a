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
};

/// One segment of a motion.
struct MotionSegment {
  enum class Kind { kJointPath, kLine, kCloseGripper, kOpenGripper };
  Kind kind = Kind::kJointPath;
  /// kJointPath: the waypoints, start first; kLine: the IK samples along it.
  std::vector<Joints> joints;
  Eigen::Isometry3d tcp_goal = Eigen::Isometry3d::Identity();  ///< kLine: TCP end, cell frame
  double length = 0.0;                                         ///< kLine: m of TCP travel
};

/// The motion of one driver call.
struct ArmMotion {
  std::vector<MotionSegment> segments;
  std::string reason;  ///< empty when planned; else why not, for the operator
  bool ok() const { return reason.empty(); }
  /// Every joint target the motion moves to, in order (joint waypoints after
  /// the start, each line's end): what a driver checks before sending.
  std::vector<Joints> Targets() const;
};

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
  /// grasp, above the target and at the release. Empty when found; else the
  /// reason ("no grasp of stone_004: ...", "no grasp of stone_004 leaves
  /// the arm clear: above the target: forearm hits stone_002 (...)").
  std::string Prepare(int stone, const Eigen::Isometry3d& target,
                      const std::vector<Eigen::Isometry3d>& measured,
                      const std::vector<bool>& on_stack, const Joints& current);
  /// The same for a stone already in the gripper with `grasp` (a placement
  /// interrupted after its pick): only the tower end is planned.
  std::string PrepareHeld(int stone, const GraspCandidate& grasp, const Eigen::Isometry3d& target,
                          const std::vector<Eigen::Isometry3d>& measured, const Joints& current);

  /// A joint path to above the stone, the line down, close, the line up.
  ArmMotion Pick(const Joints& current, const Eigen::Isometry3d& measured_pose) const;
  /// A joint path, carrying the stone, to above the target.
  ArmMotion Carry(const Joints& current) const;
  /// The line down to the release pose.
  ArmMotion Place(const Joints& current) const;
  /// Open, and the line back out along the approach.
  ArmMotion Release(const Joints& current) const;
  /// A joint path to `home` (carrying the stone when one is held).
  ArmMotion Home(const Joints& current, const Joints& home, bool carrying) const;
  /// After the release: no stone in the gripper any more.
  void Released() { grasp_.reset(); }

  /// The grasp of the prepared placement (stone frame -> TCP).
  const std::optional<GraspCandidate>& grasp() const { return grasp_; }
  int stone() const { return stone_; }
  /// The arm with the gripper open to `opening` and, when `carrying`, the
  /// prepared stone in it.
  ArmSetup Arm(double opening, bool carrying) const;

 private:
  CollisionScene SceneWithout(int skip, bool include_target) const;
  std::string ChooseBranches(const Eigen::Isometry3d& pose, const Joints& current);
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
  GraspReach reach_;  // the joints chosen for the four poses
};

}  // namespace cairn::robot
