// The planner plans for margin (issue 16): the lateral load factor of a
// stack, the min_load_factor constraint on candidates, and the stability
// block a plan records for every judge.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "engine/analysis/verdict.h"
#include "engine/core/error.h"
#include "engine/planning/plan.h"
#include "engine/planning/pose_search.h"
#include "engine/planning/tower_planner.h"
#include "tests/planning/test_stones.h"

namespace cairn::planning {
namespace {

using testing::At;
using testing::PlanReadError;

TEST(LateralLoadFactor, ATallBoxTipsAtItsWidthOverHeight) {
  // 10 x 10 cm, 20 cm tall: it tips about an edge when λ·h/2 = a/2, λ = 0.5,
  // before it slides (μ = 0.6).
  const stones::Stone tall = testing::MakeBoxStone("tall", {0.10, 0.10, 0.20});
  const PlanningContext context({&tall}, PlannerParameters::Default());
  StackState stack;
  stack.stones.push_back({0, At(0, 0, 0.10 + context.parameters().collision_margin), {}, {}});
  EXPECT_NEAR(LateralLoadFactor(context, stack), 0.5, 0.01);
}

TEST(LateralLoadFactor, ABoxNearTheEdgeHasLessMarginThanACentredOne) {
  const stones::Stone base = testing::MakeBoxStone("base", {0.12, 0.12, 0.05});
  const stones::Stone top = testing::MakeBoxStone("top", {0.08, 0.08, 0.04});
  const PlanningContext context({&base, &top}, PlannerParameters::Default());
  const double margin = context.parameters().collision_margin;
  auto stack_with_top_at = [&](double x) {
    StackState stack = testing::GroundBoxStack(margin);
    stack.stones.push_back({1, At(x, 0, 0.05 + 0.02 + 3 * margin), {}, {}});
    return stack;
  };
  const double centred = LateralLoadFactor(context, stack_with_top_at(0.0));
  const double near_edge = LateralLoadFactor(context, stack_with_top_at(0.055));
  // Centred: the top box tips at its half width over half height (1.0) or
  // slides (0.6); 5.5 cm out its CoM is 5 mm inside the base's edge: about
  // 0.005 / 0.02 = 0.25 towards that edge.
  EXPECT_NEAR(centred, 0.6, 0.05);
  EXPECT_NEAR(near_edge, 0.25, 0.03);
  // Past the edge it is not in equilibrium: no margin at all.
  EXPECT_EQ(LateralLoadFactor(context, stack_with_top_at(0.065)), 0.0);
}

TEST(MinLoadFactor, CandidatesWithoutTheMarginAreRefusedAndCounted) {
  const stones::Stone base = testing::MakeBoxStone("base", {0.12, 0.12, 0.05});
  const stones::Stone top = testing::MakeBoxStone("top", {0.08, 0.08, 0.04});
  PlannerParameters strict = PlannerParameters::Default();
  strict.robust_trials = 0;
  strict.min_load_factor = 0.9;  // more than friction (μ = 0.6) can give
  const PlanningContext context({&base, &top}, strict);
  const StackState stack = testing::GroundBoxStack(strict.collision_margin);
  const PlacementSearchResult refused =
      SearchNextPlacement(context, stack, {1}, testing::Step(1, 3, 1));
  EXPECT_FALSE(refused.found);
  EXPECT_GT(refused.summary.rejections.at("low_load_factor"), 0);

  PlannerParameters usual = strict;
  usual.min_load_factor = PlannerParameters::Default().min_load_factor;
  const PlanningContext relaxed({&base, &top}, usual);
  const PlacementSearchResult found =
      SearchNextPlacement(relaxed, stack, {1}, testing::Step(1, 3, 1));
  ASSERT_TRUE(found.found);
  EXPECT_GE(LateralLoadFactor(relaxed, found.settled), usual.min_load_factor);
}

TEST(MinLoadFactor, IsValidatedByName) {
  EXPECT_EQ(testing::ValidationError("min_load_factor", "1.5"),
            "parameter 'min_load_factor': must be in 0..1");
  EXPECT_EQ(testing::ValidationError("min_load_factor", "0"), "");
  EXPECT_EQ(PlannerParameters::Paper().min_load_factor, 0.0);  // the paper has no such check
}

TEST(PlanStability, APlanRecordsEveryJudgeAndReadsItBack) {
  const stones::Stone a = testing::MakeBoxStone("a", {0.14, 0.12, 0.05});
  const stones::Stone b = testing::MakeBoxStone("b", {0.10, 0.09, 0.04});
  TowerRequest request;
  request.count = 2;
  request.seed = 2;
  request.threads = 2;
  request.parameters.robust_trials = 0;
  const Plan plan = PlanTower({&a, &b}, request);
  ASSERT_EQ(plan.outcome, "complete");
  EXPECT_TRUE(plan.stability.evaluated);
  EXPECT_TRUE(plan.mujoco_stability.evaluated);
  ASSERT_TRUE(plan.equilibrium.evaluated);
  EXPECT_TRUE(plan.stability.stands);
  EXPECT_TRUE(plan.mujoco_stability.stands);
  EXPECT_TRUE(plan.equilibrium.feasible);
  EXPECT_TRUE(StandsByEveryJudge(plan));
  EXPECT_GE(plan.equilibrium.load_factor, request.parameters.min_load_factor);
  EXPECT_NEAR(plan.equilibrium.tilt_angle, std::atan(plan.equilibrium.load_factor), 1e-12);
  ASSERT_EQ(plan.equilibrium.levels.size(), 2u);
  EXPECT_EQ(plan.equilibrium.levels[1].stone_id, plan.placements[1].stone_id);
  EXPECT_GT(plan.equilibrium.levels[1].min_com_margin, 0.0);
  EXPECT_GE(plan.equilibrium.weakest_level, 0);
  ASSERT_GE(plan.equilibrium.interfaces.size(), 2u);
  EXPECT_EQ(plan.equilibrium.interfaces[0].lower, "ground");

  const Plan read = PlanFromJson(PlanToJson(plan), "plan");
  EXPECT_EQ(PlanToJson(read)["stability"], PlanToJson(plan)["stability"]);
  EXPECT_EQ(read.mujoco_stability.stones.size(), 2u);
  EXPECT_EQ(read.equilibrium.levels[1].min_com_margin, plan.equilibrium.levels[1].min_com_margin);

  // Bullet's verdict alone is the old document, read as before.
  nlohmann::json old = PlanToJson(plan);
  old["stability"].erase("mujoco");
  old["stability"].erase("equilibrium");
  const Plan before = PlanFromJson(old, "plan");
  EXPECT_FALSE(before.mujoco_stability.evaluated);
  EXPECT_FALSE(before.equilibrium.evaluated);
  EXPECT_TRUE(StandsByEveryJudge(before));

  nlohmann::json short_levels = PlanToJson(plan);
  short_levels["stability"]["equilibrium"]["levels"].erase(1);
  short_levels["stability"]["equilibrium"]["weakest_level"] = 0;
  EXPECT_EQ(PlanReadError(short_levels), "plan: stability.equilibrium: 1 levels for 2 placements");
}

TEST(PlanStability, SunkStonesAreJudgedNotInEquilibriumWithTheReason) {
  const stones::Stone base = testing::MakeBoxStone("base", {0.12, 0.12, 0.05});
  const stones::Stone top = testing::MakeBoxStone("top", {0.08, 0.08, 0.04});
  const PlanningContext context({&base, &top}, PlannerParameters::Default());
  StackState stack = testing::GroundBoxStack(context.parameters().collision_margin);
  stack.stones.push_back({1, At(0, 0, 0.05 + 0.02 - 0.01), {}, {}});  // 1 cm into the base
  const analysis::JudgeSelection equilibrium_only{false, false, true};
  const planning::EquilibriumVerdict verdict =
      analysis::JudgeTower(context, stack, equilibrium_only).equilibrium;
  EXPECT_TRUE(verdict.evaluated);
  EXPECT_FALSE(verdict.feasible);
  EXPECT_EQ(verdict.failure.rfind("blocks 'base' and 'top' interpenetrate by ", 0), 0u)
      << verdict.failure;
  ASSERT_EQ(verdict.levels.size(), 2u);
  EXPECT_EQ(verdict.levels[1].stone_id, "top");
  EXPECT_TRUE(std::isnan(verdict.levels[1].min_com_margin));
  EXPECT_EQ(LateralLoadFactor(context, stack), 0.0);
}

TEST(PlanStability, AnUndefinedMarginIsWrittenAsNullAndReadBackAsNaN) {
  Plan plan;
  plan.equilibrium.evaluated = true;
  plan.equilibrium.levels.push_back({"a", std::numeric_limits<double>::quiet_NaN(), 0.2, true});
  plan.placements.resize(1);
  plan.placements[0].stone_id = "a";
  const nlohmann::json json = PlanToJson(plan);
  EXPECT_TRUE(json["stability"]["equilibrium"]["levels"][0]["min_com_margin_m"].is_null());
  const Plan read = PlanFromJson(json, "plan");
  EXPECT_TRUE(std::isnan(read.equilibrium.levels[0].min_com_margin));
  EXPECT_EQ(read.equilibrium.levels[0].level_load_factor, 0.2);
}

TEST(PlanStability, OneJudgeSayingItFallsIsEnough) {
  Plan plan;
  plan.stability.evaluated = plan.stability.stands = true;
  EXPECT_TRUE(StandsByEveryJudge(plan));
  plan.mujoco_stability.evaluated = true;
  EXPECT_FALSE(StandsByEveryJudge(plan));
  plan.mujoco_stability.stands = true;
  plan.equilibrium.evaluated = true;
  EXPECT_FALSE(StandsByEveryJudge(plan));
  plan.equilibrium.feasible = true;
  EXPECT_TRUE(StandsByEveryJudge(plan));
  plan.stability.evaluated = false;
  EXPECT_FALSE(StandsByEveryJudge(plan));
}

}  // namespace
}  // namespace cairn::planning
