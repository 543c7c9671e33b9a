#include "engine/robot/motion.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <stdexcept>

#include "engine/robot/arm_geometry.h"
#include "engine/robot/cell.h"
#include "tests/robot/test_cell.h"

namespace cairn::robot {
namespace {

constexpr double kPi = 3.14159265358979323846;

Cell Ur10Cell() {
  return cairn::testing::ShippedCell();
}

// A gripper body between the flange (TCP z = -0.2 in this cell) and the
// fingertips, 8 cm square.
ToolGeometry Gripper() {
  ToolGeometry tool;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(0, 0, -0.105);
  tool.tool.push_back({"gripper", Solid::Box(Eigen::Vector3d(0.08, 0.08, 0.17)), pose});
  return tool;
}

ArmSetup ArmWithGripper(const Cell& cell) {
  return {cell.model, cell.mount, Gripper()};
}

CollisionScene TableScene(const Cell& cell) {
  CollisionScene scene;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = cell.table.centre;
  scene.Add({"table", Solid::Box(cell.table.size), pose});
  return scene;
}

// The TCP pointing straight down at `position`.
Eigen::Isometry3d Down(const Eigen::Vector3d& position) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitX()).toRotationMatrix();
  pose.translation() = position;
  return pose;
}

// UR's usual elbow-up "ready" pose, as the IK branch to stay near.
const Joints kReady = {kPi / 2, -kPi / 2, kPi / 2, -kPi / 2, -kPi / 2, 0};

Joints JointsAt(const Cell& cell, const Eigen::Vector3d& position) {
  const IkResult ik = JointsForTcp(cell.model, cell.mount, Down(position), kReady);
  EXPECT_FALSE(ik.solutions.empty()) << ik.reason;
  return ik.solutions.empty() ? kReady : ik.solutions.front();
}

// The obstacle scene: the table and a 60 cm wall across it between the
// start (left of the wall) and the goal (right of it).
struct WallProblem {
  Cell cell = Ur10Cell();
  ArmSetup arm = ArmWithGripper(cell);
  CollisionScene scene = TableScene(cell);
  Joints start{}, goal{};
  WallProblem() {
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.translation() = Eigen::Vector3d(0.2, 0.05, 0.3);
    scene.Add({"wall", Solid::Box(Eigen::Vector3d(0.08, 0.7, 0.6)), pose});
    start = JointsAt(cell, {-0.15, 0.1, 0.25});
    goal = JointsAt(cell, {0.55, 0.1, 0.25});
  }
};

double JointDistance(const Joints& a, const Joints& b) {
  double sum = 0;
  for (int i = 0; i < 6; ++i) sum += (a[i] - b[i]) * (a[i] - b[i]);
  return std::sqrt(sum);
}

double Median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  return values[values.size() / 2];
}

TEST(ArmGeometry, WristThreeEndsAtTheFlangeForAnyJoints) {
  const Cell cell = Ur10Cell();
  for (const Joints& q :
       {Joints{0, 0, 0, 0, 0, 0}, kReady, Joints{0.3, -1.1, 2.0, -0.4, 1.2, 3.0}}) {
    const std::vector<PlacedSolid> solids = ArmSolids(cell.model, cell.mount, q, Gripper());
    ASSERT_EQ(solids.size(), 9u);
    const PlacedSolid& wrist_3 = solids[7];
    ASSERT_EQ(wrist_3.name, "wrist_3");
    // The capsule's axis end plus its radius is the flange centre.
    const Eigen::Vector3d tip =
        wrist_3.pose * Eigen::Vector3d(0, 0, wrist_3.solid.length / 2 + wrist_3.solid.radius);
    const Eigen::Vector3d flange =
        (cell.mount.base_in_cell * ForwardKinematics(cell.model, q)).translation();
    EXPECT_LT((tip - flange).norm(), 1e-12);
    // The gripper sits 0.105 m before the TCP along the TCP's z.
    const Eigen::Isometry3d tcp = TcpPose(cell.model, cell.mount, q);
    EXPECT_LT((solids[8].pose.translation() - tcp * Eigen::Vector3d(0, 0, -0.105)).norm(), 1e-12);
  }
}

