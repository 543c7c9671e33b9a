#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>

#include "engine/core/error.h"
#include "engine/robot/cell.h"
#include "engine/robot/ur_kinematics.h"
#include "tests/robot/test_cell.h"

namespace cairn::robot {
namespace {

constexpr double kPi = 3.14159265358979323846;

double WrappedDifference(double a, double b) {
  return std::remainder(a - b, 2 * kPi);
}

bool SameModulo2Pi(const Joints& a, const Joints& b, double tolerance) {
  for (int i = 0; i < 6; ++i) {
    if (std::abs(WrappedDifference(a[i], b[i])) > tolerance) return false;
  }
  return true;
}

void ExpectAllValid(const ArmModel& model, const Eigen::Isometry3d& pose, const IkResult& result,
                    double tolerance) {
  for (const Joints& q : result.solutions) {
    for (int i = 0; i < 6; ++i) {
      ASSERT_TRUE(std::isfinite(q[i]));
      EXPECT_GE(q[i], model.position_min[i]);
      EXPECT_LE(q[i], model.position_max[i]);
    }
    const PoseError error = PoseDifference(ForwardKinematics(model, q), pose);
    EXPECT_LE(error.position, tolerance);
    EXPECT_LE(error.angle, tolerance);
  }
}

// The acceptance test of issue 17: FK -> IK returns the original joints.
void RoundTrip(const ArmModel& model) {
  std::mt19937_64 random(20261217);
  constexpr int kSamples = 10000;
  int found = 0, total_solutions = 0;
  double max_position_error = 0, max_angle_error = 0, ik_seconds = 0;
  for (int sample = 0; sample < kSamples; ++sample) {
    Joints q;
    for (int i = 0; i < 6; ++i) {
      q[i] = std::uniform_real_distribution<double>(model.position_min[i],
                                                    model.position_max[i])(random);
    }
    const Eigen::Isometry3d pose = ForwardKinematics(model, q);
    const auto start = std::chrono::steady_clock::now();
    const IkResult result = InverseKinematics(model, pose);
    ik_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    ASSERT_FALSE(result.solutions.empty()) << "sample " << sample << ": " << result.reason;
    ASSERT_LE(result.solutions.size(), 8u);
    EXPECT_TRUE(result.reason.empty());
    total_solutions += static_cast<int>(result.solutions.size());
    bool original = false;
    for (const Joints& s : result.solutions) {
      for (int i = 0; i < 6; ++i) {
        ASSERT_TRUE(std::isfinite(s[i]));
        ASSERT_GE(s[i], model.position_min[i]);
        ASSERT_LE(s[i], model.position_max[i]);
      }
      const PoseError error = PoseDifference(ForwardKinematics(model, s), pose);
      max_position_error = std::max(max_position_error, error.position);
      max_angle_error = std::max(max_angle_error, error.angle);
      original = original || SameModulo2Pi(s, q, 1e-7);
    }
    EXPECT_TRUE(original) << "sample " << sample;
    found += original ? 1 : 0;
  }
  EXPECT_LE(max_position_error, 1e-9);
  EXPECT_LE(max_angle_error, 1e-9);
  std::cout << model.name << ": original found in " << found << " of " << kSamples
            << "; mean solutions " << static_cast<double>(total_solutions) / kSamples
            << "; max FK error " << max_position_error << " m, " << max_angle_error << " rad; IK "
            << 1e6 * ik_seconds / kSamples << " us per call\n";
}

TEST(UrKinematics, RoundTripUr10) {
  RoundTrip(Ur10());
}
TEST(UrKinematics, RoundTripUr5e) {
  RoundTrip(Ur5e());
}

TEST(UrKinematics, ModelsByName) {
  EXPECT_EQ(ArmModelByName("ur10").a2, -0.612);
  EXPECT_EQ(ArmModelByName("ur5e").d1, 0.1625);
  try {
    ArmModelByName("ur3");
    FAIL() << "no throw";
  } catch (const InputError& error) {
    EXPECT_STREQ(error.what(), "unknown robot model 'ur3' (ur10 or ur5e)");
  }
}

// At q = 0, by hand from the DH table (T_i = Rz Tz(d) Tx(a) Rx(alpha)): frame 1
// is raised by d1 and turned so that z1 = -y; a2 and a3 run along x; d4 runs
// along z1 = -y; frame 4 has z4 = -z so d5 runs down; frame 5 has z5 = -y so
// d6 runs along -y. The flange: x = a2 + a3, y = -(d4 + d6), z = d1 - d5,
// axes x6 = x, y6 = z, z6 = -y (UR's home pose with the arm stretched out).
TEST(UrKinematics, ForwardAtZeroIsTheClosedFormPose) {
  const ArmModel ur10 = Ur10();
  const Eigen::Isometry3d pose = ForwardKinematics(ur10, Joints{});
  EXPECT_NEAR(pose.translation().x(), -1.1843, 1e-12);
  EXPECT_NEAR(pose.translation().y(), -0.256141, 1e-12);
  EXPECT_NEAR(pose.translation().z(), 0.0116, 1e-12);
  Eigen::Matrix3d expected;
  expected << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  EXPECT_LT((pose.linear() - expected).norm(), 1e-12);
}

TEST(UrKinematics, FarPoseIsUnreachable) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(5, 0, 0);
  for (const ArmModel& model : {Ur10(), Ur5e()}) {
    const IkResult result = InverseKinematics(model, pose);
    EXPECT_TRUE(result.solutions.empty());
    EXPECT_EQ(result.reason.rfind("unreachable", 0), 0u) << result.reason;
  }
  // Too near the base axis (inside the d4 cylinder).
  pose.translation() = Eigen::Vector3d(0, 0, 0.5);
  pose.linear() = Eigen::Matrix3d::Identity();
  EXPECT_EQ(InverseKinematics(Ur10(), pose).reason.rfind("unreachable", 0), 0u);
}

TEST(UrKinematics, WristSingularPoseGivesValidSolutionsOrReason) {
  for (const ArmModel& model : {Ur10(), Ur5e()}) {
    for (const Joints& q : {Joints{}, Joints{0.3, -1.2, 1.1, -0.7, 0.0, 0.4},
                            Joints{-2.0, -0.5, -1.5, 2.0, kPi, -1.0}}) {
      const Eigen::Isometry3d pose = ForwardKinematics(model, q);
      const IkResult result = InverseKinematics(model, pose, 1e-9, q[5]);
      EXPECT_TRUE(result.wrist_singular);
      if (result.solutions.empty()) {
        EXPECT_EQ(result.reason.rfind("singular", 0), 0u) << result.reason;
      } else {
        ExpectAllValid(model, pose, result, 1e-9);
        bool original = false;
        for (const Joints& s : result.solutions) original = original || SameModulo2Pi(s, q, 1e-7);
        EXPECT_TRUE(original);  // q6 was given as the original's
      }
      // With q6 = 0 the solutions still reach the pose.
      const IkResult zero = InverseKinematics(model, pose);
      EXPECT_FALSE(zero.solutions.empty()) << zero.reason;
      ExpectAllValid(model, pose, zero, 1e-9);
    }
  }
}

TEST(UrKinematics, NearestSolutionPicksTheClosest) {
  const ArmModel model = Ur10();
  const Joints q = {0.4, -1.3, 1.2, -1.5, -1.6, 0.2};
  const IkResult result = InverseKinematics(model, ForwardKinematics(model, q));
  ASSERT_GE(result.solutions.size(), 2u);
  Joints near = q;
  near[2] += 0.01;
  const auto nearest = NearestSolution(result, near);
  ASSERT_TRUE(nearest.has_value());
  EXPECT_TRUE(SameModulo2Pi(*nearest, q, 1e-7));
  // Near another solution, that one.
  const Joints other = result.solutions.back();
  const auto picked = NearestSolution(result, other);
  EXPECT_TRUE(SameModulo2Pi(*picked, other, 1e-12));
  EXPECT_FALSE(NearestSolution(IkResult{}, q).has_value());
}

TEST(UrKinematics, TcpRoundTripThroughMount) {
  const ArmModel model = Ur5e();
  ArmMount mount;
  mount.base_in_cell.translation() = Eigen::Vector3d(0.1, -0.7, 0.05);
  mount.base_in_cell.linear() = RotationFromRpyDeg({0, 0, 90});
  mount.flange_to_tcp.translation() = Eigen::Vector3d(0, 0, 0.15);
  // Joints beyond pi: the nearest representation is the one returned.
  const Joints q = {0.4, -1.3, 1.2, -1.5, -1.6, 4.0};
  const IkResult result = JointsForTcp(model, mount, TcpPose(model, mount, q), q);
  ASSERT_FALSE(result.solutions.empty()) << result.reason;
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(result.solutions.front()[i], q[i], 1e-9);
}

TEST(UrKinematics, RpyIsFixedAxesXThenYThenZ) {
  const Eigen::Matrix3d r = RotationFromRpyDeg({90, 0, 90});
  // R = Rz(yaw) Rx(roll): Rx(90) takes z to -y, Rz(90) takes -y to x.
  const Eigen::Matrix3d expected = (Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitZ()) *
                                    Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitX()))
                                       .toRotationMatrix();
  EXPECT_LT((r - expected).norm(), 1e-12);
  EXPECT_LT((r * Eigen::Vector3d::UnitZ() - Eigen::Vector3d::UnitX()).norm(), 1e-12);
}

