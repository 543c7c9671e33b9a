#pragma once

// The baseline a user would otherwise pick: Open3D's global registration
// tutorial pipeline (voxel downsampling, FPFH, RANSAC on feature matches,
// point-to-plane ICP), run per scene segment against every model. Used by
// `cairn bench detect` only; Open3D stays inside open3d_baseline.cc.

#include <memory>
#include <vector>

#include "engine/perception/detector.h"
#include "engine/perception/point_cloud.h"
#include "engine/stones/stone_library.h"

namespace cairn::perception {

struct Open3dBaselineOptions {
  double voxel_size = 0.005;      ///< as Cairn's working resolution
  int ransac_iterations = 20000;  ///< Open3D's RANSACConvergenceCriteria
  double ransac_confidence = 0.99;
  /// A segment's best model is accepted when ICP's fitness (the share of
  /// model points with a scene point within 1.5 voxels, i.e. the model
  /// inlier ratio) reaches this — the paper's 20 % threshold.
  double min_fitness = 0.20;
  int seed = 1;
  SegmentationOptions segmentation;  ///< the same segments as Cairn's detector
};

class Open3dBaseline {
 public:
  Open3dBaseline(const stones::StoneLibrary& library, const Open3dBaselineOptions& options);
  ~Open3dBaseline();
  /// Detections as Cairn's (pose: mesh-file frame in the scene frame), each model at most once.
  std::vector<Detection> Detect(const PointCloud& scene);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cairn::perception
