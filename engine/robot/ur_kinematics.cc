#include "engine/robot/ur_kinematics.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "engine/core/error.h"

namespace cairn::robot {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTwoPi = 2 * kPi;
constexpr double kDegToRad = kPi / 180.0;

// Joint accelerations: Cairn's conservative choice, not a UR figure (UR
// publishes no per-joint acceleration limit; URScript's movej defaults to
// 1.4 rad/s^2). 1.2 x the joint's speed limit per second reaches full speed
// in 0.83 s, gentle for an arm carrying a stone.
constexpr double kAccelerationPerVelocity = 1.2;  // 1/s

// Below this |sin q5| the wrist axes 4 and 6 are taken as aligned: q6 from
// the rotation would be noise. Since q4 is solved after q6, any q6 error at
// larger |sin q5| is absorbed and the pose still matches to ~1e-15.
constexpr double kWristSingularSin = 1e-12;

// Two solutions closer than this in every joint (modulo 2 pi) are one.
constexpr double kSameSolution = 1e-9;

Joints Limits(double value) {
  Joints limits;
  limits.fill(value);
  return limits;
}

ArmModel WithLimits(ArmModel model, const Joints& velocity_deg) {
  model.position_min = Limits(-kTwoPi);  // UR: +-360 deg each joint (+-2 pi)
  model.position_max = Limits(kTwoPi);
  // but the elbow: +-180 deg. Past it the forearm would pass through the
  // upper arm, so an elbow angle beyond pi is the same pose as one a turn
  // back that no motion reaches (UR's ur_description limits it alike). With
  // +-360 deg, IK's branch nearest a folded elbow (2.5 rad) was the one at
  // 4.8 rad, and no path led there.
  model.position_min[2] = -kPi;
  model.position_max[2] = kPi;
  for (int i = 0; i < 6; ++i) {
    model.velocity_limit[i] = velocity_deg[i] * kDegToRad;
    model.acceleration_limit[i] = kAccelerationPerVelocity * model.velocity_limit[i];
  }
  return model;
}

// One standard DH link transform Rz(theta) Tz(d) Tx(a) Rx(alpha).
Eigen::Isometry3d DhLink(double theta, double d, double a, double alpha) {
  Eigen::Isometry3d link = Eigen::Isometry3d::Identity();
  link.rotate(Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitZ()));
  link.translate(Eigen::Vector3d(a, 0, d));  // Tz(d) and Tx(a) commute
  link.rotate(Eigen::AngleAxisd(alpha, Eigen::Vector3d::UnitX()));
  return link;
}

// The model's link i (0-based) at angle theta.
Eigen::Isometry3d Link(const ArmModel& m, int i, double theta) {
  static constexpr double kAlpha[6] = {kPi / 2, 0, 0, kPi / 2, -kPi / 2, 0};
  const double d[6] = {m.d1, 0, 0, m.d4, m.d5, m.d6};
  const double a[6] = {0, m.a2, m.a3, 0, 0, 0};
  return DhLink(theta, d[i], a[i], kAlpha[i]);
}

// Into (-pi, pi].
double Wrap(double angle) {
  double wrapped = std::remainder(angle, kTwoPi);  // [-pi, pi]
  if (wrapped <= -kPi) wrapped += kTwoPi;
  return wrapped;
}

// The representation q + 2 pi k inside [min, max] nearest `reference`;
// nullopt when none is.
std::optional<double> InLimits(double q, double min, double max, double reference) {
  const double base = reference + Wrap(q - reference);
  std::optional<double> best;
  for (int k = -2; k <= 2; ++k) {
    const double candidate = base + k * kTwoPi;
    if (candidate < min || candidate > max) continue;
    if (!best || std::abs(candidate - reference) < std::abs(*best - reference)) best = candidate;
  }
  return best;
}

bool SameModulo2Pi(const Joints& a, const Joints& b) {
  for (int i = 0; i < 6; ++i) {
    if (std::abs(Wrap(a[i] - b[i])) > kSameSolution) return false;
  }
  return true;
}

std::string Metres(double value) {
  std::ostringstream out;
  out.precision(4);
  out << value << " m";
  return out.str();
}

}  // namespace

ArmModel Ur10() {
  ArmModel model;
  model.name = "ur10";
  // Universal Robots, "DH parameters for calculations of kinematics and
  // dynamics", UR10 (CB3) column.
  model.d1 = 0.1273;
  model.a2 = -0.612;
  model.a3 = -0.5723;
  model.d4 = 0.163941;
  model.d5 = 0.1157;
  model.d6 = 0.0922;
  return WithLimits(model, {120, 120, 180, 180, 180, 180});  // UR10 spec sheet, deg/s
}