// ---- the cell file ----

std::filesystem::path TempDir() {
  auto dir = std::filesystem::path(CAIRN_BINARY_DIR) / "tmp" / "robot" /
             ::testing::UnitTest::GetInstance()->current_test_info()->name();
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

std::filesystem::path ShippedCell() {
  return cairn::testing::ShippedCellPath();
}

// The TCP pointing down (its z along -z of the cell) at (x, y, height).
Eigen::Isometry3d DownAt(double x, double y, double height) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitX()).toRotationMatrix();
  pose.translation() = Eigen::Vector3d(x, y, height);
  return pose;
}

TEST(Cell, ShippedCellReadsAndReachesSiteAndTray) {
  const Cell cell = ReadCell(ShippedCell());
  EXPECT_EQ(cell.model.name, "ur10");
  EXPECT_EQ(cell.stacking_site_xy, Eigen::Vector2d::Zero());
  EXPECT_EQ(cell.stacking_site_z, 0.0);
  EXPECT_NEAR(cell.table.size.x(), 1.45, 1e-12);
  EXPECT_NEAR(cell.table.size.y(), 1.55, 1e-12);
  EXPECT_NEAR(cell.table.centre.z() + cell.table.size.z() / 2, 0.0, 1e-12);  // top at z = 0
  // Workspace box encloses the site and the tray.
  const Eigen::Vector2d site = cell.stacking_site_xy;
  for (const Eigen::Vector2d& xy : {site, cell.tray_area.min, cell.tray_area.max}) {
    EXPECT_GE(xy.x(), cell.workspace_min.x());
    EXPECT_LE(xy.x(), cell.workspace_max.x());
    EXPECT_GE(xy.y(), cell.workspace_min.y());
    EXPECT_LE(xy.y(), cell.workspace_max.y());
  }
  const Joints home = {0, -kPi / 2, kPi / 2, -kPi / 2, -kPi / 2, 0};
  const Eigen::Vector2d tray = cell.tray_area.Centre();
  for (const Eigen::Vector2d& xy : {site, tray}) {
    for (double height : {0.03, 0.10}) {
      const Eigen::Isometry3d target = DownAt(xy.x(), xy.y(), cell.stacking_site_z + height);
      const IkResult result = JointsForTcp(cell.model, cell.mount, target, home);
      ASSERT_FALSE(result.solutions.empty()) << xy.transpose() << ": " << result.reason;
      EXPECT_FALSE(result.wrist_singular);
      const PoseError error =
          PoseDifference(TcpPose(cell.model, cell.mount, result.solutions.front()), target);
      EXPECT_LE(error.position, 1e-9);
      EXPECT_LE(error.angle, 1e-9);
    }
  }
}

