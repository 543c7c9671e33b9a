#pragma once

// The wrist camera (eye-in-hand, issue 17): the paper's camera is on the arm
// (T_RT · T_TC of Eq. 1), so it can image the scene only from a pose the arm
// reaches. A wanted view (where the camera should look from) becomes the view
// the camera really has: the arm's joints by IK for
//   flange = view · flange_to_camera⁻¹,  TCP = flange · flange_to_tcp,
// a branch whose links and open gripper clear the cell with the TCP inside
// the workspace box, and the camera then at FK(joints) · flange_to_camera.
//
// When the wanted view itself is out of reach, nearby views that see the same
// scene are tried: the camera turned about its optical axis (the image turns,
// the cloud does not change), and moved along it (nearer or farther from the
// same target).

#include <Eigen/Geometry>
#include <functional>
#include <string>
#include <vector>

#include "engine/execution/measurement.h"
#include "engine/robot/cell.h"
#include "engine/robot/collision.h"
#include "engine/robot/motion.h"
#include "engine/robot/ur_kinematics.h"
#include "engine/stones/stone.h"

namespace cairn::robot {

struct CameraViewOptions {
  /// rad: turns about the optical axis tried, in this order.
  std::vector<double> rolls = {0.0, M_PI / 2, -M_PI / 2, M_PI, M_PI / 4, -M_PI / 4};
  /// m: moves along the optical axis tried for each turn, in this order
  /// (positive: back, away from what it looks at). 15 cm keeps a stone of the
  /// tray inside the camera's field of view from 0.5-0.9 m.
  std::vector<double> backs = {0.0, 0.05, -0.05, 0.10, 0.15};
  ClearanceOptions clearance;
  /// IK branches nearest these joints (UR's home, tool down).
  Joints home = {0.0, -M_PI / 2, M_PI / 2, -M_PI / 2, -M_PI / 2, 0.0};
};

/// Where the wrist camera looks from, once the arm is there.
struct CameraView {
  bool reached = false;
  /// The optical frame in the cell: FK(joints) · flange_to_camera.
  Eigen::Isometry3d camera = Eigen::Isometry3d::Identity();
  Joints joints{};
  double roll = 0.0;  ///< rad, the turn about the optical axis taken
  double back = 0.0;  ///< m, the move along it taken
  /// Empty when reached; else why not even a nearby view is, e.g. "no view
  /// within 15 cm and 180° of roll is reachable (the wanted one: unreachable:
  /// ...)".
  std::string reason;
};

/// The view the wrist camera gets when asked for `wanted` (optical frame in
/// the cell: z forward, x right, y down), among `scene` (the cell's table
/// and the stones where they are believed to lie). Throws nothing.
CameraView ReachCameraView(const Cell& cell, const Eigen::Isometry3d& wanted,
                           const CollisionScene& scene, const CameraViewOptions& options = {});

/// The eye-in-hand hook of execution::DetectorMeasurementOptions for the
/// wrist camera of `cell`: each wanted view becomes ReachCameraView's among
/// the table and `stones` (the run's stones, index order) at the priors it is
/// given; a view out of reach is refused with the reason. `cell` and
/// `stones` are kept by value (the stones themselves must outlive the hook).
std::function<execution::SensorView(const Eigen::Isometry3d& wanted,
                                    const std::vector<Eigen::Isometry3d>& priors)>
WristCamera(const Cell& cell, std::vector<const stones::Stone*> stones,
            CameraViewOptions options = {});

}  // namespace cairn::robot
