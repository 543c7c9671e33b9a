#pragma once

// Grasps of a stone (issue 17): candidates computed once from the stone's
// mesh for the cell's gripper (pose independent, cached with the library by
// engine/robot/grasp_cache.h), and the check that keeps a candidate only if
// the arm reaches it by IK and the gripper collides with nothing, both where
// the stone lies on the table and where the planner puts it on the tower.
//
// Frames: a candidate is the TCP in the stone's mesh-file frame
// (`stone_to_tcp`); at a stone pose P (mesh frame in the cell) the TCP is
// P · stone_to_tcp. The TCP frame is the gripper's (engine/robot/cell.h,
// Gripper): x the closing direction, z along the fingers (the approach), the
// origin between the fingers at the fingertips.

#include <Eigen/Geometry>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "engine/robot/cell.h"
#include "engine/robot/collision.h"
#include "engine/robot/ur_kinematics.h"
#include "engine/stones/stone.h"

namespace cairn::robot {

/// How good a grasp is, each term on its own (Open3D style: the numbers, not
/// only a verdict).
struct GraspQuality {
  /// rad: the friction angle atan(mu) minus the largest angle between a
  /// contact's surface normal and its closing line (>= 0 for every kept grasp).
  double friction_margin = 0;
  /// m: distance of the centre of mass from the grasp axis (the line through
  /// the contacts; three-finger: through A and the midpoint of B and C).
  double com_offset = 0;
  /// N·m: m g com_offset, the worst torque gravity puts on the grasp.
  double gravity_torque = 0;
  /// The grip's capacity over what gravity asks, the smaller of force
  /// (2 mu F / m g) and torque (friction couple / gravity_torque); >= 1 kept.
  double hold_margin = 0;
  /// 0..1: the fraction of the fingers' inner-face samples within
  /// GraspOptions::patch_band of the finger at contact (how much pad bears).
  double contact_patch = 0;
  /// m: the stroke minus the grasp's width.
  double width_margin = 0;
  /// friction_margin / atan(mu) + min(hold_margin, 4) / 4 + 0.5 contact_patch
  /// + 0.5 width_margin / stroke: higher is better.
  double score = 0;
};

/// One grasp of a stone, in the stone's mesh-file frame.
struct GraspCandidate {
  Eigen::Isometry3d stone_to_tcp = Eigen::Isometry3d::Identity();
  /// m: the opening at contact (between A, or finger 1, and the outermost
  /// finger of the other side).
  double width = 0;
  /// Contact points, mesh frame, one per finger in FingerLayout order.
  std::vector<Eigen::Vector3d> contacts;
  GraspQuality quality;