// Writes the shipped cell with one change, reads it, returns the error message.
std::string ErrorOf(const std::string& from, const std::string& to) {
  std::ifstream in(ShippedCell());
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  const auto path = TempDir() / "cell.json";
  std::ofstream(path) << text;
  try {
    ReadCell(path);
  } catch (const InputError& error) {
    return error.what();
  }
  return "no error";
}

TEST(Cell, MalformedWorkspaceBox) {
  EXPECT_EQ(ErrorOf("\"min\": [-0.75, -1.15, 0.0]", "\"min\": [-0.75, -1.15]"),
            "cell.json: 'workspace_box.min' must be 3 numbers");
}

TEST(Cell, UnknownModel) {
  EXPECT_EQ(ErrorOf("\"ur10\"", "\"ur3\""), "cell.json: unknown robot model 'ur3' (ur10 or ur5e)");
}

TEST(Cell, MissingField) {
  EXPECT_EQ(ErrorOf("\"flange_to_tcp\"", "\"tool\""), "cell.json: 'flange_to_tcp' is missing");
}

TEST(Cell, BadPoseNumbers) {
  EXPECT_EQ(ErrorOf("\"rpy_deg\": [0, 0, 0]}", "\"rpy_deg\": [0, \"x\", 0]}"),
            "cell.json: 'base_pose.rpy_deg' must be 3 numbers");
}

