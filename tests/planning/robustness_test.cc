// Placement robustness: placements with the robot's error in the model,
// their use in choosing candidates and towers, and stackability.
#include <gtest/gtest.h>

#include <atomic>
#include <string>

#include "engine/core/error.h"
#include "engine/geometry/support_polygon.h"
#include "engine/planning/pose_search.h"
#include "engine/planning/random.h"
#include "engine/planning/stackability.h"
#include "engine/planning/tower_planner.h"
#include "tests/planning/test_stones.h"

namespace cairn::planning {
namespace {

using testing::At;
using testing::PlanReadError;
using testing::ValidationError;

// A 12 x 12 x 5 cm box on the ground and an 8 x 8 x 4 cm box to put on it.
struct BoxOnBox {
  stones::Stone base = testing::MakeBoxStone("base", {0.12, 0.12, 0.05});
  stones::Stone top = testing::MakeBoxStone("top", {0.08, 0.08, 0.04});
  PlanningContext context{{&base, &top}, PlannerParameters::Default()};
  StackState stack = testing::GroundBoxStack(context.parameters().collision_margin);
  // The top box resting on the base with its centre at (x, 0).
  Eigen::Isometry3d TopAt(double x) const {
    return At(x, 0, 0.05 + 0.02 + 3 * context.parameters().collision_margin);
  }
  int Survivals(double x, int trials, uint64_t seed) const {
    int survived = 0;
    for (int t = 0; t < trials; ++t) {
      CandidateRandom random = CandidateRandom::FromKeys({seed, static_cast<uint64_t>(t)});
      survived += PlaceWithError(context, stack, 1, TopAt(x), {}, random).survived;
    }
    return survived;
  }
};

TEST(PlaceWithError, ACentredBoxSurvivesTheRobotsErrorAndOneOnTheEdgeOftenFalls) {
  BoxOnBox f;
  // Judged against the target, the error alone costs a flat box a trial now
  // and then (2 mm per axis leaves it over 5 mm off about once in 25).
  EXPECT_GE(f.Survivals(0.0, 8, 1), 7);
  // The CoM 1 mm inside the base's edge: 2 mm of error tips it about half the time.
  const int edge = f.Survivals(0.059, 8, 1);
  EXPECT_LE(edge, 5);
  EXPECT_EQ(f.Survivals(0.059, 8, 1), edge);  // the same draws, the same outcome
  CandidateRandom random = CandidateRandom::FromKeys({1, 0});
  const PlacementTrial trial = PlaceWithError(f.context, f.stack, 1, f.TopAt(0.0), {}, random);
  ASSERT_EQ(trial.after.stones.size(), 2u);
  // It came to rest on the base, near where it was aimed.
  EXPECT_NEAR(trial.after.stones[1].mesh_pose.translation().z(), f.TopAt(0.0).translation().z(),
              0.002);
}

TEST(PlaceWithError, WithoutErrorTheStoneStaysWhereItWasAimed) {
  BoxOnBox f;
  PlannerParameters exact = PlannerParameters::Default();
  exact.robust_position_sigma = 0.0;
  exact.robust_rotation_sigma = 0.0;
  const PlanningContext context({&f.base, &f.top}, exact);
  CandidateRandom random(7);
  const PlacementTrial trial = PlaceWithError(context, f.stack, 1, f.TopAt(0.01), {}, random);
  EXPECT_TRUE(trial.survived);
  EXPECT_LT((trial.after.stones[1].mesh_pose.translation() - f.TopAt(0.01).translation()).norm(),
            0.002);
}

TEST(RobustChoice, TheSearchRecordsHowManyPlacementsWithErrorTheChoiceSurvived) {
  BoxOnBox f;
  const PlacementSearchResult robust =
      SearchNextPlacement(f.context, f.stack, {1}, testing::Step(1, 3, 1));
  ASSERT_TRUE(robust.found);
  EXPECT_EQ(robust.best.robust_trials, f.context.parameters().robust_trials);
  EXPECT_GE(robust.best.robust_passed, robust.best.robust_trials - 1);  // a box on a wide box
  // With two threads: the same trials, the same choice.
  const PlacementSearchResult two =
      SearchNextPlacement(f.context, f.stack, {1}, testing::Step(1, 3, 2));
  EXPECT_EQ(two.best.restart, robust.best.restart);
  EXPECT_EQ(two.best.robust_passed, robust.best.robust_passed);

  PlannerParameters off = PlannerParameters::Default();
  off.robust_trials = 0;
  const PlanningContext plain({&f.base, &f.top}, off);
  const PlacementSearchResult cheapest =
      SearchNextPlacement(plain, f.stack, {1}, testing::Step(1, 3, 1));
  ASSERT_TRUE(cheapest.found);
  EXPECT_EQ(cheapest.best.robust_trials, 0);
}

TEST(RobustChoice, FewStonesLeftGetMoreRestartsUpToMinCandidates) {
  BoxOnBox f;
  const PlacementSearchResult one =
      SearchNextPlacement(f.context, f.stack, {1}, testing::Step(1, 3, 1));
  EXPECT_EQ(one.summary.tried, f.context.parameters().min_candidates);
  PlannerParameters paper_count = PlannerParameters::Default();
  paper_count.min_candidates = 0;
  const PlanningContext context({&f.base, &f.top}, paper_count);
  EXPECT_EQ(SearchNextPlacement(context, f.stack, {1}, testing::Step(1, 3, 1)).summary.tried,
            paper_count.restarts);
}

TEST(TowerRollouts, ABoxTowerSurvivesEveryRolloutTheSameOnAnyThreadCount) {
  const stones::Stone a = testing::MakeBoxStone("a", {0.14, 0.12, 0.05});
  const stones::Stone b = testing::MakeBoxStone("b", {0.11, 0.10, 0.05});
  const stones::Stone c = testing::MakeBoxStone("c", {0.09, 0.08, 0.04});
  const std::vector<const stones::Stone*> pool{&a, &b, &c};
  TowerRequest request;
  request.count = 3;
  request.seed = 5;
  request.threads = 1;
  const Plan plan = PlanTower(pool, request);
  ASSERT_EQ(plan.outcome, "complete");
  for (const Placement& p : plan.placements) {
    EXPECT_EQ(p.robust_trials, request.parameters.robust_trials);
    EXPECT_GE(p.robust_passed, p.robust_trials - 1) << p.stone_id;
  }
  const PlanningContext context(pool, request.parameters);
  std::vector<int> stones;
  for (const Placement& p : plan.placements) {
    for (int i = 0; i < 3; ++i) {
      if (pool[static_cast<size_t>(i)]->id == p.stone_id) stones.push_back(i);
    }
  }
  const int survived = TowerRollouts(context, {}, plan.placements, stones, 8, 9, 1);
  EXPECT_GE(survived, 6);
  EXPECT_EQ(TowerRollouts(context, {}, plan.placements, stones, 8, 9, 2), survived);

  // Compared by rollouts: the plan says how many it survived.
  request.parameters.tower_candidates = 2;
  request.parameters.tower_rollouts = 3;
  const Plan compared = PlanTower(pool, request);
  EXPECT_EQ(compared.rollouts, 3);
  EXPECT_GE(compared.rollouts_survived, 2);
  const Plan read = PlanFromJson(PlanToJson(compared), "plan");
  EXPECT_EQ(read.rollouts, 3);
  EXPECT_EQ(read.rollouts_survived, compared.rollouts_survived);
  EXPECT_EQ(read.placements.front().robust_trials, compared.placements.front().robust_trials);
  EXPECT_EQ(read.placements.front().robust_passed, compared.placements.front().robust_passed);

  nlohmann::json broken = PlanToJson(compared);
  broken["placements"][0]["robustness"]["survived"] = 99;
  EXPECT_EQ(PlanReadError(broken),
            "plan: placements[0].robustness: 'survived' must be in 0..trials");
}

TEST(RemeasureSupports, APolygonCarriedAwayFromWhereTheStoneBearsIsMeasuredAgain) {
  BoxOnBox f;
  StackState stack = f.stack;
  // The top box rests centred on the base, but its polygon says 3 cm aside
  // (as one carried rigidly from a plan when the stone came to rest elsewhere).
  const geometry::SupportPolygon centred = geometry::ComputeSupportPolygon(
      {{-0.04, -0.04, 0.05}, {0.04, -0.04, 0.05}, {0.04, 0.04, 0.05}, {-0.04, 0.04, 0.05}}, 0.002);
  stack.stones.push_back(
      StackStone{1, f.TopAt(0.0), centred.Moved(Eigen::Isometry3d(At(0.03, 0, 0))), {}});
  const StackState measured = RemeasureSupports(f.context, stack);
  ASSERT_EQ(measured.stones.size(), 2u);
  EXPECT_NEAR(measured.stones[1].support.centroid.x(), 0.0, 0.003);
  EXPECT_NEAR(measured.stones[1].support.area, 0.08 * 0.08, 0.0015);
  EXPECT_TRUE(measured.stones[1].mesh_pose.isApprox(stack.stones[1].mesh_pose));
  // The base on the ground gets its footprint.
  EXPECT_NEAR(measured.stones[0].support.area, 0.12 * 0.12, 0.003);
  // A stone 2 cm above the base touches nothing below: it keeps its polygon.
  stack.stones[1].mesh_pose = f.TopAt(0.0) * Eigen::Isometry3d(At(0, 0, 0.02));
  const StackState hovering = RemeasureSupports(f.context, stack);
  EXPECT_NEAR(hovering.stones[1].support.centroid.x(), 0.03, 1e-9);
}

LastFitOptions Fit(int step, unsigned long long seed, int threads,
                   const std::atomic<bool>* cancel = nullptr, int to_beat = -1) {
  LastFitOptions options;
  options.step = step;
  options.seed = seed;
  options.threads = threads;
  options.cancel = cancel;
  options.to_beat = to_beat;
  return options;
}

TEST(LastStoneFits, ACentredPenultimateLeavesRoomEveryTimeAndOneOnTheEdgeDoesNot) {
  BoxOnBox f;
  const stones::Stone last = testing::MakeBoxStone("last", {0.07, 0.07, 0.03});
  PlannerParameters p = PlannerParameters::Default();
  p.last_fit_trials = 4;
  const PlanningContext context({&f.base, &f.top, &last}, p);
  CandidateOutcome centred;
  centred.stone_index = 1;
  centred.valid = true;
  centred.mesh_pose = f.TopAt(0.0);
  centred.support = geometry::ComputeSupportPolygon(
      {{-0.04, -0.04, 0.05}, {0.04, -0.04, 0.05}, {0.04, 0.04, 0.05}, {-0.04, 0.04, 0.05}}, 0.002);
  // No planned last pose: the last stone is searched on every stack.
  CandidateOutcome search_only;
  search_only.stone_index = 2;
  const Eigen::Isometry3d& under = centred.mesh_pose;
  const int fits = LastStoneFits(context, f.stack, centred, search_only, under, Fit(1, 7, 1));
  EXPECT_EQ(fits, 4);
  EXPECT_EQ(LastStoneFits(context, f.stack, centred, search_only, under, Fit(1, 7, 2)), fits);
  // A planned last pose centred on it: carried along, it stands every time.
  CandidateOutcome planned = search_only;
  planned.valid = true;
  planned.mesh_pose = At(0, 0, 0.05 + 0.04 + 0.015 + 5 * context.parameters().collision_margin);
  planned.center_of_mass = planned.mesh_pose.translation();
  planned.support = geometry::ComputeSupportPolygon(
      {{-0.035, -0.035, 0.09}, {0.035, -0.035, 0.09}, {0.035, 0.035, 0.09}, {-0.035, 0.035, 0.09}},
      0.002);
  EXPECT_EQ(LastStoneFits(context, f.stack, centred, planned, under, Fit(1, 7, 1)), 4);
  // With its CoM 1 mm inside the base's edge the penultimate box tips off in
  // some of its placements, and the last stone cannot fit where it fell.
  CandidateOutcome edge = centred;
  edge.mesh_pose = f.TopAt(0.059);
  EXPECT_LT(LastStoneFits(context, f.stack, edge, search_only, edge.mesh_pose, Fit(1, 7, 1)), 4);
  std::atomic<bool> cancel{true};
  EXPECT_EQ(LastStoneFits(context, f.stack, centred, search_only, under, Fit(1, 7, 1, &cancel)), 0);
  // Told to beat 4 of 4, it gives up at once.
  EXPECT_EQ(LastStoneFits(context, f.stack, centred, planned, under, Fit(1, 7, 1, nullptr, 4)), 0);
}

TEST(LastStoneFits, APlanRecordsItOnThePenultimatePlacementAndReadsItBack) {
  const stones::Stone a = testing::MakeBoxStone("a", {0.14, 0.12, 0.05});
  const stones::Stone b = testing::MakeBoxStone("b", {0.11, 0.10, 0.05});
  const stones::Stone c = testing::MakeBoxStone("c", {0.09, 0.08, 0.04});
  TowerRequest request;
  request.count = 3;
  request.seed = 5;
  request.threads = 2;
  request.parameters.last_fit_trials = 3;
  const Plan plan = PlanTower({&a, &b, &c}, request);
  ASSERT_EQ(plan.outcome, "complete");
  ASSERT_EQ(plan.placements.size(), 3u);
  EXPECT_EQ(plan.placements[0].last_fit_trials, 0);
  EXPECT_EQ(plan.placements[1].last_fit_trials, 3);
  EXPECT_EQ(plan.placements[1].last_fit_passed, 3);  // boxes on boxes: room every time
  EXPECT_EQ(plan.placements[2].last_fit_trials, 0);
  const Plan read = PlanFromJson(PlanToJson(plan), "plan");
  EXPECT_EQ(read.placements[1].last_fit_trials, 3);
  EXPECT_EQ(read.placements[1].last_fit_passed, 3);
  EXPECT_FALSE(PlanToJson(plan)["placements"][0].contains("last_stone_fit"));

  nlohmann::json broken = PlanToJson(plan);
  broken["placements"][1]["last_stone_fit"]["fitted"] = 4;
  EXPECT_EQ(PlanReadError(broken),
            "plan: placements[1].last_stone_fit: 'fitted' must be in 0..trials and trials at "
            "least 1");
}

TEST(RobustChoice, ParametersAreValidatedByName) {
  EXPECT_EQ(ValidationError("robust_candidates", "0"),
            "parameter 'robust_candidates': must be >= 1");
  EXPECT_EQ(ValidationError("robust_trials", "-1"), "parameter 'robust_trials': must be >= 0");
  EXPECT_EQ(ValidationError("robust_creep", "0"), "parameter 'robust_creep': must be > 0");
  EXPECT_EQ(ValidationError("robust_hold_time", "-1"),
            "parameter 'robust_hold_time': must be >= 0");
  EXPECT_EQ(ValidationError("last_fit_trials", "-1"), "parameter 'last_fit_trials': must be >= 0");
  EXPECT_EQ(ValidationError("last_fit_rounds", "-2"), "parameter 'last_fit_rounds': must be >= 0");
  EXPECT_EQ(ValidationError("last_fit_trials", "4"), "");
  EXPECT_EQ(PlannerParameters::Paper().robust_trials, 0);
  EXPECT_EQ(PlannerParameters::Paper().min_candidates, 0);
  EXPECT_EQ(PlannerParameters::Paper().tower_candidates, 1);
  EXPECT_EQ(PlannerParameters::Paper().last_fit_trials, 0);
}

TEST(Stackability, ABoxScoresItsSmallerFaceAndAnEllipsoidFarLess) {
  const stones::Stone slab = testing::MakeBoxStone("slab", {0.12, 0.10, 0.04});
  const stones::Stone egg = testing::MakeEllipsoidStone("egg", {0.06, 0.05, 0.04});
  const stones::Stone block = testing::MakeBoxStone("block", {0.06, 0.05, 0.04});
  const PlanningContext context({&egg, &slab, &block}, PlannerParameters::Default());
  const Stackability s = MeasureStackability(context, 1);
  EXPECT_NEAR(s.bottom_area, 0.12 * 0.10, 0.1 * 0.12 * 0.10);
  EXPECT_NEAR(s.top_area, 0.12 * 0.10, 0.1 * 0.12 * 0.10);
  EXPECT_NEAR(s.height, 0.04, 0.002);
  EXPECT_LT(MeasureStackability(context, 0).score, 0.25 * s.score);
  EXPECT_EQ(MostStackable(context, 3), (std::vector<int>{1, 2, 0}));
  EXPECT_EQ(MostStackable(context, 1), (std::vector<int>{1}));
  try {
    MostStackable(context, 4);
    FAIL();
  } catch (const InputError& error) {
    EXPECT_STREQ(error.what(), "stackable pool: cannot choose 4 of 3 stones");
  }
}

}  // namespace
}  // namespace cairn::planning
