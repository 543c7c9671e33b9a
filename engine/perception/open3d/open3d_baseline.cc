#include "engine/perception/open3d/open3d_baseline.h"

#include <open3d/geometry/KDTreeSearchParam.h>
#include <open3d/geometry/PointCloud.h>
#include <open3d/pipelines/registration/CorrespondenceChecker.h>
#include <open3d/pipelines/registration/Feature.h>
#include <open3d/pipelines/registration/Registration.h>
#include <open3d/pipelines/registration/TransformationEstimation.h>
#include <open3d/utility/Logging.h>
#include <open3d/utility/Random.h>

#include <algorithm>

#include "engine/perception/model_cloud.h"
#include "engine/perception/segmentation.h"

namespace cairn::perception {

namespace reg = open3d::pipelines::registration;

struct Open3dBaseline::Impl {
  struct Model {
    std::string id;
    std::shared_ptr<open3d::geometry::PointCloud> cloud;
    std::shared_ptr<reg::Feature> fpfh;
  };
  Open3dBaselineOptions options;
  std::vector<Model> models;

  // The tutorial's recipe: normals at 2 voxels, FPFH at 5 voxels.
  void Prepare(open3d::geometry::PointCloud& cloud, std::shared_ptr<reg::Feature>* fpfh) const {
    const double v = options.voxel_size;
    cloud.EstimateNormals(open3d::geometry::KDTreeSearchParamHybrid(2 * v, 30));
    *fpfh = reg::ComputeFPFHFeature(cloud, open3d::geometry::KDTreeSearchParamHybrid(5 * v, 100));
  }
};

Open3dBaseline::Open3dBaseline(const stones::StoneLibrary& library,
                               const Open3dBaselineOptions& options)
    : impl_(std::make_unique<Impl>()) {
  impl_->options = options;
  open3d::utility::SetVerbosityLevel(open3d::utility::VerbosityLevel::Error);
  for (const auto& stone : library.stones()) {
    if (stone.status == stones::StoneStatus::kRefused || stone.mesh.empty()) continue;
    const PointCloud surface = VoxelDownsample(
        SampleSurfaceWithSpacing(stone.mesh, options.voxel_size * 0.3, 1), options.voxel_size);
    Impl::Model model;
    model.id = stone.id;
    model.cloud = std::make_shared<open3d::geometry::PointCloud>();
    for (const auto& p : surface.points) model.cloud->points_.push_back(p.cast<double>());
    impl_->Prepare(*model.cloud, &model.fpfh);
    // Turn normals outward (Open3D orients them arbitrarily).
    model.cloud->OrientNormalsConsistentTangentPlane(10);
    impl_->models.push_back(std::move(model));
  }
}

Open3dBaseline::~Open3dBaseline() = default;

std::vector<Detection> Open3dBaseline::Detect(const PointCloud& scene) {
  const auto& options = impl_->options;
  open3d::utility::random::Seed(options.seed);
  const SceneSegments segments =
      SegmentScene(scene, options.segmentation, static_cast<std::uint64_t>(options.seed));
  const double v = options.voxel_size;
  struct Candidate {
    int model;
    int segment;
    reg::RegistrationResult result;
  };
  std::vector<Candidate> candidates;
  for (std::size_t s = 0; s < segments.clusters.size(); ++s) {
    open3d::geometry::PointCloud target;
    for (int i : segments.clusters[s])
      target.points_.push_back(segments.objects.points[i].cast<double>());
    std::shared_ptr<reg::Feature> target_fpfh;
    impl_->Prepare(target, &target_fpfh);
    target.OrientNormalsTowardsCameraLocation(scene.sensor_pose.translation());
    for (std::size_t m = 0; m < impl_->models.size(); ++m) {
      const auto& model = impl_->models[m];
      reg::CorrespondenceCheckerBasedOnEdgeLength edge(0.9);
      reg::CorrespondenceCheckerBasedOnDistance distance(1.5 * v);
      const reg::RegistrationResult coarse = reg::RegistrationRANSACBasedOnFeatureMatching(
          *model.cloud, target, *model.fpfh, *target_fpfh, /*mutual_filter=*/true, 1.5 * v,
          reg::TransformationEstimationPointToPoint(false), 3, {edge, distance},
          reg::RANSACConvergenceCriteria(options.ransac_iterations, options.ransac_confidence));
      const reg::RegistrationResult fine = reg::RegistrationICP(
          *model.cloud, target, 1.5 * v, coarse.transformation_,
          reg::TransformationEstimationPointToPlane(), reg::ICPConvergenceCriteria(1e-6, 1e-6, 30));
      candidates.push_back({static_cast<int>(m), static_cast<int>(s), fine});
    }
  }
  // Best fitness first; each model and each segment at most once.
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const Candidate& a, const Candidate& b) {
                     return a.result.fitness_ != b.result.fitness_
                                ? a.result.fitness_ > b.result.fitness_
                                : a.result.inlier_rmse_ < b.result.inlier_rmse_;
                   });
  std::vector<bool> model_used(impl_->models.size(), false),
      segment_used(segments.clusters.size(), false);
  std::vector<Detection> detections;
  for (const Candidate& c : candidates) {
    if (c.result.fitness_ < options.min_fitness) break;
    if (model_used[c.model] || segment_used[c.segment]) continue;
    model_used[c.model] = segment_used[c.segment] = true;
    Detection d;
    d.stone_id = impl_->models[c.model].id;
    d.pose.matrix() = c.result.transformation_;
    d.fitness = c.result.fitness_;
    d.inlier_rmse = c.result.inlier_rmse_;
    d.inlier_ratio = c.result.fitness_;
    d.segment = c.segment;
    detections.push_back(d);
  }
  return detections;
}

}  // namespace cairn::perception
