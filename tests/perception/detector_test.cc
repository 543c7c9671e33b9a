// The detection pipeline on real scanned stones (../shared/stones/scanned/clean),
// in synthetic noisy scenes settled with Bullet.
#include "engine/perception/detector.h"

#include <gtest/gtest.h>

#include <algorithm>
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

// Recall of at least 95 % (the acceptance target) over five settled scenes
// of four stones (20 stones, seeds 11-15),
// no false positive, none twice, each detection right to 2° and 3 mm.
TEST(Detector, VoxelFpfhFindsTheStonesOfSettledScenesWithAccuratePoses) {
  Detector detector = MakeDetector(SmallLibrary(), KeypointMethod::kVoxel, DescriptorMethod::kFpfh);
  int expected = 0, found = 0;
  for (std::uint64_t seed = 11; seed <= 15; ++seed) {
    const SyntheticScene scene = Scene(SmallLibrary(), 4, seed);
    const DetectionResult result = detector.Detect(scene.cloud);
    const SceneScore score = ScoreScene(scene, result.detections, SmallLibrary());
    expected += score.expected;
    found += score.found;
    ExpectCorrect(scene, result.detections, SmallLibrary(), 0);
    for (std::size_t i = 0; i < result.detections.size(); ++i) {
      for (std::size_t j = i + 1; j < result.detections.size(); ++j) {
        EXPECT_NE(result.detections[i].stone_id, result.detections[j].stone_id) << seed;
      }
    }
  }
  ASSERT_GT(expected, 15);
  EXPECT_GE(100 * found, 95 * expected) << found << " of " << expected;
}

// Same input, same output: two detectors built apart (their descriptor
// indices too) give bit-identical detections of the same scene. FLANN's
// randomized kd-trees, seeded from std::random_device, once broke this.
TEST(Detector, SameSceneGivesIdenticalDetectionsFromSeparatelyBuiltDetectors) {
  const SyntheticScene scene = Scene(SmallLibrary(), 4, 12);
  std::vector<Detection> first;
  for (int run = 0; run < 2; ++run) {
    Detector detector =
        MakeDetector(SmallLibrary(), KeypointMethod::kVoxel, DescriptorMethod::kFpfh);
    const DetectionResult result = detector.Detect(scene.cloud);
    ASSERT_FALSE(result.detections.empty());
    if (run == 0) {
      first = result.detections;
      continue;
    }
    ASSERT_EQ(result.detections.size(), first.size());
    for (std::size_t i = 0; i < first.size(); ++i) {
      EXPECT_EQ(result.detections[i].stone_id, first[i].stone_id);
      EXPECT_TRUE(result.detections[i].pose.matrix() == first[i].pose.matrix())
          << first[i].stone_id;
      EXPECT_EQ(result.detections[i].inlier_ratio, first[i].inlier_ratio);
    }
  }
}

// The free-space test (model points the camera saw through) leaves right
// detections almost untouched: a wrong projection fitted to the organized
// cloud, or a sign error, would make it reject them.
TEST(Detector, RightDetectionsBarelyViolateFreeSpace) {
  Detector detector = MakeDetector(SmallLibrary(), KeypointMethod::kVoxel, DescriptorMethod::kFpfh);
  const SyntheticScene scene = Scene(SmallLibrary(), 3, 13);
  const DetectionResult result = detector.Detect(scene.cloud);
  ASSERT_FALSE(result.detections.empty());
  for (const auto& d : result.detections) {
    EXPECT_LT(d.free_space_violation, 0.05) << d.stone_id;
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
  // They are all there, as unknown objects (stones that touch are one).
  EXPECT_GE(result.unknowns.size(), 2u);
  for (const UnknownObject& unknown : result.unknowns)
    EXPECT_TRUE(unknown.shape.valid) << unknown.shape.refusal;
}

// Issue 20: 3 library stones and 2 the detector has no model of, in five
// settled scenes. The known ones are found as always (scenes where a stone
// is mostly hidden excepted: there a wrong model may fit it); each unscanned
// one is an unknown object whose volume estimate is within 25 % of the truth
// in the median (the acceptance measure), and none is off by 40 %.
TEST(Detector, UnscannedStonesAreUnknownObjectsWithTheirVolume) {
  Detector detector = MakeDetector(SmallLibrary(), KeypointMethod::kVoxel, DescriptorMethod::kFpfh);
  const std::vector<stones::Stone> pool = Stones({0, 1, 2, 20, 21});
  const std::vector<std::string> unscanned{"stone_020", "stone_021"};
  std::vector<double> ratios;
  for (std::uint64_t seed = 41; seed <= 45; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const SyntheticScene scene = Scene(pool, 5, seed);
    const DetectionResult result = detector.Detect(scene.cloud);
    SyntheticScene known = scene;
    known.stones.erase(std::remove_if(known.stones.begin(), known.stones.end(),
                                      [&](const SceneStone& s) {
                                        return std::find(unscanned.begin(), unscanned.end(),
                                                         s.id) != unscanned.end();
                                      }),
                       known.stones.end());
    const bool all_in_view = std::all_of(known.stones.begin(), known.stones.end(),
                                         [](const SceneStone& s) { return s.visible_share > 0.5; });
    const SceneScore score = ScoreScene(known, result.detections, pool);
    if (all_in_view) {
      EXPECT_EQ(score.false_positives, 0);
      EXPECT_EQ(score.found, score.expected);
    }
    const UnknownScore unknowns = ScoreUnknowns(scene, result.unknowns, unscanned, pool);
    EXPECT_EQ(unknowns.reported, unknowns.expected);
    EXPECT_EQ(unknowns.false_unknowns, 0);
    for (double ratio : unknowns.volume_ratios) {
      EXPECT_NEAR(ratio, 1.0, 0.4);
      ratios.push_back(ratio);
    }
  }
  ASSERT_GE(ratios.size(), 8u);
  EXPECT_NEAR(Median(ratios), 1.0, 0.25);
}

// Every stone known and found: nothing is left over as an unknown object
// (a found stone's rim beyond the removal band is a fragment of it).
TEST(Detector, ScenesOfKnownStonesLeaveNoUnknownObjects) {
  Detector detector = MakeDetector(SmallLibrary(), KeypointMethod::kVoxel, DescriptorMethod::kFpfh);
  int checked = 0;  // scenes where every stone was found
  for (std::uint64_t seed : {11, 12, 13}) {
    const SyntheticScene scene = Scene(SmallLibrary(), 4, seed);
    const DetectionResult result = detector.Detect(scene.cloud);
    const SceneScore score = ScoreScene(scene, result.detections, SmallLibrary());
    if (score.found + score.unexpected_found < static_cast<int>(scene.stones.size())) continue;
    ++checked;
    EXPECT_TRUE(result.unknowns.empty()) << "seed " << seed << ": " << result.unknowns.size();
  }
  EXPECT_GE(checked, 2);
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
