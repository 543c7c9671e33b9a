#include "engine/robot/camera_view.h"

#include <cmath>
#include <cstdio>

#include "engine/robot/grasp.h"
#include "engine/robot/gripper.h"

namespace cairn::robot {

CameraView ReachCameraView(const Cell& cell, const Eigen::Isometry3d& wanted,
                           const CollisionScene& scene, const CameraViewOptions& options) {
  ArmSetup arm;
  arm.model = cell.model;
  arm.mount = cell.mount;
  // The gripper stands open while the camera looks: its widest envelope.
  arm.tool.tool = GripperSolids(cell.gripper, cell.gripper.stroke);
  arm.tcp_box = Eigen::AlignedBox3d(cell.workspace_min, cell.workspace_max);
  const Eigen::Isometry3d camera_to_tcp =
      cell.flange_to_camera.inverse() * cell.mount.flange_to_tcp;

  std::string first_reason;
  for (double back : options.backs) {
    for (double roll : options.rolls) {
      const Eigen::Isometry3d camera = wanted * Eigen::Translation3d(0, 0, -back) *
                                       Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ());
      const IkResult ik =
          JointsForTcp(cell.model, cell.mount, camera * camera_to_tcp, options.home);
      std::string why = ik.reason;
      for (const Joints& q : ik.solutions) {
        const PathValidation check = ValidateJointPath(arm, scene, {q}, options.clearance);
        if (check.valid) {
          CameraView view;
          view.reached = true;
          view.joints = q;
          view.camera = TcpPose(cell.model, cell.mount, q) * camera_to_tcp.inverse();
          view.roll = roll;
          view.back = back;
          return view;
        }
        if (why.empty()) why = check.reason;
      }
      if (first_reason.empty()) first_reason = why;
    }
  }
  double farthest = 0.0;
  for (double back : options.backs) farthest = std::max(farthest, std::abs(back));
  double widest = 0.0;
  for (double roll : options.rolls) widest = std::max(widest, std::abs(roll));
  char text[96];
  std::snprintf(text, sizeof text, "no view within %.0f cm and %.0f° of roll is reachable",
                farthest * 100.0, widest * 180.0 / M_PI);
  CameraView view;
  view.reason = std::string(text) + " (the wanted one: " + first_reason + ")";
  return view;
}

std::function<execution::SensorView(const Eigen::Isometry3d&,
                                    const std::vector<Eigen::Isometry3d>&)>
WristCamera(const Cell& cell, std::vector<const stones::Stone*> stones, CameraViewOptions options) {
  return [cell, stones = std::move(stones), options = std::move(options)](
             const Eigen::Isometry3d& wanted, const std::vector<Eigen::Isometry3d>& priors) {
    std::vector<PlacedStone> placed;
    for (size_t i = 0; i < stones.size() && i < priors.size(); ++i) {
      placed.push_back({stones[i], priors[i]});
    }
    const CameraView reached = ReachCameraView(cell, wanted, CellScene(cell, placed), options);
    execution::SensorView view;
    view.camera = reached.reached ? reached.camera : wanted;
    if (reached.reached) {
      view.joints.assign(reached.joints.begin(), reached.joints.end());
    } else {
      view.refused = "the wrist camera's view: " + reached.reason;
    }
    return view;
  };
}

}  // namespace cairn::robot
