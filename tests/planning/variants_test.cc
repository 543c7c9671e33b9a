// Design variants (issue 19): the stated distance between two towers, and
// PlanVariants' promise — complete, standing, pairwise far enough, ranked,
// the same for any thread count.
#include "engine/planning/variants.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "engine/core/error.h"
#include "engine/planning/plan.h"
#include "engine/planning/tower_planner.h"
#include "tests/planning/test_stones.h"

namespace cairn::planning {
namespace {

Placement Level(const std::string& stone, const Eigen::Isometry3d& settled) {
  Placement p;
  p.stone_id = stone;
  p.settled_pose = settled;
  return p;
}

Eigen::Isometry3d Turned(const Eigen::Isometry3d& pose, double angle) {
  Eigen::Isometry3d turned = pose;
  turned.linear() = pose.linear() * Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).matrix();
  return turned;
}

Plan TwoLevels(const std::string& base, const std::string& top, const Eigen::Isometry3d& base_pose,
               const Eigen::Isometry3d& top_pose) {
  Plan plan;
  plan.placements = {Level(base, base_pose), Level(top, top_pose)};
  return plan;
}

TEST(PlanDistance, TheSameTowerIsZeroWhereverItStands) {
  const Plan here = TwoLevels("a", "b", testing::At(0, 0, 0.02), testing::At(0.01, 0, 0.07));
  // The whole tower moved 30 cm across the ground: the same design.
  const Plan there = TwoLevels("a", "b", testing::At(0.3, 0, 0.02), testing::At(0.31, 0, 0.07));
  EXPECT_NEAR(PlanDistance(here, there), 0.0, 1e-12);
}

TEST(PlanDistance, AnotherStoneOrAMissingLevelCountsOne) {
  const Plan ab = TwoLevels("a", "b", testing::At(0, 0, 0.02), testing::At(0, 0, 0.07));
  const Plan ac = TwoLevels("a", "c", testing::At(0, 0, 0.02), testing::At(0, 0, 0.07));
  const Plan ba = TwoLevels("b", "a", testing::At(0, 0, 0.02), testing::At(0, 0, 0.07));
  Plan a_only = ab;
  a_only.placements.pop_back();
  EXPECT_DOUBLE_EQ(PlanDistance(ab, ac), 1.0);
  EXPECT_DOUBLE_EQ(PlanDistance(ab, ba), 2.0);
  EXPECT_DOUBLE_EQ(PlanDistance(ab, a_only), 1.0);
  EXPECT_DOUBLE_EQ(PlanDistance(a_only, ab), 1.0);
}

TEST(PlanDistance, AShiftOrTurnRelativeToTheStoneBelowIsScaledAndCapped) {
  const Eigen::Isometry3d base = testing::At(0, 0, 0.02);
  const Plan centred = TwoLevels("a", "b", base, testing::At(0, 0, 0.07));
  const Plan shifted_1cm = TwoLevels("a", "b", base, testing::At(0.01, 0, 0.07));
  const Plan shifted_5cm = TwoLevels("a", "b", base, testing::At(0.05, 0, 0.07));
  const Plan turned_5deg = TwoLevels("a", "b", base, Turned(testing::At(0, 0, 0.07), M_PI / 36));
  EXPECT_NEAR(PlanDistance(centred, shifted_1cm), 0.5, 1e-12);  // 1 cm / 2 cm
  EXPECT_NEAR(PlanDistance(centred, shifted_5cm), 1.0, 1e-12);  // capped at one level
  EXPECT_NEAR(PlanDistance(centred, turned_5deg), 0.5, 1e-9);   // 5° / 10°
  PlanDistanceScales fine;
  fine.position_scale = 0.005;
  EXPECT_NEAR(PlanDistance(centred, shifted_1cm, fine), 1.0, 1e-12);

  // The base turned: its own level counts, and the stone on it, carried
  // rigidly with it, does not.
  const Eigen::Isometry3d turned_base = Turned(base, M_PI / 36);
  const Plan carried =
      TwoLevels("a", "b", turned_base, turned_base * base.inverse() * testing::At(0, 0, 0.07));
  EXPECT_NEAR(PlanDistance(centred, carried), 0.5, 1e-9);
}

TowerRequest Request(int threads) {
  TowerRequest request;
  request.library = "analytic";
  request.count = 3;
  request.seed = 11;
  request.threads = threads;
  request.record_timing = false;
  request.parameters.restarts = 3;
  request.parameters.verdict_duration = 1.0;
  return request;
}

TEST(PlanVariants, KeepsOnlyCompleteStandingTowersFarEnoughApartRankedByTiltMargin) {
  testing::BoxPool boxes;
  VariantOptions options;
  options.count = 3;
  options.max_attempts = 8;
  const VariantSet set = PlanVariants(boxes.pool(), Request(2), options);

  ASSERT_EQ(set.variants.size(), 3u)
      << set.attempts << " attempts, " << set.incomplete << " incomplete, " << set.falling
      << " falling, " << set.too_close << " too close";
  EXPECT_EQ(set.attempts,
            static_cast<int>(set.variants.size()) + set.incomplete + set.falling + set.too_close);
  for (size_t i = 0; i < set.variants.size(); ++i) {
    const PlanVariant& v = set.variants[i];
    EXPECT_EQ(v.plan.outcome, "complete");
    EXPECT_TRUE(StandsByEveryJudge(v.plan));
    EXPECT_EQ(v.plan.seed, VariantSeed(11, v.attempt));
    double nearest = INFINITY;
    for (size_t j = 0; j < set.variants.size(); ++j) {
      if (j == i) continue;
      const double d = PlanDistance(v.plan, set.variants[j].plan);
      EXPECT_GE(d, options.min_distance) << "variants " << i << " and " << j;
      nearest = std::min(nearest, d);
    }
    EXPECT_DOUBLE_EQ(v.nearest, nearest);
    if (i > 0) {
      EXPECT_GE(set.variants[i - 1].plan.equilibrium.load_factor, v.plan.equilibrium.load_factor);
    }
  }
}

TEST(PlanVariants, TheFirstAttemptIsThePlainTowerAndTheSetIsTheSameForAnyThreadCount) {
  testing::BoxPool boxes;
  VariantOptions options;
  options.count = 2;
  options.max_attempts = 6;
  const VariantSet one = PlanVariants(boxes.pool(), Request(1), options);
  const VariantSet two = PlanVariants(boxes.pool(), Request(2), options);
  ASSERT_EQ(one.variants.size(), two.variants.size());
  EXPECT_EQ(one.attempts, two.attempts);
  for (size_t i = 0; i < one.variants.size(); ++i) {
    EXPECT_EQ(one.variants[i].attempt, two.variants[i].attempt);
    EXPECT_EQ(PlanToJson(one.variants[i].plan).dump(), PlanToJson(two.variants[i].plan).dump());
  }
  EXPECT_EQ(VariantSeed(11, 0), 11u);
  const Plan plain = PlanTower(boxes.pool(), Request(2));
  for (const PlanVariant& v : one.variants) {
    if (v.attempt == 0) {
      EXPECT_EQ(PlanToJson(v.plan).dump(), PlanToJson(plain).dump());
    }
  }
}

TEST(PlanVariants, ADistanceNoTowerReachesKeepsOnlyTheFirst) {
  testing::BoxPool boxes;
  VariantOptions options;
  options.count = 2;
  options.max_attempts = 3;
  options.min_distance = 4.0;  // more than 3 levels can differ by
  const VariantSet set = PlanVariants(boxes.pool(), Request(2), options);
  ASSERT_EQ(set.variants.size(), 1u);
  EXPECT_EQ(set.attempts, 3);
  EXPECT_EQ(set.too_close, 3 - 1 - set.incomplete - set.falling);
}

TEST(PlanVariants, BadOptionsAreRefusedByName) {
  testing::BoxPool boxes;
  const auto message = [&](const VariantOptions& options) -> std::string {
    try {
      PlanVariants(boxes.pool(), Request(1), options);
    } catch (const InputError& error) {
      return error.what();
    }
    return "";
  };
  VariantOptions none;
  none.count = 0;
  EXPECT_EQ(message(none), "variants 0: must be at least 1");
  VariantOptions negative_attempts;
  negative_attempts.max_attempts = -1;
  EXPECT_EQ(message(negative_attempts), "variant attempts -1: must be 0 (4 per variant) or more");
  VariantOptions zero_scale;
  zero_scale.scales.angle_scale = 0.0;
  EXPECT_EQ(message(zero_scale), "variant distance scales: must be positive");
  TowerRequest too_many = Request(1);
  too_many.count = 9;
  try {
    PlanVariants(boxes.pool(), too_many, VariantOptions{});
    ADD_FAILURE() << "no throw";
  } catch (const InputError& error) {
    EXPECT_STREQ(error.what(), "count 9: larger than the pool of 5 stones");
  }
}

}  // namespace
}  // namespace cairn::planning