ArmModel Ur5e() {
  ArmModel model;
  model.name = "ur5e";
  // Same UR table, UR5e column.
  model.d1 = 0.1625;
  model.a2 = -0.425;
  model.a3 = -0.3922;
  model.d4 = 0.1333;
  model.d5 = 0.0997;
  model.d6 = 0.0996;
  return WithLimits(model, {180, 180, 180, 180, 180, 180});  // UR5e spec sheet, deg/s
}

ArmModel ArmModelByName(const std::string& name) {
  if (name == "ur10") return Ur10();
  if (name == "ur5e") return Ur5e();
  throw InputError("unknown robot model '" + name + "' (ur10 or ur5e)");
}

Eigen::Isometry3d ForwardKinematics(const ArmModel& model, const Joints& q) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 6; ++i) pose = pose * Link(model, i, q[i]);
  return pose;
}

PoseError PoseDifference(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  PoseError error;
  error.position = (a.translation() - b.translation()).norm();
  // ||Ra - Rb||_F = 2 sqrt(2) |sin(angle / 2)|.
  const double chord = (a.linear() - b.linear()).norm() / (2 * std::sqrt(2.0));
  error.angle = 2 * std::asin(std::min(1.0, chord));
  return error;
}

IkResult InverseKinematics(const ArmModel& m, const Eigen::Isometry3d& flange_pose,
                           double tolerance, double q6_when_wrist_singular) {
  IkResult result;
  const Eigen::Vector3d p = flange_pose.translation();
  const Eigen::Vector3d z6 = flange_pose.linear().col(2);

  // q1: the origin of frame 5 (the wrist centre) lies d4 from the plane of
  // the shoulder and elbow, whose normal is z1 = (sin q1, -cos q1, 0):
  // r sin(q1 - phi) = d4.
  const Eigen::Vector3d wrist = p - m.d6 * z6;
  const double r = std::hypot(wrist.x(), wrist.y());
  if (!std::isfinite(r)) {
    result.reason = "unreachable: the pose is not finite";
    return result;
  }
  if (r < std::abs(m.d4) - tolerance) {
    result.reason = "unreachable: wrist centre " + Metres(r) +
                    " from the base axis, closer than d4 = " + Metres(m.d4);
    return result;
  }
  const double phi = std::atan2(wrist.y(), wrist.x());
  const double offset = std::asin(std::clamp(m.d4 / r, -1.0, 1.0));
  const double q1_branches[2] = {phi + offset, phi + kPi - offset};

  std::vector<Joints> candidates;
  bool out_of_reach = false, out_of_limits = false;
  double worst_reach = 0;
  for (double q1 : q1_branches) {
    // The flange in frame 1: R16 = Rz(q234) Ry(-q5) Rz(q6).
    const Eigen::Isometry3d t16 = Link(m, 0, q1).inverse() * flange_pose;
    const Eigen::Matrix3d r16 = t16.linear();
    const double sin5 = std::hypot(r16(2, 0), r16(2, 1));
    const bool singular = sin5 < kWristSingularSin;
    result.wrist_singular = result.wrist_singular || singular;
    for (double sign5 : {1.0, -1.0}) {
      const double q5 = std::atan2(sign5 * sin5, r16(2, 2));
      // Third row of R16 is (s5 c6, -s5 s6, c5).
      const double q6 =
          singular ? q6_when_wrist_singular : std::atan2(-sign5 * r16(2, 1), sign5 * r16(2, 0));
      // Frame 4 (after its Rx(pi/2)) in frame 1: rotation Rz(q234) Rx(pi/2),
      // origin (a2 c2 + a3 c23, a2 s2 + a3 s23, d4).
      const Eigen::Isometry3d t14 = t16 * (Link(m, 4, q5) * Link(m, 5, q6)).inverse();
      const double q234 = std::atan2(t14.linear()(1, 0), t14.linear()(0, 0));
      const double x = t14.translation().x(), y = t14.translation().y();
      const double reach2 = x * x + y * y;
      const double cos3 = (reach2 - m.a2 * m.a2 - m.a3 * m.a3) / (2 * m.a2 * m.a3);
      if (std::abs(cos3) > 1 + 1e-12) {
        out_of_reach = true;
        worst_reach = std::max(worst_reach, std::sqrt(reach2));
        continue;
      }
      const double clamped3 = std::clamp(cos3, -1.0, 1.0);
      const double sin3_abs = std::sqrt((1 - clamped3) * (1 + clamped3));
      for (double sign3 : {1.0, -1.0}) {
        const double q3 = std::atan2(sign3 * sin3_abs, clamped3);
        const double q2 =
            std::atan2(y, x) - std::atan2(m.a3 * std::sin(q3), m.a2 + m.a3 * std::cos(q3));
        const double q4 = q234 - q2 - q3;
        Joints q = {q1, q2, q3, q4, q5, q6};
        bool finite = true;
        for (double& angle : q) {
          angle = Wrap(angle);
          finite = finite && std::isfinite(angle);
        }
        if (!finite) continue;
        const PoseError error = PoseDifference(ForwardKinematics(m, q), flange_pose);
        if (error.position > tolerance || error.angle > tolerance) continue;
        candidates.push_back(q);
      }
    }
  }

  for (const Joints& candidate : candidates) {
    Joints q;
    bool inside = true;
    for (int i = 0; i < 6 && inside; ++i) {
      const auto moved = InLimits(candidate[i], m.position_min[i], m.position_max[i], 0.0);
      if (moved) q[i] = *moved;
      inside = moved.has_value();
    }
    if (!inside) {
      out_of_limits = true;
      continue;
    }
    const bool seen = std::any_of(result.solutions.begin(), result.solutions.end(),
                                  [&](const Joints& s) { return SameModulo2Pi(s, q); });
    if (!seen) result.solutions.push_back(q);
  }

  if (!result.solutions.empty()) return result;
  if (out_of_limits) {
    result.reason = "no solution within joint limits: every solution has a joint outside them";
  } else if (out_of_reach && candidates.empty()) {
    const double reach = std::abs(m.a2) + std::abs(m.a3);
    result.reason = "unreachable: wrist centre " + Metres(worst_reach) +
                    " from the shoulder in the arm plane, beyond the reach " + Metres(reach);
  } else if (result.wrist_singular) {
    result.reason = "singular: wrist (q5 = 0 or pi) and no candidate matched the pose";
  } else {
    result.reason = "unreachable: no candidate matched the pose within the tolerance";
  }
  return result;
}