TEST(Cell, InvertedWorkspaceBox) {
  EXPECT_EQ(ErrorOf("\"max\": [1.05, 0.45, 0.90]", "\"max\": [1.05, 0.45, -0.10]"),
            "cell.json: 'workspace_box': min must be below max in x, y and z");
}

TEST(Cell, NotJson) {
  const std::string message = ErrorOf("{", "");
  EXPECT_EQ(message.rfind("cell.json: not valid JSON (", 0), 0u) << message;
  EXPECT_EQ(message.find('\n'), std::string::npos);
}

TEST(Cell, ShippedGripperIsTheRobotiqThreeFinger) {
  const Gripper gripper = ReadCell(ShippedCell()).gripper;
  EXPECT_EQ(gripper.kind, Gripper::Kind::kThreeFinger);
  EXPECT_STREQ(ToString(gripper.kind), "three_finger");
  EXPECT_DOUBLE_EQ(gripper.stroke, 0.155);
  EXPECT_DOUBLE_EQ(gripper.finger_width, 0.03);
  EXPECT_DOUBLE_EQ(gripper.finger_thickness, 0.02);
  EXPECT_DOUBLE_EQ(gripper.finger_depth, 0.10);
  EXPECT_DOUBLE_EQ(gripper.finger_spacing, 0.07);
  EXPECT_EQ(gripper.palm_size, Eigen::Vector3d(0.15, 0.15, 0.10));
  EXPECT_DOUBLE_EQ(gripper.friction, 0.5);
  EXPECT_DOUBLE_EQ(gripper.max_grip_force, 60.0);
  EXPECT_DOUBLE_EQ(gripper.max_payload, 7.7);
  // Fingertip to flange is the tool's length: the palm's top sits on the flange.
  const Cell cell = ReadCell(ShippedCell());
  EXPECT_NEAR(gripper.finger_depth + gripper.palm_size.z(),
              cell.mount.flange_to_tcp.translation().z(), 1e-12);
}

TEST(Cell, GripperErrors) {
  EXPECT_EQ(ErrorOf("\"gripper\"", "\"hand\""), "cell.json: 'gripper' is missing");
  EXPECT_EQ(ErrorOf("\"three_finger\"", "\"suction\""),
            "cell.json: unknown gripper kind 'suction' (parallel or three_finger)");
  EXPECT_EQ(ErrorOf("\"stroke\": 0.155", "\"stroke\": -0.155"),
            "cell.json: 'gripper.stroke' must be a positive number");
  EXPECT_EQ(ErrorOf("\"friction\": 0.5", "\"friction\": \"high\""),
            "cell.json: 'gripper.friction' must be a number");
  EXPECT_EQ(ErrorOf("\"finger_depth\": 0.10,", ""), "cell.json: 'gripper.finger_depth' is missing");
  EXPECT_EQ(ErrorOf("[0.15, 0.15, 0.10]", "[0.15, 0.15]"),
            "cell.json: 'gripper.palm_size' must be 3 numbers");
  EXPECT_EQ(ErrorOf("[0.15, 0.15, 0.10]", "[0.15, 0.0, 0.10]"),
            "cell.json: 'gripper.palm_size' must be 3 positive numbers");
  EXPECT_EQ(ErrorOf("\"finger_spacing\": 0.07", "\"finger_spacing\": 0.02"),
            "cell.json: 'gripper.finger_spacing' must be at least 'gripper.finger_width'");
  // A parallel gripper needs no finger spacing.
  EXPECT_EQ(ErrorOf("\"kind\": \"three_finger\",", "\"kind\": \"parallel\","), "no error");
}

TEST(Cell, MissingFile) {
  const auto path = TempDir() / "absent.json";
  try {
    ReadCell(path);
    FAIL() << "no throw";
  } catch (const InputError& error) {
    EXPECT_EQ(std::string(error.what()), "absent.json: cannot open (" + path.string() + ")");
  }
}

}  // namespace
}  // namespace cairn::robot
