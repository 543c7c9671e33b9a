#pragma once

// Frames of the paper's Eq. 1: P_R = T_RT · T_TC · T_CO · P_O.
//   P_O  a point in the object's (stone's mesh-file) frame
//   T_CO the detected pose of the object in the camera frame
//   T_TC the camera in the tool frame (hand–eye calibration)
//   T_RT the tool in the robot base frame (the arm's forward kinematics)

#include <Eigen/Geometry>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

namespace cairn::perception {

/// A pose as JSON in the project's format:
/// {"position":[x,y,z],"quaternion":[w,x,y,z]} (metres, unit quaternion).
nlohmann::json PoseToJson(const Eigen::Isometry3d& pose);

/// Parses PoseToJson's format. The quaternion is normalised; `what` names the
/// input in the error message.
/// @throws cairn::InputError for a missing or malformed field or a zero quaternion.
Eigen::Isometry3d PoseFromJson(const nlohmann::json& json, const std::string& what);

/// Hand–eye calibration and the arm's pose when the cloud was taken.
struct Calibration {
  Eigen::Isometry3d camera_to_tool = Eigen::Isometry3d::Identity();  ///< T_TC
  Eigen::Isometry3d tool_pose = Eigen::Isometry3d::Identity();       ///< T_RT

  /// T_RC = T_RT · T_TC: the camera in the robot base frame.
  Eigen::Isometry3d CameraInRobot() const { return tool_pose * camera_to_tool; }
  /// Eq. 1 for a pose: T_RO = T_RT · T_TC · T_CO.
  Eigen::Isometry3d ObjectInRobot(const Eigen::Isometry3d& object_in_camera) const {
    return CameraInRobot() * object_in_camera;
  }
  /// Eq. 1 for a point: P_R = T_RT · T_TC · T_CO · P_O.
  Eigen::Vector3d PointInRobot(const Eigen::Isometry3d& object_in_camera,
                               const Eigen::Vector3d& p_object) const {
    return ObjectInRobot(object_in_camera) * p_object;
  }
};

/// Reads a calibration file:
/// {"camera_to_tool": POSE, "tool_pose": POSE} with POSE as in PoseToJson.
/// @throws cairn::InputError naming `path` when it is unreadable or malformed.
Calibration LoadCalibration(const std::filesystem::path& path);

/// Writes `calibration` in LoadCalibration's format, atomically.
void SaveCalibration(const std::filesystem::path& path, const Calibration& calibration);

}  // namespace cairn::perception
