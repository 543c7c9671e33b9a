#pragma once

// The `--measure detect` sensor: the virtual RGB-D camera images the real
// scene (table, stones where they really are, RealSense-like noise) and the
// Section III detector estimates every stone's pose from the cloud alone.
//
// Header-only on purpose: libcairn_engine must not depend on
// libcairn_perception (which depends on it). Include this only from targets
// that link cairn_perception (the `cairn` tool, perception-linked tests).

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "engine/execution/measurement.h"
#include "engine/execution/reality_world.h"
#include "engine/perception/detector.h"
#include "engine/perception/shape_estimation.h"
#include "engine/perception/synthetic_scene.h"
#include "engine/perception/virtual_camera.h"
#include "engine/stones/stone.h"

namespace cairn::execution {

struct DetectorMeasurementOptions {
  perception::DetectorOptions detector;
  /// Where the detector keeps its prepared models (perception::PrepareOptions::cache;
  /// perception::DefaultModelCache gives a library's); empty: prepared every time.
  std::filesystem::path model_cache;
  /// Intrinsics and depth noise of the camera (its poses below).
  perception::SyntheticSceneOptions camera;
  /// The arm-mounted camera's viewpoints (T_RT · T_TC of Eq. 1 for each,
  /// optical frame in the world): one over the stacking site, and one over
  /// each column of table slots (aimed at its middle from this far behind and
  /// above it, m). Each view is detected on its own; a stone seen in several
  /// keeps the detection with the best fitness.
  Eigen::Isometry3d site_view =
      perception::LookAt({0.0, -0.40, 0.62}, {0.0, 0.0, 0.06}, Eigen::Vector3d::UnitZ());
  double table_view_back = 0.35;
  double table_view_height = 0.70;
  /// The eye-in-hand camera: given a wanted view and the stones' believed
  /// poses (index order), the view the arm-mounted camera really gets
  /// (robot::WristCamera). Empty: the camera is wherever it is asked to be.
  CameraPlacement place_camera;
};

class DetectorMeasurement : public SceneMeasurement {
 public:
  /// Adds every stone of `models` (its full mesh) as a detector model and
  /// prepares their descriptors once, through `options.model_cache` (the
  /// meshes are copied in; the cache's warnings are in preparation()).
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
    perception::PrepareOptions prepare;
    prepare.cache = options.model_cache;
    preparation_ = detector_.Prepare(prepare);
  }

  const perception::PreparationReport& preparation() const { return preparation_; }

  /// Images the table and estimates each unknown object's shape
  /// (perception::EstimateShape). An unknown object is the run's stone whose
  /// true centre of mass is nearest it, within kAssociation, among those no
  /// model explained: that names it (the twin's bookkeeping, as a person
  /// would label a new stone); its shape and pose come from the cloud alone.
  /// Seen in several views, the estimate from the most points is kept.
  std::vector<EstimatedStone> Survey(const RealityWorld& reality, std::uint64_t seed) override {
    estimated_.clear();
    std::vector<const stones::Stone*> stones;
    std::vector<Eigen::Isometry3d> true_poses;
    for (int i = 0; i < reality.stone_count(); ++i) {
      stones.push_back(&reality.stone(i));
      true_poses.push_back(reality.TrueMeshPose(i));
    }
    std::vector<bool> recognised(stones.size(), false);
    struct Seen {
      perception::ShapeEstimate shape;
      Eigen::Isometry3d pose;  // world
    };
    std::map<int, Seen> best;
    int view_index = 0;
    for (const Eigen::Isometry3d& view : WantedViews(reality)) {
      perception::SyntheticSceneOptions camera = options_.camera;
      camera.seed = seed * 2 + static_cast<std::uint64_t>(view_index++);
      const perception::DetectionResult result =
          detector_.Detect(perception::RenderScene(stones, true_poses, view, camera).cloud);
      for (const perception::Detection& d : result.detections)
        for (std::size_t i = 0; i < stones.size(); ++i)
          recognised[i] = recognised[i] || stones[i]->id == d.stone_id;
      for (const perception::UnknownObject& unknown : result.unknowns) {
        if (!unknown.shape.valid) continue;
        const Eigen::Isometry3d pose = view * unknown.shape.pose;
        int nearest = -1;
        double distance = kAssociation;
        for (int i = 0; i < reality.stone_count(); ++i) {
          const double d = (reality.TrueCenterOfMass(i) - pose.translation()).norm();
          if (d < distance) nearest = i, distance = d;
        }
        if (nearest < 0) continue;
        auto it = best.find(nearest);
        if (it == best.end() || it->second.shape.points < unknown.shape.points)
          best[nearest] = Seen{unknown.shape, pose};
      }
    }
    std::vector<EstimatedStone> out;
    for (const auto& [index, seen] : best) {
      if (recognised[static_cast<size_t>(index)]) continue;  // known after all, in another view
      auto stone = std::make_shared<stones::Stone>(perception::MakeEstimatedStone(
          stones[static_cast<size_t>(index)]->id, seen.shape, stones::Stone{}.density,
          "the twin's survey of the table"));
      estimated_[index] = seen.pose;
      out.push_back(EstimatedStone{index, std::move(stone), seen.pose});
    }
    return out;
  }

