#pragma once

// The object detection of the paper's Section III (Furrer et al. 2017), on
// PCL: keypoints → local descriptors → kd-tree matching in descriptor space →
// geometric-consistency grouping → the b best hypotheses refined with ICP →
// verification by the model's inlier ratio → the best ICP score wins.
// For speed the scene is segmented first (table plane, Euclidean clusters)
// and each segment is matched against every model, whose keypoints and
// descriptors are computed once (Prepare) and reused for every scene.
// Plain Eigen interface; PCL lives in detector.cc.

#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "engine/geometry/triangle_mesh.h"
#include "engine/perception/point_cloud.h"
#include "engine/perception/segmentation.h"
#include "engine/perception/shape_estimation.h"
#include "engine/perception/virtual_camera.h"

namespace cairn::perception {

enum class KeypointMethod {
  kVoxel,  ///< uniform subsampling of the surface on a voxel grid
  kIss,    ///< Intrinsic Shape Signatures (Zhong 2009; PCL's ISSKeypoint3D)
};

enum class DescriptorMethod {
  kFpfh,  ///< Fast Point Feature Histograms, 33 bins (Rusu 2009)
  kShot,  ///< Signature of Histograms of OrienTations, 352 bins (Tombari 2010)
  kRops,  ///< Rotational Projection Statistics, 135 bins (Guo 2013); needs a triangulation
};

/// "voxel" / "iss", "fpfh" / "shot" / "rops". @throws cairn::InputError for other names.
KeypointMethod ParseKeypointMethod(const std::string& name);
DescriptorMethod ParseDescriptorMethod(const std::string& name);
const char* ToString(KeypointMethod method);
const char* ToString(DescriptorMethod method);

struct DetectorOptions {
  KeypointMethod keypoints = KeypointMethod::kVoxel;
  DescriptorMethod descriptor = DescriptorMethod::kFpfh;
  SegmentationOptions
      segmentation;  ///< its voxel_size is the working resolution of scene and models

  double normal_radius = 0.012;   ///< normal estimation, m
  double keypoint_voxel = 0.010;  ///< kVoxel: scene keypoint spacing, m
  /// kVoxel: model keypoint spacing, m; 0 = every point at the working
  /// resolution. Dense model keypoints put a model keypoint within half a
  /// voxel of wherever a scene keypoint falls, which descriptors need.
  double model_keypoint_voxel = 0.0;
  /// Model descriptors from this many rendered views of the model's mesh
  /// (directions spread evenly over the sphere, the virtual camera at
  /// `view_distance` as `sensor` sees them), so that they see what a scene
  /// keypoint sees: one side of the stone, its silhouette, the sensor's
  /// noise. 0, or a model added as a point cloud: descriptors of the whole
  /// surface (each support sphere then holds back-side points the scene
  /// never shows, which on the benchmark left 3–18 % of a true model's
  /// correspondences right).
  int model_views = 14;
  double view_distance = 0.8;  ///< m; the synthetic scenes' camera is ~0.8 m from the table
  /// The camera the scenes come from: model views are rendered at its focal
  /// length with its noise, so that model and scene descriptors see the
  /// same sampling (a Kinect-like time-of-flight camera samples a surface
  /// at 60 % of a D435's density, and its noise differs).
  SensorModel sensor = SensorPreset("d435");
  double iss_salient_radius = 0.025;  ///< kIss, m (≈ 5 voxels)
  double iss_non_max_radius = 0.015;  ///< kIss, m
  double descriptor_radius = 0.025;   ///< support of FPFH / SHOT / RoPS, m
  int neighbours = 12;                ///< descriptor-space nearest neighbours per scene keypoint
  int candidate_models = 24;  ///< models per segment that go on to grouping, by descriptor votes
  int max_correspondences = 200;  ///< per model and segment, the closest in descriptor space