TEST(ArmGeometry, SelfCollisionSkipsNeighboursAndFindsAFoldedWrist) {
  const Cell cell = Ur10Cell();
  ArmBody body(cell.model, cell.mount, Gripper());
  for (const auto& [a, b] : body.self_pairs()) {
    EXPECT_GT(std::abs(a - b), 1) << body.solids().name(a) << " / " << body.solids().name(b);
    if (a == 8) {
      EXPECT_LT(b, 6) << "the gripper is bolted between wrist 2 and 3";
    }
  }
  for (const Joints& q : {Joints{0, 0, 0, 0, 0, 0}, kReady}) {
    body.SetJoints(q);
    EXPECT_FALSE(body.SelfHit(0.005).has_value()) << body.SelfHit(0.005)->moving;
  }
  // The elbow folded shut (q3 = pi) puts the wrist on the shoulder.
  body.SetJoints({0, -kPi / 2, kPi, 0, kPi / 2, 0});
  const auto hit = body.SelfHit(0.0);
  ASSERT_TRUE(hit.has_value());
  EXPECT_TRUE(hit->moving.rfind("wrist", 0) == 0 || hit->moving == "forearm") << hit->moving;
  EXPECT_TRUE(hit->obstacle == "base" || hit->obstacle == "shoulder") << hit->obstacle;
}

TEST(JointPath, PlansAroundATallBoxWhereTheStraightLineCollides) {
  WallProblem p;
  const PathValidation straight = ValidateJointPath(p.arm, p.scene, {p.start, p.goal});
  ASSERT_FALSE(straight.valid);
  EXPECT_NE(straight.reason.find("hits wall"), std::string::npos) << straight.reason;

  const JointPathResult result = PlanJointPath(p.arm, p.scene, p.start, p.goal);
  ASSERT_TRUE(result.ok) << result.reason;
  EXPECT_EQ(result.waypoints.front(), p.start);
  EXPECT_EQ(result.waypoints.back(), p.goal);
  EXPECT_GE(result.waypoints.size(), 3u);
  EXPECT_TRUE(result.validation.valid);
  EXPECT_GE(result.validation.nearest.distance, 0.01);
  EXPECT_GT(result.validation.samples_checked, 50);
  EXPECT_GT(result.path_length, JointDistance(p.start, p.goal) - 1e-12);
  // An independent, twice as dense check of the returned path.
  const PathValidation again = ValidateJointPath(p.arm, p.scene, result.waypoints, {}, 0.005);
  EXPECT_TRUE(again.valid) << again.reason;
  EXPECT_GE(again.nearest.distance, 0.01 - 1e-9);
  std::cout << "plan: " << result.planning_time << " s, " << result.validity_checks << " checks, "
            << result.raw_waypoints << " -> " << result.waypoints.size() << " waypoints, "
            << result.path_length << " rad, min clearance " << result.validation.nearest.distance
            << " m (" << result.validation.nearest.moving << " / "
            << result.validation.nearest.obstacle << ")\n";
}

TEST(JointPath, SameSeedSamePathAndTimings) {
  WallProblem p;
  JointPathOptions options;
  std::vector<double> times;
  double checks_per_second = 0;
  std::vector<Joints> first;
  bool other_seed_differs = false;
  for (int run = 0; run < 5; ++run) {
    options.seed = run < 2 ? 7 : 100 + run;  // runs 0 and 1 share a seed
    const JointPathResult r = PlanJointPath(p.arm, p.scene, p.start, p.goal, options);
    ASSERT_TRUE(r.ok) << r.reason;
    times.push_back(r.planning_time);
    checks_per_second = std::max(
        checks_per_second, (r.validity_checks + r.validation.samples_checked) / r.planning_time);
    if (run == 0) first = r.waypoints;
    if (run == 1) {
      ASSERT_EQ(r.waypoints.size(), first.size());
      for (std::size_t i = 0; i < first.size(); ++i) EXPECT_EQ(r.waypoints[i], first[i]) << i;
    }
    if (run >= 2) other_seed_differs = other_seed_differs || r.waypoints != first;
  }
  // The seed reaches the sampler: other seeds give other paths.
  EXPECT_TRUE(other_seed_differs);
  std::cout << "planning time median " << Median(times) << " s over 5 seeds; up to "
            << checks_per_second << " states checked per second\n";
}

