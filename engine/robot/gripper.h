#pragma once

// The gripper's collision solids (issue 17): palm and fingers as boxes in the
// TCP frame for a given opening, for the grasp checks (engine/robot/grasp.h)
// and the motion planner, which carries them as the tool.
//
// The TCP frame (engine/robot/cell.h, Gripper): origin midway between the
// fingers at the level of the fingertips, z along the fingers out of the palm,
// x the closing direction, y = z × x. The fingers reach from the fingertips
// (z = 0) back to the palm face (z = -finger_depth); the palm lies behind it.

#include <Eigen/Geometry>
#include <vector>

#include "engine/robot/cell.h"
#include "engine/robot/collision.h"

namespace cairn::robot {

/// Where each finger stands across the closing direction (TCP y, m), and on
/// which side it closes from: +1 at x = +opening/2 (closing along -x), -1 at
/// x = -opening/2. Parallel: one finger each side at y = 0. Three-finger
/// (Robotiq basic mode): A at +x, y = 0; B and C at -x, y = ±finger_spacing/2.
struct FingerPlacement {
  const char* name;  ///< "finger 1", "finger 2"; "finger A", "finger B", "finger C"
  int side;          ///< +1 or -1
  double y;          ///< m
};
std::vector<FingerPlacement> FingerLayout(const Gripper& gripper);

/// The palm and the fingers, poses in the TCP frame, opened to `opening`
/// (m, between the inner faces of opposite fingers). Names: "palm" and the
/// FingerLayout names. Each finger is a box finger_thickness × finger_width ×
/// finger_depth whose inner face lies at x = side · opening/2; the palm is a
/// palm_size box whose face towards the fingers lies at z = -finger_depth.
/// Precondition: 0 <= opening <= gripper.stroke.
/// @throws std::invalid_argument "gripper opening 0.2 m is outside [0, 0.155]".
std::vector<PlacedSolid> GripperSolids(const Gripper& gripper, double opening);

/// `solids` (poses in the TCP frame) moved to the cell by the TCP pose.
std::vector<PlacedSolid> PlaceSolids(std::vector<PlacedSolid> solids,
                                     const Eigen::Isometry3d& tcp_in_cell);

}  // namespace cairn::robot
