// Shared helpers of the physics tests: boxes built the way stones are, rest
// heights per engine model, and motion measures.
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <memory>
#include <string>

#include "engine/physics/world.h"
#include "tests/planning/test_stones.h"

namespace cairn::physics::testing {

/// How a test box enters a world: as a stone (a StoneBodyModel of a box
/// mesh, the way every stone is built) or as a primitive from AddBox.
enum class BoxKind { kStone, kPrimitive };

inline const char* BoxKindName(BoxKind kind) {
  return kind == BoxKind::kStone ? "stone" : "primitive";
}

/// How far a body's collision shape reaches beyond its geometry: stone hulls
/// are inflated by the collision margin in both engines, boxes are exact.
inline double Inflation(BoxKind kind, const WorldOptions& options) {
  return kind == BoxKind::kStone ? options.collision_margin : 0.0;
}

/// Density of limestone (kg/m³), so a 10 × 10 × 4 cm box weighs ~1 kg.
inline constexpr double kLimestoneDensity = 2600.0;

/// Adds a box of `size` (m) whose centre frame is at `pose`, as `kind`.
inline BodyId AddTestBox(RigidWorld& world, BoxKind kind, const Eigen::Vector3d& size,
                         const Eigen::Isometry3d& pose, const Material& material = {}) {
  if (kind == BoxKind::kPrimitive) {
    return world.AddBox(size / 2.0, size.prod() * kLimestoneDensity, pose, material);
  }
  const stones::Stone stone = cairn::testing::MakeBoxStone("box", size);
  return world.AddStone(StoneBodyModel::FromStone(stone, world.options().collision_margin), pose,
                        material);
}

/// A pose at (x, y, z) turned by `angle` (rad) about `axis`.
inline Eigen::Isometry3d PoseAt(const Eigen::Vector3d& position, double angle = 0.0,
                                const Eigen::Vector3d& axis = Eigen::Vector3d::UnitZ()) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
  pose.translation() = position;
  return pose;
}

/// Rotation angle (degrees) between two poses.
inline double TurnDegrees(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle() * 180.0 / M_PI;
}

/// Distance (m) between two poses' origins.
inline double Moved(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.translation() - b.translation()).norm();
}

/// Steps for `seconds` of simulated time.
inline int StepsFor(const RigidWorld& world, double seconds) {
  return static_cast<int>(std::lround(seconds / world.options().time_step));
}

}  // namespace cairn::physics::testing