TEST(JointPath, SwingsTheOtherWayRoundTheBaseWhenTheGoalsWayLeavesTheWorkspace) {
  // The arm alone at the base frame's origin, the TCP kept to y >= -0.2.
  ArmSetup arm;
  arm.model = Ur10();
  arm.tcp_box = Eigen::AlignedBox3d(Eigen::Vector3d(-2, -0.2, -2), Eigen::Vector3d(2, 2, 2));
  const Joints start = {0.0, -kPi / 2, kPi / 2, -kPi / 2, -kPi / 2, 0.0};  // TCP y -0.164
  // Only the base may move, so the TCP keeps its 0.71 m radius round it.
  for (int i = 1; i < 6; ++i) {
    arm.model.position_min[i] = start[i] - 1e-6;
    arm.model.position_max[i] = start[i] + 1e-6;
  }
  Joints goal = start;
  goal[0] = 3.0;  // turning +3 rad swings the TCP through y < -0.2; -3.28 rad does not
  const CollisionScene nothing;
  const JointPathResult path = PlanJointPath(arm, nothing, start, goal);
  ASSERT_TRUE(path.ok) << path.reason;
  EXPECT_NEAR(path.waypoints.back()[0], 3.0 - 2 * kPi, 1e-12);
  for (int i = 1; i < 6; ++i) EXPECT_EQ(path.waypoints.back()[i], goal[i]) << i;
  EXPECT_TRUE(ValidateJointPath(arm, nothing, path.waypoints).valid);

  // With the base limited to one turn, there is no other way round.
  arm.model.position_min[0] = -0.5;
  // The refusal is by the state-check bound, whatever the machine's speed:
  // the wall-clock backstop is raised far above what 200 000 checks take
  // even under ASan (where 20 s came first).
  JointPathOptions bounded_by_work;
  bounded_by_work.time_limit = 600.0;
  const JointPathResult blocked = PlanJointPath(arm, nothing, start, goal, bounded_by_work);
  EXPECT_FALSE(blocked.ok);
  EXPECT_EQ(blocked.reason.rfind("no path found in 200000 states checked (the straight path: ", 0),
            0u)
      << blocked.reason;
}

TEST(JointPath, StartInCollisionNamesLinkAndObstacle) {
  const Cell cell = Ur10Cell();
  const ArmSetup arm = ArmWithGripper(cell);
  CollisionScene scene = TableScene(cell);
  const Joints start = JointsAt(cell, {0.2, 0.0, 0.3});
  // A small post around the middle of the forearm at the start.
  const std::vector<PlacedSolid> solids = ArmSolids(cell.model, cell.mount, start, arm.tool);
  const PlacedSolid& forearm = solids[4];
  ASSERT_EQ(forearm.name, "forearm");
  Eigen::Isometry3d post = Eigen::Isometry3d::Identity();
  post.translation() = forearm.pose.translation();
  scene.Add({"post", Solid::Box(Eigen::Vector3d(0.04, 0.04, 0.04)), post});
  const JointPathResult r = PlanJointPath(arm, scene, start, JointsAt(cell, {0.5, 0.0, 0.3}));
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.reason.rfind("start in collision: forearm hits post (", 0), 0u) << r.reason;
  EXPECT_TRUE(r.waypoints.empty());
}

