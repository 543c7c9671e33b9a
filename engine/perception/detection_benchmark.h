#pragma once

// Scoring detections against a synthetic scene's ground truth, and the
// seeded benchmark behind `cairn bench detect`.

#include <functional>
#include <string>
#include <vector>

#include "engine/perception/detector.h"
#include "engine/perception/synthetic_scene.h"
#include "engine/stones/stone.h"

namespace cairn::perception {

/// Error of an estimated pose of a stone's mesh-file frame against the truth.
struct PoseError {
  double rotation_deg = 0.0;  ///< angle of R_estimateᵀ·R_truth
  /// Distance between where the two poses put the stone's centroid, m. The
  /// scanned meshes' file origins lie up to ~0.7 m from the stones, where a
  /// rotation error of 0.1° already moves the origin by 1 mm; the centroid is
  /// what a grasp or a placement depends on.
  double translation_m = 0.0;
  double origin_translation_m = 0.0;  ///< distance between the mesh-file origins, m
};

PoseError ComparePoses(const Eigen::Isometry3d& estimate, const Eigen::Isometry3d& truth,
                       const Eigen::Vector3d& centroid);

/// Which detections match which stones of one scene.
struct SceneScore {
  int expected = 0;  ///< stones of the truth that count (visible enough)
  int found = 0;     ///< expected stones detected with the right id and a pose within tolerance
  int false_positives = 0;   ///< detections with an id not in the scene, or a pose out of tolerance
  int unexpected_found = 0;  ///< correct detections of stones too hidden to be expected
  std::vector<PoseError> errors;  ///< of the correct detections
  double seconds = 0.0;
};

struct ScoreOptions {
  double min_visible_share = 0.25;  ///< a stone counts when at least this share of it is in view
  int min_visible_pixels = 400;
  double max_translation = 0.02;  ///< a detection within these bounds is correct, m
  double max_rotation_deg = 15.0;
};

/// Scores `detections` (poses in the camera frame) against `scene`.
/// `stones` must hold every stone of the scene (for its centroid).
SceneScore ScoreScene(const SyntheticScene& scene, const std::vector<Detection>& detections,
                      const std::vector<stones::Stone>& stones, const ScoreOptions& options = {});

/// How the unknown objects of one scene match its unscanned stones (those
/// whose models the detector was not given).
struct UnknownScore {
  int expected = 0;  ///< unscanned stones that count (visible as ScoreOptions says)
  int reported = 0;  ///< of those, reported as an unknown object with a shape estimate
  /// Unknown objects nearest a stone the detector has a model of (it missed it).
  int known_as_unknown = 0;
  /// Unknown objects with an estimate near no stone, or a second one for a stone.
  int false_unknowns = 0;
  std::vector<double> volume_ratios;    ///< estimate / true volume, of the reported
  std::vector<double> centroid_errors;  ///< m, estimate's centroid to the true one
  int bracketed = 0;  ///< reported whose [volume_low, volume_high] holds the true volume
};

/// Scores `unknowns` against `scene`: each unknown object with a valid
/// estimate goes to the stone whose centre of mass is nearest its centroid,
/// if within `max_offset` (m). `stones` must hold every stone of the scene.
UnknownScore ScoreUnknowns(const SyntheticScene& scene, const std::vector<UnknownObject>& unknowns,
                           const std::vector<std::string>& unscanned,
                           const std::vector<stones::Stone>& stones,
                           const ScoreOptions& options = {}, double max_offset = 0.03);

/// Totals over many scenes.
struct BenchmarkSummary {
  std::string method;
  int scenes = 0;
  int expected = 0;
  int found = 0;
  int false_positives = 0;
  double recall = 0.0;
  double median_rotation_deg = 0.0;
  double median_translation_m = 0.0;
  double median_origin_translation_m = 0.0;
  double median_seconds = 0.0;
  double max_seconds = 0.0;
  double preparation_seconds = 0.0;  ///< once per library (model features)
};

BenchmarkSummary Summarize(const std::string& method, const std::vector<SceneScore>& scores,
                           double preparation_seconds);

/// Median of `values` (0 for none).
double Median(std::vector<double> values);

}  // namespace cairn::perception
