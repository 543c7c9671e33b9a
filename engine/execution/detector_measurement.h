#pragma once

// The `--measure detect` sensor: the virtual RGB-D camera images the real
// scene (table, stones where they really are, RealSense-like noise) and the
// Section III detector estimates every stone's pose from the cloud alone.
//
// Header-only on purpose: libcairn_engine must not depend on
// libcairn_perception (which depends on it). Include this only from targets
// that link cairn_perception (the `cairn` tool, perception-linked tests).

#include <chrono>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "engine/execution/measurement.h"
#include "engine/execution/reality_world.h"
#include "engine/perception/detector.h"
#include "engine/perception/synthetic_scene.h"
#include "engine/perception/virtual_camera.h"
#include "engine/stones/stone.h"

namespace cairn::execution {

struct DetectorMeasurementOptions {
  perception::DetectorOptions detector;
  /// Intrinsics and depth noise of the camera (its pose is `camera_pose`).
  perception::SyntheticSceneOptions camera;
  /// A fixed camera over the workspace, optical frame in the world: behind
  /// the stacking site, seeing the site and the table stones.
  Eigen::Isometry3d camera_pose =
      perception::LookAt({0.0, -0.42, 0.78}, {0.0, 0.17, 0.08}, Eigen::Vector3d::UnitZ());
};

class DetectorMeasurement : public SceneMeasurement {
 public:
  /// Adds every stone of `models` (its full mesh) as a detector model and
  /// prepares their descriptors once; they must outlive nothing (copied in).
  /// @throws std::invalid_argument for an empty list or a stone without mesh.
  DetectorMeasurement(const std::vector<const stones::Stone*>& models,
                      const DetectorMeasurementOptions& options = {})
      : options_(options), detector_(options.detector) {
    if (models.empty()) throw std::invalid_argument("DetectorMeasurement: no models");
    for (const stones::Stone* stone : models) {
      if (stone == nullptr || stone->mesh.faces.empty()) {
        throw std::invalid_argument("DetectorMeasurement: a model stone has no mesh");
      }
      detector_.AddModel(stone->id, stone->mesh);
    }
    detector_.Prepare();
  }

  std::string name() const override { return "detect"; }

  MeasuredScene Measure(const RealityWorld& reality, const std::vector<Eigen::Isometry3d>& priors,
                        std::uint64_t seed) override {
    if (priors.size() != static_cast<size_t>(reality.stone_count())) {
      throw std::invalid_argument("DetectorMeasurement: one prior per stone needed");
    }
    const auto started = std::chrono::steady_clock::now();
    // The camera images reality; from here on only the cloud is used.
    std::vector<const stones::Stone*> stones;
    std::vector<Eigen::Isometry3d> true_poses;
    for (int i = 0; i < reality.stone_count(); ++i) {
      stones.push_back(&reality.stone(i));
      true_poses.push_back(reality.TrueMeshPose(i));
    }
    perception::SyntheticSceneOptions camera = options_.camera;
    camera.seed = seed;
    const perception::SyntheticScene image =
        perception::RenderScene(stones, true_poses, options_.camera_pose, camera);
    const perception::DetectionResult result = detector_.Detect(image.cloud);

    MeasuredScene scene;
    for (int i = 0; i < reality.stone_count(); ++i) {
      MeasuredStone stone;
      stone.index = i;
      stone.id = stones[static_cast<size_t>(i)]->id;
      stone.mesh_pose = priors[static_cast<size_t>(i)];
      for (const perception::Detection& d : result.detections) {
        if (d.stone_id != stone.id) continue;
        stone.found = true;
        stone.mesh_pose = options_.camera_pose * d.pose;  // T_WC · T_CO (Eq. 1, fixed camera)
        stone.score = d.fitness;
      }
      if (!stone.found) ++scene.missed;
      scene.stones.push_back(stone);
    }
    scene.time_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    return scene;
  }

 private:
  DetectorMeasurementOptions options_;
  perception::Detector detector_;
};

}  // namespace cairn::execution
