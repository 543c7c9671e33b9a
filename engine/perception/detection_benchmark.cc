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

UnknownScore ScoreUnknowns(const SyntheticScene& scene, const std::vector<UnknownObject>& unknowns,
                           const std::vector<std::string>& unscanned,
                           const std::vector<stones::Stone>& stones, const ScoreOptions& options,
                           double max_offset) {
  auto is_unscanned = [&](const std::string& id) {
    return std::find(unscanned.begin(), unscanned.end(), id) != unscanned.end();
  };
  auto stone_of = [&](const std::string& id) -> const stones::Stone* {
    for (const auto& stone : stones)
      if (stone.id == id) return &stone;
    return nullptr;
  };
  UnknownScore score;
  std::vector<Eigen::Vector3d> centres;  // true centres of mass, camera frame
  for (const auto& truth : scene.stones) {
    const stones::Stone* stone = stone_of(truth.id);
    centres.push_back(truth.pose_camera *
                      (stone ? stone->mass.center_of_mass : Eigen::Vector3d::Zero()));
    if (is_unscanned(truth.id) && truth.visible_share >= options.min_visible_share &&
        truth.visible_pixels >= options.min_visible_pixels)
      ++score.expected;
  }
  std::vector<bool> taken(scene.stones.size(), false);
  for (const UnknownObject& unknown : unknowns) {
    if (!unknown.shape.valid) continue;
    const Eigen::Vector3d centroid = unknown.shape.pose.translation();
    int nearest = -1;
    for (std::size_t k = 0; k < centres.size(); ++k) {
      if (nearest < 0 || (centres[k] - centroid).norm() <
                             (centres[static_cast<std::size_t>(nearest)] - centroid).norm())
        nearest = static_cast<int>(k);
    }
    const std::size_t k = static_cast<std::size_t>(std::max(nearest, 0));
    if (nearest < 0 || (centres[k] - centroid).norm() > max_offset || taken[k]) {
      ++score.false_unknowns;
      continue;
    }
    taken[k] = true;
    const SceneStone& truth = scene.stones[k];
    if (!is_unscanned(truth.id)) {
      ++score.known_as_unknown;
      continue;
    }
    if (truth.visible_share >= options.min_visible_share &&
        truth.visible_pixels >= options.min_visible_pixels)
      ++score.reported;
    const stones::Stone* stone = stone_of(truth.id);
    const double volume = stone ? stone->mass.volume : 0.0;
    if (volume > 0.0) score.volume_ratios.push_back(unknown.shape.volume / volume);
    score.centroid_errors.push_back((centres[k] - centroid).norm());
    if (unknown.shape.volume_low <= volume && volume <= unknown.shape.volume_high)
      ++score.bracketed;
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