std::optional<Joints> NearestSolution(const IkResult& result, const Joints& current) {
  std::optional<Joints> best;
  double best_distance = 0;
  for (const Joints& solution : result.solutions) {
    double distance = 0;
    for (int i = 0; i < 6; ++i) {
      const double difference = Wrap(solution[i] - current[i]);
      distance += difference * difference;  // weight 1 each joint
    }
    if (!best || distance < best_distance) {
      best = solution;
      best_distance = distance;
    }
  }
  return best;
}

Eigen::Isometry3d TcpPose(const ArmModel& model, const ArmMount& mount, const Joints& q) {
  return mount.base_in_cell * ForwardKinematics(model, q) * mount.flange_to_tcp;
}

IkResult JointsForTcp(const ArmModel& model, const ArmMount& mount,
                      const Eigen::Isometry3d& tcp_pose_in_cell, const Joints& current,
                      double tolerance) {
  const Eigen::Isometry3d flange =
      mount.base_in_cell.inverse() * tcp_pose_in_cell * mount.flange_to_tcp.inverse();
  IkResult result = InverseKinematics(model, flange, tolerance, current[5]);
  for (Joints& solution : result.solutions) {
    for (int i = 0; i < 6; ++i) {
      // InverseKinematics found one representation inside; this finds the nearest.
      if (auto moved =
              InLimits(solution[i], model.position_min[i], model.position_max[i], current[i])) {
        solution[i] = *moved;
      }
    }
  }
  auto distance = [&](const Joints& q) {
    double sum = 0;
    for (int i = 0; i < 6; ++i) sum += (q[i] - current[i]) * (q[i] - current[i]);
    return sum;
  };
  std::stable_sort(result.solutions.begin(), result.solutions.end(),
                   [&](const Joints& a, const Joints& b) { return distance(a) < distance(b); });
  return result;
}

Eigen::Isometry3d PoseFromUr(const UrPose& p) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(p[0], p[1], p[2]);
  const Eigen::Vector3d rotation(p[3], p[4], p[5]);
  if (rotation.norm() > 0.0) {
    pose.linear() = Eigen::AngleAxisd(rotation.norm(), rotation.normalized()).toRotationMatrix();
  }
  return pose;
}

UrPose UrFromPose(const Eigen::Isometry3d& pose) {
  const Eigen::AngleAxisd turn(pose.rotation());
  const Eigen::Vector3d r = turn.angle() * turn.axis();
  const Eigen::Vector3d t = pose.translation();
  return {t.x(), t.y(), t.z(), r.x(), r.y(), r.z()};
}

}  // namespace cairn::robot