TEST(JointPath, BadInputs) {
  WallProblem p;
  Joints far = p.goal;
  far[1] = 7.0;
  const JointPathResult r = PlanJointPath(p.arm, p.scene, p.start, far);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.reason.rfind("goal outside joint limits: q2 = 7 rad", 0), 0u) << r.reason;
  Joints bad = p.start;
  bad[2] = std::nan("");
  EXPECT_THROW(PlanJointPath(p.arm, p.scene, bad, p.goal), std::invalid_argument);
  JointPathOptions options;
  options.time_limit = 0;
  EXPECT_THROW(PlanJointPath(p.arm, p.scene, p.start, p.goal, options), std::invalid_argument);
  options = JointPathOptions{};
  options.max_state_checks = 0;
  EXPECT_THROW(PlanJointPath(p.arm, p.scene, p.start, p.goal, options), std::invalid_argument);
  EXPECT_THROW(ValidateJointPath(p.arm, p.scene, {}), std::invalid_argument);
}

// Finite differences of q(t) every 1 ms against the limits x the fraction.
void ExpectWithinLimits(const Trajectory& trajectory, const ArmModel& model, double fraction,
                        double least_used) {
  const double dt = 1e-3;
  Joints peak_v{}, peak_a{};
  for (double t = 0; t <= trajectory.duration(); t += dt) {
    const Joints a = trajectory.Sample(t - dt), b = trajectory.Sample(t),
                 c = trajectory.Sample(t + dt);
    for (int j = 0; j < 6; ++j) {
      peak_v[j] = std::max(peak_v[j], std::abs(c[j] - a[j]) / (2 * dt));
      peak_a[j] = std::max(peak_a[j], std::abs(c[j] - 2 * b[j] + a[j]) / (dt * dt));
    }
  }
  double most_used = 0;
  for (int j = 0; j < 6; ++j) {
    EXPECT_LE(peak_v[j], fraction * model.velocity_limit[j] * (1 + 1e-6)) << "joint " << j + 1;
    EXPECT_LE(peak_a[j], fraction * model.acceleration_limit[j] * (1 + 1e-6) + 1e-6)
        << "joint " << j + 1;
    most_used = std::max({most_used, peak_v[j] / (fraction * model.velocity_limit[j]),
                          peak_a[j] / (fraction * model.acceleration_limit[j])});
  }
  // Not timid: some joint runs near a limit.
  EXPECT_GT(most_used, least_used);
}

TEST(Trajectory, JointPathRespectsVelocityAndAccelerationLimits) {
  WallProblem p;
  const JointPathResult plan = PlanJointPath(p.arm, p.scene, p.start, p.goal);
  ASSERT_TRUE(plan.ok) << plan.reason;
  Trajectory trajectory;
  trajectory.AppendJointPath(p.cell.model, plan.waypoints, 0.5);
  ASSERT_EQ(trajectory.times().size(), plan.waypoints.size());
  EXPECT_EQ(trajectory.times().front(), 0.0);
  EXPECT_TRUE(std::is_sorted(trajectory.times().begin(), trajectory.times().end()));
  EXPECT_NEAR(trajectory.times().back(), trajectory.duration(), 1e-9);
  EXPECT_EQ(trajectory.Sample(0), p.start);
  EXPECT_EQ(trajectory.Sample(trajectory.duration()), p.goal);
  for (std::size_t i = 0; i < plan.waypoints.size(); ++i) {
    const Joints q = trajectory.Sample(trajectory.times()[i]);
    for (int j = 0; j < 6; ++j) EXPECT_NEAR(q[j], plan.waypoints[i][j], 1e-9);
  }
  ExpectWithinLimits(trajectory, p.cell.model, 0.5, 0.99);
  EXPECT_THROW(trajectory.AppendJointPath(p.cell.model, {p.start}, 0.5), std::invalid_argument);
  EXPECT_THROW(Trajectory().AppendJointPath(p.cell.model, plan.waypoints, 1.5),
               std::invalid_argument);
}

