#pragma once

// Collision-free motion of the arm (issue 17): joint-space paths planned by
// OMPL's RRT-Connect and simplified by OMPL's PathSimplifier, Cartesian
// straight lines of the TCP (approach and retreat above a pick or a place),
// dense validation of both, and their time parameterisation within the
// arm's joint speed and acceleration limits. OMPL stays in motion.cc.
//
// Every path returned here has been validated again, densely, after
// planning: every joint-space sample at most `validation_step` rad from the
// next in every joint, each checked against the scene (with the clearance)
// and for self-collision. A trajectory moves exactly along the validated
// path: between joint waypoints on the straight joint-space line (every
// joint starts and stops together), along a Cartesian line through inverse
// kinematics of the line itself.

#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "engine/robot/arm_geometry.h"
#include "engine/robot/collision.h"
#include "engine/robot/ur_kinematics.h"

namespace cairn::robot {

/// The arm with what it carries.
struct ArmSetup {
  ArmModel model;
  ArmMount mount;
  ToolGeometry tool;
  /// When set, the TCP (cell frame) stays inside this box at every state of
  /// a path, planned or validated: the cell's workspace box, a safety
  /// envelope the arm's transit must not leave either.
  std::optional<Eigen::AlignedBox3d> tcp_box = std::nullopt;
};

/// Collision settings shared by planning and validation.
struct ClearanceOptions {
  /// Least distance (m) from any arm, tool or stone solid to the scene. 1 cm
  /// covers the arm's repeatability (0.1 mm), the cell's calibration (a few
  /// mm) and a stone's measured pose (~5 mm) with some room.
  double clearance = 0.01;
  /// Least distance (m) between non-adjacent parts of the arm; the arm's
  /// geometry is known exactly, so less margin than to the measured scene.
  double self_clearance = 0.005;
};

/// The result of validating a joint path densely.
struct PathValidation {
  bool valid = false;
  /// Empty when valid; else e.g. "sample 12 of 300 (segment 2): forearm hits box".
  std::string reason;
  int samples_checked = 0;
  /// The least distance to the scene over the samples (m; +inf for an empty
  /// scene), with the pair that has it.
  CollisionHit nearest;
  /// The least distance between the arm's non-adjacent parts (m).
  double min_self_distance = 0.0;
  /// When invalid: the first sample that failed, an index into
  /// DenseJointSamples(path, max_joint_step) (-1 when valid).
  int failed_sample = -1;
};

/// The samples ValidateJointPath checks on `path`: its first waypoint, then
/// each stretch between waypoints cut into equal pieces of at most
/// `max_joint_step` rad in every joint, each piece's end (the waypoints
/// included). `stretches`, when given, gets each sample's stretch (0 for the
/// first waypoint, s for the samples between waypoints s-1 and s).
/// @throws std::invalid_argument for an empty path or max_joint_step <= 0.
std::vector<Joints> DenseJointSamples(const std::vector<Joints>& path, double max_joint_step,
                                      std::vector<int>* stretches = nullptr);

/// Checks every sample of the piecewise-linear joint path `path`, with at
/// most `max_joint_step` rad between samples in every joint, the waypoints
/// included, against joint limits, the scene and self-collision. A path of
/// one waypoint checks that one.
/// @throws std::invalid_argument for an empty path, a non-finite joint, or
///   max_joint_step <= 0.
PathValidation ValidateJointPath(const ArmSetup& arm, const CollisionScene& scene,
                                 const std::vector<Joints>& path,
                                 const ClearanceOptions& clearance = {},
                                 double max_joint_step = 0.01);

struct JointPathOptions {
  ClearanceOptions clearance;
  /// RRT-Connect gives up after this many state checks: a bound on work,
  /// not on time, so that whether a path is found does not depend on how
  /// busy the machine is (about 2-3 s on one core of the CI machine).
  /// Simplification is bounded by rounds (at most 5 of reduce-vertices,
  /// shortcut, collapse), not by time, for the same reason.
  long long max_state_checks = 200000;
  /// Wall-clock backstop (s) for RRT-Connect, far above what max_state_checks
  /// takes; a plan cut by it is the only non-deterministic outcome.
  double time_limit = 20.0;
  /// The seed of every random choice of the plan (sampling, simplification):
  /// the same inputs and seed give the same path or the same refusal.
  std::uint32_t seed = 1;
  /// Joint-space distance (rad, Euclidean over the six joints) between states
  /// the planner checks along a motion. Coarser than the final check, which
  /// runs after simplification on every `validation_step`.
  double planning_resolution = 0.02;
  /// The dense validation's step: at most this many rad in any joint between
  /// checked samples. 0.01 rad moves a point 1.3 m from the base axis (the
  /// UR10's reach) by 1.3 cm: about the clearance.
  double validation_step = 0.01;
  /// The planner's joint bounds: the span of start and goal widened by this
  /// much each side, inside the model's limits. A UR joint turns +-2 pi, so
  /// the full limits hold every pose twice per joint (2^6 copies of the
  /// workspace) and invite paths that wind a joint a full turn; a window of
  /// at least 2 pi still holds every angle of every joint once.
  double joint_window = 3.14159265358979323846;
  bool simplify = true;
};

struct JointPathResult {
  bool ok = false;
  /// Start to goal, each segment a straight line in joint space; validated.
  std::vector<Joints> waypoints;
  /// Empty when ok; else why: "start in collision: forearm hits box (-0.03 m)",
  /// "goal outside joint limits: q2 = 7 rad beyond [-6.283, 6.283]",
  /// "no path found in 200000 states checked (the straight path: ...)",
  /// "planned path fails dense validation: ...".
  std::string reason;
  double planning_time = 0.0;  ///< s, planning + simplification + validation
  double path_length = 0.0;    ///< rad, sum over segments of the Euclidean joint distance
  int validity_checks = 0;     ///< states checked: straight-line try, planner, simplifier
  int raw_waypoints = 0;       ///< RRT-Connect's path before simplification
  PathValidation validation;   ///< the dense check of `waypoints`
};

/// Plans a collision-free joint path from `start` to `goal`. When the goal
/// as given cannot be reached, the same pose with the base a turn the other
/// way round (goal[0] ± 2π, inside the limits) is tried: the path then ends
/// there — the same pose, other joint values; continue from its last
/// waypoint, not from `goal`.
/// Preconditions: finite joints; options with time_limit > 0, max_state_checks > 0,
/// planning_resolution > 0, validation_step > 0, joint_window >= 0,
/// clearances >= 0.
/// @throws std::invalid_argument when a precondition does not hold; every
///   other failure (limits, collisions, no path) is a result with a reason.
JointPathResult PlanJointPath(const ArmSetup& arm, const CollisionScene& scene, const Joints& start,
                              const Joints& goal, const JointPathOptions& options = {});

struct CartesianOptions {
  ClearanceOptions clearance;
  /// TCP distance (m) between inverse-kinematics samples along the line.
  double step = 0.001;
  /// The most any joint may move between samples (rad): a bigger move means
  /// the line passes a singularity or leaves the branch, and is refused. Equal
  /// to JointPathOptions::validation_step, so the samples are as dense as a
  /// joint path's validation.
  double max_joint_step = 0.01;
};

struct CartesianPathResult {
  bool ok = false;
  /// The joints at every sample, start (the given joints) to end.
  std::vector<Joints> waypoints;
  Eigen::Isometry3d start_pose = Eigen::Isometry3d::Identity();  ///< TCP in cell
  Eigen::Isometry3d goal_pose = Eigen::Isometry3d::Identity();   ///< TCP in cell
  /// Empty when ok; else "no inverse kinematics at 42% of the line: unreachable: ...",
  /// "joint 4 moves 0.31 rad in one 1 mm step at 60% of the line (singularity)",
  /// "collision at 35% of the line: gripper hits stone-03 (0.004 m)".
  std::string reason;
  double length = 0.0;          ///< m, TCP travel
  double max_joint_step = 0.0;  ///< rad, largest joint move between samples
  int samples_checked = 0;
  CollisionHit nearest;  ///< least distance to the scene over the samples
};

/// The TCP on the straight line from its pose at `start` to `goal_pose`
/// (position linear, orientation by slerp), keeping the IK branch of `start`:
/// each sample takes the solution nearest the previous one.
/// Preconditions: finite joints and pose; step > 0, max_joint_step > 0.
/// @throws std::invalid_argument when a precondition does not hold.
CartesianPathResult PlanCartesianLine(const ArmSetup& arm, const CollisionScene& scene,
                                      const Joints& start, const Eigen::Isometry3d& goal_pose,
                                      const CartesianOptions& options = {});

/// Joint motion in time: a sequence of segments, each starting and ending at
/// rest. A joint segment moves all joints along the straight joint line with
/// one trapezoidal profile (every joint starts and stops together; the joint
/// with the longest time at its limits sets the pace). A Cartesian segment
/// moves the TCP along its line with one trapezoidal profile of the line
/// parameter, q(t) by inverse kinematics of the line (so the TCP stays on it).
class Trajectory {
 public:
  /// Appends joint segments through `path` (its first waypoint must equal the
  /// trajectory's end, if any) within `speed_fraction` of the model's
  /// velocity and acceleration limits.
  /// @throws std::invalid_argument for an empty path, speed_fraction outside
  ///   (0, 1], or a first waypoint away from the current end (> 1e-9 rad).
  void AppendJointPath(const ArmModel& model, const std::vector<Joints>& path,
                       double speed_fraction = 0.5);
  /// Appends a Cartesian line (a result with ok). Its speed is set from the
  /// largest joint rates and accelerations per unit of line found in the
  /// samples, with a 25 % margin for what lies between them.
  /// @throws std::invalid_argument as AppendJointPath, or for a result not ok.
  void AppendCartesian(const ArmSetup& arm, const CartesianPathResult& line,
                       double speed_fraction = 0.5);

