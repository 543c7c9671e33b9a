#include "engine/robot/gripper.h"

#include <cstdio>
#include <stdexcept>

namespace cairn::robot {

std::vector<FingerPlacement> FingerLayout(const Gripper& gripper) {
  if (gripper.kind == Gripper::Kind::kParallel)
    return {{"finger 1", +1, 0.0}, {"finger 2", -1, 0.0}};
  const double half = gripper.finger_spacing / 2;
  return {{"finger A", +1, 0.0}, {"finger B", -1, half}, {"finger C", -1, -half}};
}

std::vector<PlacedSolid> GripperSolids(const Gripper& gripper, double opening) {
  if (!(opening >= 0.0 && opening <= gripper.stroke)) {
    char message[128];
    std::snprintf(message, sizeof message, "gripper opening %g m is outside [0, %g]", opening,
                  gripper.stroke);
    throw std::invalid_argument(message);
  }
  std::vector<PlacedSolid> solids;
  PlacedSolid palm;
  palm.name = "palm";
  palm.solid = Solid::Box(gripper.palm_size);
  palm.pose.translation() =
      Eigen::Vector3d(0, 0, -gripper.finger_depth - gripper.palm_size.z() / 2);
  solids.push_back(palm);
  for (const FingerPlacement& finger : FingerLayout(gripper)) {
    PlacedSolid box;
    box.name = finger.name;
    box.solid = Solid::Box(
        Eigen::Vector3d(gripper.finger_thickness, gripper.finger_width, gripper.finger_depth));
    box.pose.translation() =
        Eigen::Vector3d(finger.side * (opening / 2 + gripper.finger_thickness / 2), finger.y,
                        -gripper.finger_depth / 2);
    solids.push_back(box);
  }
  return solids;
}

std::vector<PlacedSolid> PlaceSolids(std::vector<PlacedSolid> solids,
                                     const Eigen::Isometry3d& tcp_in_cell) {
  for (PlacedSolid& solid : solids) solid.pose = tcp_in_cell * solid.pose;
  return solids;
}

}  // namespace cairn::robot
