#include "engine/perception/frames.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "engine/core/error.h"

namespace cairn::perception {
namespace {

Eigen::Isometry3d Make(double angle, const Eigen::Vector3d& axis, const Eigen::Vector3d& t) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
  pose.translation() = t;
  return pose;
}

TEST(Frames, Equation1ChainsToolCameraAndObject) {
  Calibration calibration;
  // Tool 0.5 m above the base, turned 90° about z; camera 0.1 m along the
  // tool's x, looking along the tool's -z (180° about x).
  calibration.tool_pose = Make(M_PI / 2, Eigen::Vector3d::UnitZ(), {0.2, 0.0, 0.5});
  calibration.camera_to_tool = Make(M_PI, Eigen::Vector3d::UnitX(), {0.1, 0.0, 0.0});
  const Eigen::Isometry3d object_in_camera = Make(0.0, Eigen::Vector3d::UnitZ(), {0.0, 0.0, 0.3});
  // P_O = origin: 0.3 m along the camera's z = tool -z → tool (0.1, 0, -0.3)
  // → base: rotate 90° about z → (0, 0.1, -0.3) + (0.2, 0, 0.5) = (0.2, 0.1, 0.2).
  const Eigen::Vector3d p = calibration.PointInRobot(object_in_camera, Eigen::Vector3d::Zero());
  EXPECT_TRUE(p.isApprox(Eigen::Vector3d(0.2, 0.1, 0.2), 1e-12)) << p.transpose();
  // A point 1 cm along the object's x: the camera's x = tool x → base y.
  const Eigen::Vector3d q = calibration.PointInRobot(object_in_camera, Eigen::Vector3d(0.01, 0, 0));
  EXPECT_TRUE(q.isApprox(Eigen::Vector3d(0.2, 0.11, 0.2), 1e-12)) << q.transpose();
  EXPECT_TRUE(
      calibration.ObjectInRobot(object_in_camera)
          .isApprox(calibration.tool_pose * calibration.camera_to_tool * object_in_camera, 1e-12));
}

TEST(Frames, CalibrationFileRoundTripAndErrors) {
  const auto dir = std::filesystem::temp_directory_path() / "cairn_perception_frames_test";
  std::filesystem::create_directories(dir);
  Calibration calibration;
  calibration.tool_pose = Make(0.7, {1, 2, 3}, {0.1, 0.2, 0.3});
  calibration.camera_to_tool = Make(-0.4, {0, 1, 1}, {0.0, 0.05, 0.1});
  SaveCalibration(dir / "calib.json", calibration);
  const Calibration back = LoadCalibration(dir / "calib.json");
  EXPECT_TRUE(back.tool_pose.isApprox(calibration.tool_pose, 1e-12));
  EXPECT_TRUE(back.camera_to_tool.isApprox(calibration.camera_to_tool, 1e-12));

  std::ofstream(dir / "bad.json")
      << R"({"camera_to_tool": {"position": [0, 0], "quaternion": [1, 0, 0, 0]}, "tool_pose": {}})";
  try {
    LoadCalibration(dir / "bad.json");
    FAIL();
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("position"), std::string::npos) << error.what();
  }
  std::ofstream(dir / "notjson.json") << "{oops";
  EXPECT_THROW(LoadCalibration(dir / "notjson.json"), InputError);
  EXPECT_THROW(LoadCalibration(dir / "missing.json"), InputError);
}

TEST(Frames, PoseJsonUsesWxyzQuaternions) {
  const Eigen::Isometry3d pose = Make(M_PI / 2, Eigen::Vector3d::UnitZ(), {1, 2, 3});
  const nlohmann::json json = PoseToJson(pose);
  EXPECT_NEAR(json["quaternion"][0].get<double>(), std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(json["quaternion"][3].get<double>(), std::sqrt(0.5), 1e-12);
  EXPECT_EQ(json["position"][2].get<double>(), 3.0);
  EXPECT_TRUE(PoseFromJson(json, "test").isApprox(pose, 1e-12));
}

}  // namespace
}  // namespace cairn::perception