  std::string name() const override { return "detect"; }
  CameraPlacement SwapCameraPlacement(CameraPlacement placement) override {
    std::swap(options_.place_camera, placement);
    return placement;
  }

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
    const std::vector<Eigen::Isometry3d> views = WantedViews(reality);

    MeasuredScene scene;
    for (int i = 0; i < reality.stone_count(); ++i) {
      MeasuredStone stone;
      stone.index = i;
      stone.id = stones[static_cast<size_t>(i)]->id;
      stone.mesh_pose = priors[static_cast<size_t>(i)];
      scene.stones.push_back(stone);
    }
    int view_index = 0;
    for (const Eigen::Isometry3d& wanted : views) {
      SensorView taken;
      taken.camera = wanted;
      if (options_.place_camera) taken = options_.place_camera(wanted, priors);
      scene.views.push_back(taken);
      const Eigen::Isometry3d& view = taken.camera;
      perception::SyntheticSceneOptions camera = options_.camera;
      camera.seed = seed * 2 + static_cast<std::uint64_t>(view_index++);
      if (!taken.refused.empty()) continue;
      const perception::SyntheticScene image =
          perception::RenderScene(stones, true_poses, view, camera);
      const perception::DetectionResult result = detector_.Detect(image.cloud);
      for (const perception::Detection& d : result.detections) {
        for (MeasuredStone& stone : scene.stones) {
          if (d.stone_id != stone.id || (stone.found && stone.score >= d.fitness)) continue;
          stone.found = true;
          stone.mesh_pose = view * d.pose;  // T_WC · T_CO (Eq. 1)
          stone.score = d.fitness;
        }
      }
      // An estimated stone is seen again where an unknown object lies at its
      // estimate's place: it has not moved, and keeps the estimate's pose.
      // (Once moved it is not tracked: its shape is too rough for the pose
      // the detector gives known stones, so it keeps the pose it was placed at.)
      for (const perception::UnknownObject& unknown : result.unknowns) {
        if (!unknown.shape.valid) continue;
        const Eigen::Vector3d at = view * unknown.shape.pose.translation();
        for (const auto& [index, seen] : estimated_) {
          MeasuredStone& stone = scene.stones[static_cast<size_t>(index)];
          if (stone.found || (at - seen.translation()).norm() > kStillThere) continue;
          stone.found = true;
          stone.mesh_pose = seen;
          stone.score = 0.0;  // no model to score against
        }
      }
    }
    for (const MeasuredStone& stone : scene.stones) scene.missed += stone.found ? 0 : 1;
    scene.time_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    return scene;
  }

 private:
  /// An unknown object this near (m, centroid to centre of mass) is the stone.
  static constexpr double kAssociation = 0.04;
  /// An estimated stone whose unknown object is this near its estimate (m) has not moved.
  static constexpr double kStillThere = 0.02;

  /// The views a measurement asks for: one over the site, one over each
  /// column of table slots.
  std::vector<Eigen::Isometry3d> WantedViews(const RealityWorld& reality) const {
    // One table view per column of slots (the stones lie in a grid beyond the site).
    std::vector<Eigen::Isometry3d> views{options_.site_view};
    std::vector<std::pair<double, std::vector<double>>> columns;  // x → slot ys
    for (int i = 0; i < reality.stone_count(); ++i) {
      const Eigen::Vector2d slot = reality.TableSlot(i);
      auto column = std::find_if(columns.begin(), columns.end(), [&](const auto& c) {
        return std::abs(c.first - slot.x()) < 0.02;
      });
      if (column == columns.end()) column = columns.insert(columns.end(), {slot.x(), {}});
      column->second.push_back(slot.y());
    }
    for (const auto& [x, ys] : columns) {
      const double y =
          0.5 * (*std::min_element(ys.begin(), ys.end()) + *std::max_element(ys.begin(), ys.end()));
      views.push_back(
          perception::LookAt({x, y - options_.table_view_back, options_.table_view_height},
                             {x, y, 0.0}, Eigen::Vector3d::UnitZ()));
    }

    return views;
  }

  DetectorMeasurementOptions options_;
  std::map<int, Eigen::Isometry3d> estimated_;  ///< run index → the estimate's pose (Survey)
  perception::Detector detector_;
  perception::PreparationReport preparation_;
};

}  // namespace cairn::execution