TEST(Cartesian, ApproachKeepsTheTcpOnTheLine) {
  const Cell cell = Ur10Cell();
  const ArmSetup arm = ArmWithGripper(cell);
  const CollisionScene scene = TableScene(cell);
  const Joints above = JointsAt(cell, {0.5, -0.1, 0.25});
  const Eigen::Isometry3d goal = Down({0.5, -0.1, 0.10});  // 15 cm straight down
  const CartesianPathResult line = PlanCartesianLine(arm, scene, above, goal);
  ASSERT_TRUE(line.ok) << line.reason;
  EXPECT_EQ(line.waypoints.size(), 151u);  // 1 mm steps
  EXPECT_NEAR(line.length, 0.15, 1e-9);
  EXPECT_LE(line.max_joint_step, 0.01);
  EXPECT_GE(line.nearest.distance, 0.01);

  Trajectory trajectory;
  trajectory.AppendCartesian(arm, line, 0.5);
  const Eigen::Vector3d a = line.start_pose.translation(), b = goal.translation();
  double worst = 0, worst_angle = 0;
  for (double t = 0; t <= trajectory.duration(); t += 0.002) {
    const Eigen::Isometry3d tcp = TcpPose(cell.model, cell.mount, trajectory.Sample(t));
    const Eigen::Vector3d p = tcp.translation();
    const double s = std::clamp((p - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
    worst = std::max(worst, (p - (a + s * (b - a))).norm());
    worst_angle = std::max(worst_angle, PoseDifference(tcp, goal).angle);
  }
  EXPECT_LT(worst, 1e-6);
  EXPECT_LT(worst_angle, 1e-6);
  // A Cartesian profile keeps a 25 % margin on the rates between samples
  // and part of the acceleration for the curvature term (motion.cc).
  ExpectWithinLimits(trajectory, cell.model, 0.5, 0.45);
  const Eigen::Isometry3d end = TcpPose(cell.model, cell.mount, trajectory.Sample(1e9));
  EXPECT_LT(PoseDifference(end, goal).position, 1e-9);
}

TEST(Cartesian, RefusesWithAReason) {
  const Cell cell = Ur10Cell();
  const ArmSetup arm = ArmWithGripper(cell);
  const CollisionScene scene = TableScene(cell);
  const Joints above = JointsAt(cell, {0.5, -0.1, 0.25});
  // The gripper's lower end is 2 cm above the TCP: at z = -0.03 it is 1 cm
  // into the table.
  const CartesianPathResult into_table =
      PlanCartesianLine(arm, scene, above, Down({0.5, -0.1, -0.03}));
  EXPECT_FALSE(into_table.ok);
  EXPECT_EQ(into_table.reason.rfind("collision at ", 0), 0u) << into_table.reason;
  EXPECT_NE(into_table.reason.find("gripper hits table"), std::string::npos) << into_table.reason;
  // Out of reach: the elbow straightens (a singularity) before the line
  // leaves the workspace; with the step bound lifted, IK fails instead.
  const Eigen::Isometry3d far = Down({0.5, 1.5, 0.25});
  const CartesianPathResult stretched = PlanCartesianLine(arm, scene, above, far);
  EXPECT_FALSE(stretched.ok);
  EXPECT_EQ(stretched.reason.rfind("joint ", 0), 0u) << stretched.reason;
  EXPECT_NE(stretched.reason.find("singularity"), std::string::npos) << stretched.reason;
  CartesianOptions loose;
  loose.max_joint_step = 1.0;
  const CartesianPathResult too_far = PlanCartesianLine(arm, scene, above, far, loose);
  EXPECT_FALSE(too_far.ok);
  EXPECT_EQ(too_far.reason.rfind("no inverse kinematics at ", 0), 0u) << too_far.reason;
  EXPECT_NE(too_far.reason.find("unreachable"), std::string::npos) << too_far.reason;
  EXPECT_THROW(Trajectory().AppendCartesian(arm, too_far), std::invalid_argument);
}

}  // namespace
}  // namespace cairn::robot
