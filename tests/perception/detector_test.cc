// The detection pipeline on real scanned stones (../shared/stones/scanned/clean),
// in synthetic noisy scenes settled with Bullet.
#include "engine/perception/detector.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <map>
#include <string>

#include "engine/perception/detection_benchmark.h"
#include "engine/perception/synthetic_scene.h"
#include "engine/stones/stone_library.h"

namespace cairn::perception {
namespace {

const stones::Stone& ScannedStone(int index) {
  static std::map<int, stones::Stone> cache;
  auto it = cache.find(index);
  if (it == cache.end()) {
    char name[64];
    std::snprintf(name, sizeof name, "/stones/scanned/clean/stone_%03d.obj", index);
    stones::ImportOptions options;
    options.unit = "cm";
    it = cache.emplace(index, stones::ImportStone(std::string(CAIRN_SHARED_DIR) + name, options))
             .first;
  }
  return it->second;
}

std::vector<stones::Stone> Stones(std::initializer_list<int> indices) {
  std::vector<stones::Stone> out;
  for (int i : indices) out.push_back(ScannedStone(i));
  return out;
}

Detector MakeDetector(const std::vector<stones::Stone>& library, KeypointMethod keypoints,
                      DescriptorMethod descriptor) {
  DetectorOptions options;
  options.keypoints = keypoints;
  options.descriptor = descriptor;
  Detector detector(options);
  for (const auto& stone : library) detector.AddModel(stone.id, stone.mesh);
  return detector;
}

// A scene of `count` stones from `pool`, settled by physics.
SyntheticScene Scene(const std::vector<stones::Stone>& pool, int count, std::uint64_t seed) {
  SyntheticSceneOptions options;
  options.stones = count;
  options.seed = seed;
  return SynthesizeScene(pool, options);
}

void ExpectCorrect(const SyntheticScene& scene, const std::vector<Detection>& detections,
                   const std::vector<stones::Stone>& library, int min_found) {
  ScoreOptions tolerance;
  tolerance.max_rotation_deg = 2.0;  // the acceptance bounds, per detection
  tolerance.max_translation = 0.003;
  const SceneScore score = ScoreScene(scene, detections, library, tolerance);
  EXPECT_EQ(score.false_positives, 0);
  EXPECT_GE(score.found, min_found) << "of " << score.expected;
  for (const auto& d : detections) {
    EXPECT_GE(d.inlier_ratio, 0.2) << d.stone_id;
    EXPECT_GT(d.fitness, 0.5) << d.stone_id;
    EXPECT_LT(d.inlier_rmse, 0.003) << d.stone_id;
  }
}

const std::vector<stones::Stone>& SmallLibrary() {
  static const std::vector<stones::Stone> library = Stones({0, 1, 2, 3, 4, 5, 6, 7});
  return library;
}

// Recall is not yet 100 % (see docs/perception.md) and two runs of the same
// scene have found 4 and 3 of these 4 stones: the test asks for 3, and for
// every detection to be right to 2° and 3 mm.
TEST(Detector, VoxelFpfhFindsMostStonesOfASettledSceneWithAccuratePoses) {
  Detector detector = MakeDetector(SmallLibrary(), KeypointMethod::kVoxel, DescriptorMethod::kFpfh);
  const SyntheticScene scene = Scene(SmallLibrary(), 4, 11);
  const DetectionResult result = detector.Detect(scene.cloud);
  ExpectCorrect(scene, result.detections, SmallLibrary(), 3);
  // None twice.
  for (std::size_t i = 0; i < result.detections.size(); ++i) {
    for (std::size_t j = i + 1; j < result.detections.size(); ++j) {
      EXPECT_NE(result.detections[i].stone_id, result.detections[j].stone_id);
    }
  }
}

// Each keypoint and descriptor choice, on one stone lying on the table.
struct Choice {
  KeypointMethod keypoints;
  DescriptorMethod descriptor;
};

class DetectorChoice : public ::testing::TestWithParam<Choice> {};

TEST_P(DetectorChoice, FindsTheStoneWithACorrectPose) {
  Detector detector = MakeDetector(SmallLibrary(), GetParam().keypoints, GetParam().descriptor);
  const SyntheticScene scene = Scene(SmallLibrary(), 2, 21);
  const DetectionResult result = detector.Detect(scene.cloud);
  ExpectCorrect(scene, result.detections, SmallLibrary(), 1);
}

INSTANTIATE_TEST_SUITE_P(Choices, DetectorChoice,
                         ::testing::Values(Choice{KeypointMethod::kVoxel, DescriptorMethod::kFpfh},
                                           Choice{KeypointMethod::kIss, DescriptorMethod::kFpfh},
                                           Choice{KeypointMethod::kVoxel, DescriptorMethod::kShot},
                                           Choice{KeypointMethod::kVoxel, DescriptorMethod::kRops}),
                         [](const auto& info) {
                           return std::string(ToString(info.param.keypoints)) + "_" +
                                  ToString(info.param.descriptor);
                         });

TEST(Detector, SceneWithoutLibraryStonesGivesNoDetections) {
  Detector detector = MakeDetector(SmallLibrary(), KeypointMethod::kVoxel, DescriptorMethod::kFpfh);
  const std::vector<stones::Stone> others = Stones({20, 21, 22, 23, 24});
  const SyntheticScene scene = Scene(others, 4, 31);
  const DetectionResult result = detector.Detect(scene.cloud);
  EXPECT_GT(result.segments, 0);
  EXPECT_TRUE(result.detections.empty()) << result.detections.front().stone_id;
}

TEST(Detector, EmptyTableGivesNoDetections) {
  Detector detector = MakeDetector(SmallLibrary(), KeypointMethod::kVoxel, DescriptorMethod::kFpfh);
  SyntheticSceneOptions options;
  const SyntheticScene scene = RenderScene({}, {}, DefaultCameraPose(options), options);
  const DetectionResult result = detector.Detect(scene.cloud);
  EXPECT_EQ(result.segments, 0);
  EXPECT_TRUE(result.detections.empty());
}

TEST(SyntheticScene, StonesSettleOnTheTableAndAreSeen) {
  const SyntheticScene scene = Scene(SmallLibrary(), 3, 41);
  ASSERT_EQ(scene.stones.size(), 3u);
  EXPECT_EQ(scene.cloud.width, 640);
  EXPECT_EQ(scene.cloud.height, 480);
  for (const auto& s : scene.stones) {
    // Resting: the lowest vertex touches the table (within Bullet's margins).
    const stones::Stone* stone = nullptr;
    for (const auto& candidate : SmallLibrary()) {
      if (candidate.id == s.id) stone = &candidate;
    }
    ASSERT_NE(stone, nullptr);
    double lowest = 1e9;
    for (const auto& v : stone->mesh.vertices) lowest = std::min(lowest, (s.pose_world * v).z());
    EXPECT_NEAR(lowest, 0.0, 0.004) << s.id;
    EXPECT_GT(s.visible_pixels, 500) << s.id;
    EXPECT_TRUE(s.pose_camera.isApprox(scene.camera_pose.inverse() * s.pose_world, 1e-9));
  }
}

}  // namespace
}  // namespace cairn::perception
