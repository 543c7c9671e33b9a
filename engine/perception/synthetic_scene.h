#pragma once

// Synthetic RGB-D scenes for tests and benchmarks: stones dropped at random
// onto a table with Bullet, left to settle, and imaged by the virtual camera.

#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "engine/perception/point_cloud.h"
#include "engine/perception/virtual_camera.h"
#include "engine/stones/stone.h"

namespace cairn::perception {

struct SyntheticSceneOptions {
  int stones = 5;  ///< how many distinct stones of the library to drop
  std::uint64_t seed = 1;
  /// Stones are dropped over this rectangle of the table (centred at the
  /// world origin, metres), at least `min_separation` apart (centre to centre
  /// in xy, relaxed when they do not fit).
  Eigen::Vector2d drop_area{0.40, 0.30};
  double min_separation = 0.16;
  double drop_height = 0.03;    ///< lowest point above the table (or the stones dropped before), m
  double settle_seconds = 3.0;  ///< simulated time allowed to come to rest
  bool settle = true;           ///< false: lay each stone's lowest point on the table, no physics
  /// Camera: RealSense-like, `camera_height` above the table, looking at the
  /// table centre from `camera_back` behind it (≈ 60° down from horizontal).
  CameraIntrinsics intrinsics = CameraIntrinsics::RealSenseD435();
  double camera_height = 0.70;
  double camera_back = 0.38;
  DepthNoiseModel noise;
  Eigen::Vector2d table_size{1.6, 1.2};
};

/// Where one stone of the scene came to rest.
struct SceneStone {
  std::string id;
  Eigen::Isometry3d pose_world = Eigen::Isometry3d::Identity();  ///< mesh-file frame in the world
  Eigen::Isometry3d pose_camera =
      Eigen::Isometry3d::Identity();  ///< the same in the camera frame (T_CO)
  int visible_pixels = 0;             ///< pixels of the noiseless depth image showing this stone
  double visible_share = 0.0;  ///< visible_pixels / pixels it would cover alone in the same view
};

struct SyntheticScene {
  PointCloud cloud;  ///< organized, camera frame, NaN where no return
  Eigen::Isometry3d camera_pose =
      Eigen::Isometry3d::Identity();  ///< camera optical frame in the world
  CameraIntrinsics intrinsics;
  std::vector<SceneStone> stones;
};

/// Drops `options.stones` stones chosen at random (distinct) from `library`,
/// settles them with Bullet (physics::World), renders the noisy cloud.
/// Refused stones are never chosen.
/// @throws std::invalid_argument when the library has fewer usable stones
///         than asked for, or options are out of range.
SyntheticScene SynthesizeScene(const std::vector<stones::Stone>& library,
                               const SyntheticSceneOptions& options);

/// Renders given stones at given world poses from `camera_pose` with a table
/// at z = 0 (no physics). Used by SynthesizeScene and by tests with exact poses.
SyntheticScene RenderScene(const std::vector<const stones::Stone*>& stones,
                           const std::vector<Eigen::Isometry3d>& world_poses,
                           const Eigen::Isometry3d& camera_pose,
                           const SyntheticSceneOptions& options);

/// The default camera of SynthesizeScene.
Eigen::Isometry3d DefaultCameraPose(const SyntheticSceneOptions& options);

/// The scene's ground truth as JSON: camera pose and intrinsics, and per
/// stone its id, poses (world and camera, {"position","quaternion"}) and
/// visibility.
std::string SceneTruthToJson(const SyntheticScene& scene);

}  // namespace cairn::perception