  double duration() const;  ///< s
  /// The joints at time t (clamped into [0, duration]).
  /// Precondition: not empty (a segment was appended). @throws std::logic_error if empty.
  Joints Sample(double t) const;
  /// Every waypoint of every segment and its time (s), in order (a Cartesian
  /// segment lists its samples' times).
  const std::vector<Joints>& waypoints() const { return waypoints_; }
  const std::vector<double>& times() const { return times_; }
  bool empty() const { return segments_.empty(); }

 private:
  struct Segment {
    bool cartesian = false;
    double start_time = 0.0, duration = 0.0;
    // The profile of s in [0, 1]: peak rate (1/s) and acceleration (1/s^2).
    double rate = 0.0, acceleration = 0.0;
    Joints from{}, to{};          // joint segment
    std::vector<Joints> samples;  // Cartesian: IK samples, equal steps in s
    ArmModel model;               // Cartesian: IK of the line
    ArmMount mount;
    Eigen::Isometry3d start_pose = Eigen::Isometry3d::Identity();
    Eigen::Isometry3d goal_pose = Eigen::Isometry3d::Identity();
    double S(double local_t) const;  // s at local time
    double TimeOf(double s) const;   // its inverse
    Joints At(double s) const;
  };
  void Push(Segment segment, const std::vector<Joints>& points);
  std::vector<Segment> segments_;
  std::vector<Joints> waypoints_;
  std::vector<double> times_;
};

}  // namespace cairn::robot
