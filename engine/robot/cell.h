#pragma once

// The robot cell (issue 17): where the arm, the table, the stone tray, the
// stacking site and the wrist camera are, read from a JSON cell file
// (assets/cells/*.json; format in docs/robot.md).
//
// The cell frame: the stacking site of Cairn's planner is its origin, z = 0 at
// the table top, z up. Poses in the file are
//   {"position": [x, y, z], "rpy_deg": [roll, pitch, yaw]}
// in metres and degrees, rotations about the fixed axes X, then Y, then Z
// (R = Rz(yaw) Ry(pitch) Rx(roll)), the convention of UR's RPY.

#include <Eigen/Geometry>
#include <filesystem>

#include "engine/robot/ur_kinematics.h"

namespace cairn::robot {

/// An axis-aligned box in the cell frame.
struct Box {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  Eigen::Vector3d size = Eigen::Vector3d::Zero();  ///< full extents, m
};

/// An axis-aligned xy rectangle (on the table top).
struct Rectangle {
  Eigen::Vector2d min = Eigen::Vector2d::Zero();
  Eigen::Vector2d max = Eigen::Vector2d::Zero();
  Eigen::Vector2d Centre() const { return (min + max) / 2; }
};

/// The gripper on the flange (docs/robot.md, "Gripper"). Its frame is the
/// TCP frame: origin midway between the fingers at the level of the
/// fingertips, z along the fingers out of the palm (the approach direction),
/// x the closing direction (fingers at x = -opening/2 and +opening/2), y = z × x.
struct Gripper {
  enum class Kind {
    kParallel,     ///< two opposed fingers (e.g. a Robotiq 2F-85)
    kThreeFinger,  ///< finger A opposing fingers B and C side by side (Robotiq 3-finger, basic
                   ///< mode)
  };
  Kind kind = Kind::kThreeFinger;  ///< "kind": "parallel" or "three_finger"
  double stroke = 0;               ///< "stroke": largest opening between the finger pads, m
  double finger_width = 0;         ///< "finger_width": extent across the closing direction (y), m
  double finger_thickness = 0;  ///< "finger_thickness": extent along the closing direction (x), m
  double finger_depth = 0;      ///< "finger_depth": fingertip to palm face along z, m
  /// "finger_spacing": three-finger only (0 for parallel): centre distance
  /// between fingers B and C along y, m.
  double finger_spacing = 0;
  Eigen::Vector3d palm_size = Eigen::Vector3d::Zero();  ///< "palm_size": box x, y, z, m
  double friction = 0;        ///< "friction": Coulomb coefficient fingertip–stone
  double max_grip_force = 0;  ///< "max_grip_force": force of each finger side, N
  double max_payload = 0;     ///< "max_payload": heaviest stone the arm and gripper carry, kg
};

/// "parallel" or "three_finger".
const char* ToString(Gripper::Kind kind);

struct Cell {
  ArmModel model;       ///< "model": "ur10" or "ur5e"
  ArmMount mount;       ///< "base_pose" (base in cell), "flange_to_tcp"
  Box table;            ///< "table": {"centre", "size"}
  Rectangle tray_area;  ///< "tray_area": {"min": [x,y], "max": [x,y]}
  Eigen::Vector2d stacking_site_xy = Eigen::Vector2d::Zero();  ///< "stacking_site": {"xy"}
  double stacking_site_z = 0;  ///< "stacking_site": {"z"}: the table top, m
  /// "camera_mount": flange -> camera optical frame (z forward, x right, y down).
  Eigen::Isometry3d flange_to_camera = Eigen::Isometry3d::Identity();
  Eigen::Vector3d workspace_min = Eigen::Vector3d::Zero();  ///< "workspace_box": {"min"}
  Eigen::Vector3d workspace_max = Eigen::Vector3d::Zero();  ///< "workspace_box": {"max"}
  Gripper gripper;                                          ///< "gripper"
};

/// How far (rad) a plan for the arm keeps each stone from how it lies in
/// the tray (PlannerParameters::max_tray_tilt) when none is given: 20°, so
/// that a grasp from above (at most 35° from vertical at either end)
/// reaches it at both ends.
inline constexpr double kArmTrayTilt = 0.35;

/// Rotation about fixed X, then Y, then Z by roll, pitch, yaw (degrees).
Eigen::Matrix3d RotationFromRpyDeg(const Eigen::Vector3d& rpy_deg);

/// Reads a cell file. Every field is required. Throws InputError, one line
/// naming the file (its name, not the full path) and the field: "cell.json:
/// cannot open", "cell.json: not JSON (...)", "cell.json: 'workspace_box.min'
/// must be 3 numbers", "cell.json: unknown robot model 'x' (ur10 or ur5e)",
/// "cell.json: 'workspace_box': min must be below max in x, y and z",
/// "cell.json: unknown gripper kind 'x' (parallel or three_finger)",
/// "cell.json: 'gripper.stroke' must be a positive number", and so on.
Cell ReadCell(const std::filesystem::path& path);

}  // namespace cairn::robot
