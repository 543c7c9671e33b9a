#include "engine/perception/detection_benchmark.h"

#include <algorithm>
#include <cmath>
#include <map>

namespace cairn::perception {

PoseError ComparePoses(const Eigen::Isometry3d& estimate, const Eigen::Isometry3d& truth,
                       const Eigen::Vector3d& centroid) {
  PoseError error;
  const Eigen::AngleAxisd delta(estimate.linear().transpose() * truth.linear());
  error.rotation_deg = std::abs(delta.angle()) * 180.0 / M_PI;
  error.translation_m = (estimate * centroid - truth * centroid).norm();
  error.origin_translation_m = (estimate.translation() - truth.translation()).norm();
  return error;
}

SceneScore ScoreScene(const SyntheticScene& scene, const std::vector<Detection>& detections,
                      const std::vector<stones::Stone>& stones, const ScoreOptions& options) {
  std::map<std::string, Eigen::Vector3d> centroids;
  for (const auto& stone : stones) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& v : stone.mesh.vertices) c += v;
    if (!stone.mesh.vertices.empty()) c /= static_cast<double>(stone.mesh.vertices.size());
    centroids[stone.id] = c;
  }
  SceneScore score;
  for (const auto& truth : scene.stones) {
    if (truth.visible_share >= options.min_visible_share &&
        truth.visible_pixels >= options.min_visible_pixels)
      ++score.expected;
  }
  for (const auto& detection : detections) {
    const SceneStone* truth = nullptr;
    for (const auto& s : scene.stones) {
      if (s.id == detection.stone_id) truth = &s;
    }
    if (!truth) {
      ++score.false_positives;
      continue;
    }
    const auto c = centroids.find(truth->id);
    const PoseError error =
        ComparePoses(detection.pose, truth->pose_camera,
                     c == centroids.end() ? Eigen::Vector3d::Zero() : c->second);
    if (error.translation_m > options.max_translation ||
        error.rotation_deg > options.max_rotation_deg) {
      ++score.false_positives;
      continue;
    }
    const bool expected = truth->visible_share >= options.min_visible_share &&
                          truth->visible_pixels >= options.min_visible_pixels;
    if (expected)
      ++score.found;
    else
      ++score.unexpected_found;
    score.errors.push_back(error);
  }
  return score;
}

double Median(std::vector<double> values) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const std::size_t n = values.size();
  return n % 2 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

BenchmarkSummary Summarize(const std::string& method, const std::vector<SceneScore>& scores,
                           double preparation_seconds) {
  BenchmarkSummary summary;
  summary.method = method;
  summary.scenes = static_cast<int>(scores.size());
  summary.preparation_seconds = preparation_seconds;
  std::vector<double> rotation, translation, origin, seconds;
  for (const auto& s : scores) {
    summary.expected += s.expected;
    summary.found += s.found;
    summary.false_positives += s.false_positives;
    seconds.push_back(s.seconds);
    summary.max_seconds = std::max(summary.max_seconds, s.seconds);
    for (const auto& e : s.errors) {
      rotation.push_back(e.rotation_deg);
      translation.push_back(e.translation_m);
      origin.push_back(e.origin_translation_m);
    }
  }
  summary.recall =
      summary.expected > 0 ? static_cast<double>(summary.found) / summary.expected : 1.0;
  summary.median_rotation_deg = Median(rotation);
  summary.median_translation_m = Median(translation);
  summary.median_origin_translation_m = Median(origin);
  summary.median_seconds = Median(seconds);
  return summary;
}

}  // namespace cairn::perception