  bool operator==(const GraspCandidate& other) const;
};

/// How candidates are generated. Nothing is random: directions come from a
/// Fibonacci lattice on the sphere, so no seed is needed.
struct GraspOptions {
  /// Closing directions (Fibonacci sphere; a hemisphere for a parallel
  /// gripper, whose grasp along -x is the same as along +x turned 180°).
  int closing_directions = 160;
  /// Approach directions about each closing direction, evenly spaced.
  int approach_angles = 12;
  /// m: the TCP's offsets from the centre of mass across the closing direction (TCP y).
  std::vector<double> lateral_offsets = {-0.01, 0.0, 0.01};
  /// m: how far beyond the centre of mass the fingertips reach along the
  /// approach. A stone lying flat has its centre of mass 1.5-5 cm above
  /// the table: tips from 2 cm above it to 2 cm below fit thin and thick ones.
  std::vector<double> tip_depths = {-0.02, -0.01, 0.0, 0.01, 0.02};
  /// m: pixel of the depth maps the fingers are sampled on. 2.5 mm is under
  /// a scan's accuracy and a tenth of a finger's width.
  double sample_spacing = 0.0025;
  /// m: a finger sample within this of the contact bears on the pad.
  double patch_band = 0.002;
  /// m: the palm stays this far from the stone.
  double palm_clearance = 0.005;
  /// Kept candidates: the best `keep_per_bin` per approach direction and
  /// fingertip depth, the approaches binned to `approach_bins` directions
  /// (Fibonacci), so that a stone in any resting pose, thick or thin, keeps
  /// some grasp from above whose fingertips clear the table.
  int approach_bins = 60;
  int keep_per_bin = 2;
};

/// The candidates of one stone.
struct GraspSet {
  std::vector<GraspCandidate> candidates;  ///< best score first
  /// Empty when there are candidates; else why none, e.g. "no antipodal pair
  /// within the 0.085 m stroke", "no antipodal pair inside the friction cone
  /// (mu 0.5, 26.6°)", "stone 9.1 kg is heavier than the payload 7.7 kg".
  std::string reason;
  int evaluated = 0;  ///< grasp frames tried
  double seconds = 0;
};

/// Candidates for `stone` (its full mesh, mesh frame; its centre of mass and
/// mass) held by `gripper`. A candidate is kept when every finger touches the
/// stone (the outermost surface point over its inner face; the fingers close
/// from outside), the width fits the stroke, each contact normal lies inside
/// the friction cone (parallel: about the line between the contacts;
/// three-finger: about the closing direction), the palm clears the stone,
/// the centre of mass lies between the fingers, and the grip holds the stone
/// against gravity (hold_margin >= 1).
/// Precondition: the stone has a mesh and a positive mass.
/// @throws std::invalid_argument "stone 'x': no mesh or no mass" otherwise.
GraspSet ComputeGraspCandidates(const stones::Stone& stone, const Gripper& gripper,
                                const GraspOptions& options = {});

/// A stone at a pose in the cell, as an obstacle.
struct PlacedStone {
  const stones::Stone* stone = nullptr;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  ///< mesh frame in the cell
};

/// The cell's table (a box named "table") and `stones` as their convex
/// collision hulls (named by stone id, one solid per collision part).
/// @throws std::invalid_argument as CollisionScene::Add.
CollisionScene CellScene(const Cell& cell, const std::vector<PlacedStone>& stones);

/// One end of the transfer: where the stone is, and what is around it.
struct GraspSite {
  std::string name;  ///< "tray" or "tower": reasons say "at the tray pose"
  Eigen::Isometry3d stone_pose = Eigen::Isometry3d::Identity();  ///< mesh frame in the cell
  const CollisionScene* scene = nullptr;  ///< the obstacles, without the stone itself
};

/// How a candidate is checked at the two sites.
struct ReachOptions {
  /// m: the approach (and retreat) pose lies this far back along the
  /// approach. At most finger_depth, so the fingers at the approach and at
  /// the grasp together cover the straight descent between them.
  double approach_distance = 0.08;
  /// deg: the approach at most this far from straight down (the gripper
  /// comes from above; steeper grasps would drag the palm over the stones).
  double max_tilt_deg = 35;
  /// m: the gripper comes no closer than this to an obstacle. 2 mm: the
  /// detector's pose error on scanned stones is ~1 mm.
  double clearance = 0.002;
  /// m: the fingertips stay this far above the stone's lowest point, so a
  /// stone set down a little low does not drive them into its support.
  double support_clearance = 0.003;
  /// m: before closing (and after releasing) each finger stands this far
  /// outside its contact (capped by the stroke).
  double opening_clearance = 0.01;
  /// IK branches are taken nearest these joints (UR's home, tool down).
  Joints home = {0.0, -M_PI / 2, M_PI / 2, -M_PI / 2, -M_PI / 2, 0.0};
};

/// The verdict on one candidate at both sites.
struct GraspReach {
  /// Empty when the candidate works; else the first check it fails, e.g.
  /// "approach 52° from vertical at the tray pose (at most 35°)",
  /// "unreachable at the tower pose: unreachable: ...",
  /// "gripper hits table at the tray pose (finger A)",
  /// "fingertips 4.0 mm below the stone's bottom at the tower pose".
  std::string reason;
  int stage = 0;  ///< how many checks it passed (a reason's depth)
  /// Joints at the tray grasp and approach, the tower place and approach
  /// poses (nearest ReachOptions::home); valid when `reason` is empty.
  Joints tray{}, tray_approach{}, tower{}, tower_approach{};
  bool ok() const { return reason.empty(); }
};

/// Checks `candidate` at `tray` and `tower`: the approach within the tilt;
/// TCP = stone_pose · stone_to_tcp and the approach pose reachable by IK
/// and inside the workspace box; the fingertips above the stone's bottom;
/// the gripper clear of every obstacle open (before closing, after
/// releasing) and closed (carrying), at the grasp and at the approach pose.
/// The arm's links are not checked (the motion planner's task).
/// Precondition: both sites have a scene. @throws std::invalid_argument.
GraspReach CheckGrasp(const Cell& cell, const stones::Stone& stone, const GraspCandidate& candidate,
                      const GraspSite& tray, const GraspSite& tower,
                      const ReachOptions& options = {});

/// Can the gripper take a stone from above as it lies, before any IK or
/// scene: "" when some candidate's approach is within the tilt limit less
/// `settle_allowance_deg` (a stone settling in the tray rocks a few
/// degrees), at the stone's mesh-frame rotation `lying` (its yaw does not
/// matter); else the reason, e.g. "its best approach is 94° from vertical
/// as it lies (at most 30°)", or the set's own reason.
std::string PickableAsItLies(const GraspSet& grasps, const Eigen::Matrix3d& lying,
                             const ReachOptions& options = {}, double settle_allowance_deg = 5);

/// The answer to "is this pose graspable and reachable?".
struct GraspAnswer {
  std::optional<GraspCandidate> grasp;  ///< the best candidate that works
  int index = -1;                       ///< its index in the GraspSet
  GraspReach reach;                     ///< its joints; or the reason of the closest miss
  /// Empty when `grasp` is set; else the set's own reason, or the reason of
  /// the candidate that passed the most checks (the best-scored among equals).
  std::string reason;
  int checked = 0;                      ///< candidates checked
  std::map<std::string, int> refusals;  ///< count per check failed (reason up to " at the")
};

/// The best candidate of `grasps` (in score order) that works at both sites.
GraspAnswer BestReachableGrasp(const Cell& cell, const stones::Stone& stone, const GraspSet& grasps,
                               const GraspSite& tray, const GraspSite& tower,
                               const ReachOptions& options = {});

/// The planner's query: can the robot pick `stone` where it lies on the table
/// (`table_pose`, among `table_stones`) and set it down at `tower_pose` on
/// `stack_below`? Builds both scenes (CellScene) and answers with the best
/// grasp or the reason. `table_stones` and `stack_below` must not contain
/// `stone` itself.
GraspAnswer GraspableAndReachable(const Cell& cell, const stones::Stone& stone,
                                  const GraspSet& grasps, const Eigen::Isometry3d& table_pose,
                                  const std::vector<PlacedStone>& table_stones,
                                  const Eigen::Isometry3d& tower_pose,
                                  const std::vector<PlacedStone>& stack_below,
                                  const ReachOptions& options = {});

}  // namespace cairn::robot