  double gc_size = 0.008;     ///< geometric-consistency tolerance, m
  int gc_threshold = 5;       ///< minimum correspondences of a consistent group
  int groups_per_model = 0;   ///< largest consistent groups per model and segment kept (0: all)
  int voted_models_kept = 3;  ///< the most-voted models' best transforms always get a quick ICP
  int coarse_hypotheses = 8;  ///< grouping's best transforms per segment given a quick ICP
  int hypotheses = 3;         ///< b: best of those refined with full ICP and verified

  int quick_icp_iterations = 24;    ///< per coarse hypothesis, on ~200 segment points
  int icp_iterations = 45;          ///< per refined hypothesis, on ~400 segment points
  double icp_max_distance = 0.015;  ///< first ICP stage; then half and 0.3 of it, m
  double inlier_distance = 0.004;   ///< a point is explained within this distance, m
  double min_inlier_ratio = 0.20;   ///< verification: share of model points explained (paper: 20 %)
  double min_fitness = 0.80;        ///< share of the scene points in the model's box it explains
  /// Weak on both counts: a hypothesis whose inlier ratio is below
  /// `marginal_ratio` × min_inlier_ratio *and* whose fitness is below
  /// `marginal_fitness` is rejected. With stones in view that have no model
  /// (unscanned ones), a wrong model laid on one of them passed each bound
  /// alone at its edge (inlier ratios 0.22 and 0.26, fitness 0.83 and 0.88:
  /// 2 false positives in 40 scenes); every right detection on the bench
  /// had an inlier ratio ≥ 0.36 or a fitness ≥ 0.97.
  double marginal_ratio = 1.5;
  double marginal_fitness = 0.90;
  /// Inlier RMSE above this rejects a hypothesis, m, for the D435. Its
  /// axial noise is σ = 0.0026·z²: 1.7–2.1 mm at the 0.8–0.9 m of the
  /// scenes' far stones, where right poses measured 2.02 mm (2 mm rejected
  /// them). Another `sensor` shifts the bound by the difference of its
  /// axial σ at 0.9 m from the D435's (the time-of-flight preset: 2.06 mm,
  /// which rejected its one false positive at 2.16 mm), never below half of
  /// it (a noiseless sensor still sees the scans' own error).
  double max_rmse = 0.0025;
  /// Free space (organized scenes): a model point more than this in front of
  /// the surface the camera saw at its pixel is one the camera saw through, m.
  double free_space_margin = 0.010;
  /// Above this share of such points a hypothesis is rejected: a wrong model
  /// laid on part of a stone sticks out where the camera saw the table.
  double max_free_space_violation = 0.10;

  /// Unscanned stones: a segment no model explains, of at least
  /// `unknown_shape.min_points` points, is reported as an unknown object
  /// with its shape estimated (shape_estimation.h). A segment whose points
  /// lie mostly (more than half) within `unknown_explained_distance` of a
  /// stone just found is a fragment of that stone, not an object.
  bool report_unknown = true;
  double unknown_explained_distance = 0.012;
  ShapeEstimationOptions unknown_shape;

