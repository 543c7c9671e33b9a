#pragma once

// Kinematics of the Universal Robots arms Cairn drives (issue 17): the arm
// models (DH parameters and joint limits), forward kinematics to the flange,
// the closed-form inverse kinematics with all up to 8 solutions, and the base
// and tool transforms of an arm mounted in a cell. Eigen only; no I/O.
//
// Frames (docs/robot.md): base = the arm's base frame as the UR controller
// reports poses in it; flange = the tool flange (tool0), UR's TCP with a zero
// TCP offset; TCP = the tool centre point, `ArmMount::flange_to_tcp` from the
// flange; cell = the world frame of the cell file (engine/robot/cell.h).

#include <Eigen/Geometry>
#include <array>
#include <optional>
#include <string>
#include <vector>

namespace cairn::robot {

/// Joint angles q1..q6 (base, shoulder, elbow, wrist 1, wrist 2, wrist 3), rad.
using Joints = std::array<double, 6>;

/// One arm type: its standard Denavit-Hartenberg parameters and joint limits.
/// Link frames follow the standard DH convention T_i = Rz(q_i) Tz(d_i)
/// Tx(a_i) Rx(alpha_i), with a1 = a4 = a5 = a6 = 0, d2 = d3 = 0 and
/// alpha = (pi/2, 0, 0, pi/2, -pi/2, 0): Universal Robots' published table,
/// whose product T_1..T_6 is the controller's actual_TCP_pose with a zero TCP.
struct ArmModel {
  std::string name;                                       ///< "ur10" or "ur5e"
  double d1 = 0, a2 = 0, a3 = 0, d4 = 0, d5 = 0, d6 = 0;  ///< m
  Joints position_min{};                                  ///< rad
  Joints position_max{};                                  ///< rad
  Joints velocity_limit{};                                ///< rad/s, each joint
  Joints acceleration_limit{};  ///< rad/s^2, each joint (Cairn's choice, see .cc)
};

/// The UR10 (CB3) model: UR's DH table, joint speeds 120,120,180,180,180,180
/// deg/s (UR10 technical specification), positions +-2 pi.
ArmModel Ur10();
/// The UR5e model: UR's DH table, joint speeds 180 deg/s (UR5e technical
/// specification), positions +-2 pi.
ArmModel Ur5e();
/// "ur10" or "ur5e". Throws InputError "unknown robot model 'x' (ur10 or ur5e)".
ArmModel ArmModelByName(const std::string& name);

/// Base -> flange for joints `q` (any real values; no limit check).
Eigen::Isometry3d ForwardKinematics(const ArmModel& model, const Joints& q);

/// Position error (m) and rotation angle error (rad) between two poses.
/// The angle is computed from the chordal distance, exact to ~1e-16 rad
/// near zero (an acos of the trace would lose ~1e-8 there).
struct PoseError {
  double position = 0;
  double angle = 0;
};
PoseError PoseDifference(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b);

/// The inverse kinematics of one flange pose.
struct IkResult {
  /// Every distinct solution (at most 8) whose forward kinematics matches the
  /// pose within the tolerance, each joint inside the model's limits. Never NaN.
  std::vector<Joints> solutions;
  /// Empty when `solutions` is not; else why none: "unreachable: ...",
  /// "singular: ...", or "no solution within joint limits: ...".
  std::string reason;
  /// True when the pose is at the wrist singularity (sin q5 ~ 0): q4 and q6
  /// then turn a single axis and only q4 + q6 (q5 = 0) or q4 - q6 (q5 = pi)
  /// is determined; the solutions take q6 = `q6_when_wrist_singular`.
  bool wrist_singular = false;
};

/// Closed-form inverse kinematics (Hawkins 2013, "Analytic inverse kinematics
/// for the Universal Robots UR-5/UR-10 arms"): q1 from the wrist centre
/// (2 branches), q5 (2 branches), q6, then a planar 2-link arm for q2, q3
/// (2 branches) and q4. Each candidate is kept only if its forward kinematics
/// matches `flange_pose` within `tolerance` (m for position, rad for angle).
/// Joints are wrapped into (-pi, pi], then moved by +-2 pi if needed to lie in
/// the limits; a candidate with no representation inside the limits is dropped.
/// Precondition: tolerance > 0. Throws nothing.
IkResult InverseKinematics(const ArmModel& model, const Eigen::Isometry3d& flange_pose,
                           double tolerance = 1e-9, double q6_when_wrist_singular = 0.0);

/// The solution nearest `current`: smallest sum over joints of the squared
/// wrapped difference (each difference taken modulo 2 pi into (-pi, pi]),
/// every joint weighted 1: the six UR joints' speed limits differ by at most
/// a factor 1.5, so radians stand for motion time well enough to choose a
/// branch. nullopt when there is no solution.
std::optional<Joints> NearestSolution(const IkResult& result, const Joints& current);

/// How an arm sits in the cell: its base in the cell frame, and the tool.
struct ArmMount {
  Eigen::Isometry3d base_in_cell = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d flange_to_tcp = Eigen::Isometry3d::Identity();
};

/// Cell -> TCP for joints `q`.
Eigen::Isometry3d TcpPose(const ArmModel& model, const ArmMount& mount, const Joints& q);

/// The joint solutions placing the TCP at `tcp_pose_in_cell`, nearest `current`
/// first. Each joint of each solution is moved by a multiple of 2 pi to the
/// representation inside the limits closest to `current` (so a +-2 pi arm does
/// not spin a joint a full turn). Wrist singular: q6 = current q6.
IkResult JointsForTcp(const ArmModel& model, const ArmMount& mount,
                      const Eigen::Isometry3d& tcp_pose_in_cell, const Joints& current,
                      double tolerance = 1e-9);

/// UR's pose vector p[x, y, z, rx, ry, rz]: metres and a rotation vector
/// (axis times angle, rad), as URScript, RTDE and the dashboard write poses.
using UrPose = std::array<double, 6>;
Eigen::Isometry3d PoseFromUr(const UrPose& p);
/// The rotation vector of the smallest angle (in [0, pi]).
UrPose UrFromPose(const Eigen::Isometry3d& pose);

}  // namespace cairn::robot