  int threads = 2;  ///< OpenMP threads for normals and descriptors
  std::uint64_t seed = 1;
  bool log = false;  ///< print each stage's candidates to stderr (diagnostics)
};

/// One detected stone, Open3D's registration-result style.
struct Detection {
  std::string stone_id;
  /// T_CO: the stone's mesh-file frame in the scene cloud's frame (metres).
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  double fitness = 0.0;       ///< share of the segment's points within inlier_distance of the model
  double inlier_rmse = 0.0;   ///< RMS distance of those inliers, m
  double inlier_ratio = 0.0;  ///< share of the model's points within inlier_distance of the scene
  double free_space_violation = 0.0;  ///< share of the model's points the camera saw through
  int segment = -1;                   ///< index of the scene segment it was found in
};

/// Time spent per stage of one Detect call, seconds.
struct DetectionTimings {
  double segmentation = 0.0;
  double features = 0.0;
  double matching = 0.0;    ///< descriptor matching + geometric consistency
  double refinement = 0.0;  ///< ICP + verification
  double unknowns = 0.0;    ///< shape estimation of the unknown objects
  double total = 0.0;
};

/// A segment that matches no model: a stone that was never scanned, or one
/// the detector missed.
struct UnknownObject {
  int segment = -1;                     ///< as Detection::segment
  std::vector<Eigen::Vector3f> points;  ///< its points in the scene frame, working resolution
  ShapeEstimate shape;                  ///< valid = false: too little seen (see its refusal)
};

struct DetectionResult {
  std::vector<Detection> detections;  ///< best first; each stone at most once
  /// Segments no model explains (options.report_unknown), largest first.
  std::vector<UnknownObject> unknowns;
  PlaneFit table;  ///< the table plane in the scene frame (its inliers not kept)
  DetectionTimings timings;
  int segments = 0;
};

/// Where Prepare keeps the prepared models, and who hears of its progress.
struct PrepareOptions {
  /// A folder of prepared models (keypoints, descriptors, the surfaces ICP
  /// and verification use), one file per model in a subfolder per
  /// preparation key (the options that shape them), created when missing.
  /// A model whose file there was made from the same input with the same
  /// options is read instead of prepared; any other is prepared and its file
  /// (re)written atomically. Empty: no cache.
  std::filesystem::path cache;
  /// Called after each model with (models done, models in all, its id).
  std::function<void(int done, int total, const std::string& id)> progress;
};

/// What Prepare did, with its cost.
struct PreparationReport {
  int models = 0;    ///< models in the detector
  int loaded = 0;    ///< read from the cache
  int prepared = 0;  ///< prepared now
  int written = 0;   ///< cache files written
  /// A cache file that is corrupt or not a Cairn model ("model cache 'PATH'
  /// is corrupt (...); rebuilding it"), a cache that cannot be written.
  std::vector<std::string> warnings;
  double seconds = 0.0;  ///< the whole call
};

class Detector {
 public:
  explicit Detector(const DetectorOptions& options = {});
  ~Detector();
  Detector(Detector&&) noexcept;
  Detector& operator=(Detector&&) noexcept;

  /// Adds a model by its surface points in the model's (mesh-file) frame,
  /// with outward normals when known; `mesh`, when given, gives the normals'
  /// orientation. Models are processed lazily (or by Prepare).
  /// @throws std::invalid_argument for an empty cloud or a repeated id.
  void AddModel(const std::string& id, const PointCloud& surface_points);
  /// Adds a model sampled from the full mesh (uniform area-weighted
  /// sampling, at Prepare: a model read from the cache is never sampled).
  /// @throws std::invalid_argument for a mesh without faces or a repeated id.
  void AddModel(const std::string& id, const geometry::TriangleMesh& mesh);

  /// Computes every model's keypoints and descriptors now (else on the
  /// first Detect, without a cache), reading and writing `options.cache`.
  /// Prepared models are identical whether computed or read: the same scene
  /// gives the same detections. A cache that cannot be read or written is a
  /// warning in the report, never an error: the models are then prepared.
  /// @throws std::invalid_argument for a mesh model without area.
  PreparationReport Prepare(const PrepareOptions& options = {});
  /// The key of what shapes a prepared model besides its input (the
  /// detector's options that Prepare reads): the name of its cache subfolder.
  std::string PreparationKey() const;
  std::size_t model_count() const;
  const DetectorOptions& options() const;

  /// Finds the models in `scene` (a cloud in the camera frame, organized or
  /// not, NaN allowed). Thread-compatible: one Detect at a time per Detector.
  DetectionResult Detect(const PointCloud& scene);

  /// Diagnostics: the true poses (T_CO) of stones in the next scenes. With
  /// options.log the per-segment log then says, for each true stone, how
  /// much of the segment it covers, how many of its correspondences are
  /// geometrically right and how far its hypotheses are from the truth.
  /// Detection itself never reads them.
  void SetDiagnosticTruth(std::vector<std::pair<std::string, Eigen::Isometry3d>> truth);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cairn::perception
