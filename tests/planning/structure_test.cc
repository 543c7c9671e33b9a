// Stones on several stones, the wall and the cairn (issue 19): a
// structure's step (StepTarget) bears on what it may and as many as it
// must, stays in its envelope; PlanWall lays a first course on the ground
// and bridges each of its joints, PlanCairn a ring narrowing to one stone;
// the plan document keeps what every stone rests on.
#include <gtest/gtest.h>

#include <string>

#include "engine/core/error.h"
#include "engine/planning/plan.h"
#include "engine/planning/structure_planner.h"
#include "tests/planning/test_stones.h"

namespace cairn::planning {
namespace {

using testing::At;
using testing::MakeBoxStone;

// Two 12 x 8 x 5 cm boxes on the ground, 2 mm apart at x = 0 (pool 0 and
// 1), and the stones to put on them: a 16 cm lintel (2), an 8 x 6 cm block (3).
struct TwoBoxes {
  std::vector<stones::Stone> stones{
      MakeBoxStone("left", {0.12, 0.08, 0.05}),
      MakeBoxStone("right", {0.12, 0.08, 0.05}),
      MakeBoxStone("lintel", {0.16, 0.08, 0.04}),
      MakeBoxStone("short", {0.08, 0.06, 0.04}),
  };
  std::vector<const stones::Stone*> pool() const { return testing::PoolOf(stones); }
  StackState Stack(double margin) const {
    StackState stack;
    for (int i = 0; i < 2; ++i) {
      const double x = i == 0 ? -0.061 : 0.061;
      stack.stones.push_back(StackStone{i,
                                        At(x, 0, 0.025 + margin),
                                        geometry::ComputeSupportPolygon({{x - 0.06, -0.04, 0},
                                                                         {x + 0.06, -0.04, 0},
                                                                         {x + 0.06, 0.04, 0},
                                                                         {x - 0.06, 0.04, 0}},
                                                                        0.002),
                                        {physics::kGround}});
    }
    return stack;
  }
};

StepSearchOptions OverTheJoint(double x) {
  StepSearchOptions options = testing::Step(2, 7, 2);
  options.target.active = true;
  options.target.point = Eigen::Vector2d(x, 0.0);
  options.target.min_supports = 2;
  options.target.counted_supports = {0, 1};
  return options;
}

TEST(StepTarget, AStoneOverAJointBearsOnBothStonesBelow) {
  const TwoBoxes boxes;
  const PlanningContext context(boxes.pool(), PlannerParameters::Default());
  const StackState stack = boxes.Stack(context.parameters().collision_margin);
  const PlacementSearchResult result = SearchNextPlacement(context, stack, {2}, OverTheJoint(0.0));
  ASSERT_TRUE(result.found);
  EXPECT_EQ(result.best.rests_on, (std::vector<int>{0, 1}));
  // Its support is measured from both contacts: it spans the joint.
  double low = 1.0, high = -1.0;
  for (const auto& p : result.best.support.points) {
    low = std::min(low, p.x());
    high = std::max(high, p.x());
  }
  EXPECT_LT(low, -0.03);
  EXPECT_GT(high, 0.03);
  EXPECT_NEAR(result.best.support.centroid.z(), 0.05, 0.003);
  // The stack the next step plans on keeps what it rests on.
  ASSERT_EQ(result.settled.stones.size(), 3u);
  EXPECT_EQ(result.settled.stones[2].rests_on, (std::vector<int>{0, 1}));
  EXPECT_FALSE(IsSingleFile(result.settled));
  EXPECT_EQ(SupportsOf(result.settled, 2), (std::vector<int>{0, 1}));
}

TEST(StepTarget, AStoneOnOneOfTheStonesItMustBridgeIsRejected) {
  const TwoBoxes boxes;
  const PlanningContext context(boxes.pool(), PlannerParameters::Default());
  const StackState stack = boxes.Stack(context.parameters().collision_margin);
  // 7 cm right of the joint, an 8 x 6 cm stone rests on the right box alone
  // (turned any way, it reaches 5 cm from its centre).
  const PlacementSearchResult result = SearchNextPlacement(context, stack, {3}, OverTheJoint(0.07));
  EXPECT_FALSE(result.found);
  EXPECT_EQ(result.summary.rejections.count("too_few_supports"), 1u);
}

TEST(StepTarget, AStoneThatLeavesTheEnvelopeIsRejected) {
  const TwoBoxes boxes;
  const PlanningContext context(boxes.pool(), PlannerParameters::Default());
  const StackState stack = boxes.Stack(context.parameters().collision_margin);
  StepSearchOptions options = OverTheJoint(0.0);
  // 4 cm deep: the 8 cm deep lintel cannot lie in it.
  options.target.envelope =
      Eigen::AlignedBox3d(Eigen::Vector3d(-1, -0.02, -1), Eigen::Vector3d(1, 0.02, 1));
  const PlacementSearchResult result = SearchNextPlacement(context, stack, {2}, options);
  EXPECT_FALSE(result.found);
  EXPECT_EQ(result.summary.rejections.at("outside_structure"), result.summary.tried);
}

TEST(StepTarget, ATowerStepRecordsNoSupportsOfItsOwn) {
  const testing::BoxPool boxes;
  const PlanningContext context(boxes.pool(), PlannerParameters::Default());
  const PlacementSearchResult result =
      SearchNextPlacement(context, StackState{}, {0, 1}, testing::Step(0, 3, 2));
  ASSERT_TRUE(result.found);
  EXPECT_TRUE(result.best.rests_on.empty());
  EXPECT_TRUE(IsSingleFile(result.settled));
}

// Eight near-equal slabs: a 40 cm wall of two courses.
struct Slabs {
  std::vector<stones::Stone> stones;
  Slabs() {
    for (int i = 0; i < 8; ++i) {
      stones.push_back(MakeBoxStone("slab_" + std::to_string(i),
                                    {0.12 + 0.004 * (i % 3), 0.08, 0.045 + 0.002 * (i % 2)}));
    }
  }
  std::vector<const stones::Stone*> pool() const { return testing::PoolOf(stones); }
};

WallRequest SmallWall(int threads) {
  WallRequest request;
  request.library = "slabs";
  request.length = 0.4;
  request.thickness = 0.1;
  request.courses = 2;
  request.seed = 5;
  request.threads = threads;
  request.record_timing = false;
  return request;
}

TEST(PlanWall, LaysACourseOnTheGroundAndBridgesEachOfItsJoints) {
  const Slabs slabs;
  const Plan plan = PlanWall(slabs.pool(), SmallWall(2));
  ASSERT_EQ(plan.outcome, "complete");
  EXPECT_EQ(plan.structure.kind, "wall");
  std::vector<const Placement*> first, second;
  for (const Placement& p : plan.placements) (p.course == 0 ? first : second).push_back(&p);
  ASSERT_GE(first.size(), 3u);
  ASSERT_EQ(second.size(), first.size() - 1);  // one over each joint
  double end = 0.0;
  for (const Placement* p : first) {
    EXPECT_NE(std::find(p->rests_on.begin(), p->rests_on.end(), "ground"), p->rests_on.end())
        << p->stone_id;
    end = std::max(end, p->settled_pose.translation().x() + 0.06);
  }
  EXPECT_GT(end, 0.4 - 0.06 - 0.01);  // filled to within the end gap
  for (const Placement* p : second) {
    int below = 0;
    for (const Placement* q : first)
      below += std::count(p->rests_on.begin(), p->rests_on.end(), q->stone_id);
    EXPECT_GE(below, 2) << p->stone_id << " on " << p->supported_by;
    EXPECT_EQ(std::count(p->rests_on.begin(), p->rests_on.end(), "ground"), 0);
  }
  for (const Placement& p : plan.placements) {
    EXPECT_LT(std::abs(p.settled_pose.translation().y()), 0.05 + 0.01) << p.stone_id;
  }
  EXPECT_TRUE(plan.stability.evaluated);
  EXPECT_TRUE(plan.stability.stands);
  EXPECT_TRUE(plan.equilibrium.feasible);
}

TEST(PlanWall, TheSameForAnyThreadCountAndKeptByThePlanDocument) {
  const Slabs slabs;
  const Plan one = PlanWall(slabs.pool(), SmallWall(1));
  const Plan two = PlanWall(slabs.pool(), SmallWall(2));
  EXPECT_EQ(PlanToJson(one).dump(), PlanToJson(two).dump());
  const Plan read = PlanFromJson(PlanToJson(two), "wall.json");
  ASSERT_EQ(read.placements.size(), two.placements.size());
  for (size_t i = 0; i < read.placements.size(); ++i) {
    EXPECT_EQ(read.placements[i].rests_on, two.placements[i].rests_on);
    EXPECT_EQ(read.placements[i].course, two.placements[i].course);
  }
  EXPECT_EQ(read.structure.kind, "wall");
  EXPECT_EQ(read.structure.courses, 2);
  EXPECT_DOUBLE_EQ(read.structure.thickness, 0.1);
  EXPECT_DOUBLE_EQ(read.structure.length, 0.4);
  // The stack rebuilt from the document bears where the search's did.
  const StackState stack = StackFromPlan(read, slabs.pool());
  for (size_t i = 0; i < read.placements.size(); ++i) {
    std::vector<std::string> names;
    for (const int body : SupportsOf(stack, i)) {
      names.push_back(body < 0 ? "ground" : read.placements[static_cast<size_t>(body)].stone_id);
    }
    EXPECT_EQ(names, read.placements[i].rests_on) << i;
  }
}

CairnRequest SmallCairn() {
  CairnRequest request;
  request.library = "slabs";
  request.base = 3;
  request.count = 6;
  request.seed = 5;
  request.threads = 2;
  request.record_timing = false;
  return request;
}

TEST(PlanCairn, ARingOfThreeThenTwoOverItsJointsThenOneOnTop) {
  const Slabs slabs;
  const Plan plan = PlanCairn(slabs.pool(), SmallCairn());
  ASSERT_EQ(plan.outcome, "complete");
  EXPECT_EQ(plan.structure.kind, "cairn");
  EXPECT_EQ(plan.structure.base, 3);
  EXPECT_EQ(plan.structure.courses, 3);
  EXPECT_EQ(plan.requested_count, 6);
  ASSERT_EQ(plan.placements.size(), 6u);
  std::vector<int> per_course(3, 0);
  for (const Placement& p : plan.placements) ++per_course.at(static_cast<size_t>(p.course));
  EXPECT_EQ(per_course, (std::vector<int>{3, 2, 1}));
  // Every upper stone bears on two stones of the course below it.
  for (const Placement& p : plan.placements) {
    if (p.course == 0) {
      EXPECT_NE(std::find(p.rests_on.begin(), p.rests_on.end(), "ground"), p.rests_on.end());
      continue;
    }
    int below = 0;
    for (const Placement& q : plan.placements) {
      if (q.course == p.course - 1)
        below += std::count(p.rests_on.begin(), p.rests_on.end(), q.stone_id);
    }
    EXPECT_GE(below, 2) << p.stone_id << " on " << p.supported_by;
  }
  // The top stands over the ring's middle, not off to a side.
  const Eigen::Vector3d top = plan.placements.back().center_of_mass;
  EXPECT_LT(top.head<2>().norm(), 0.05);
  EXPECT_TRUE(plan.stability.stands);
  EXPECT_TRUE(plan.equilibrium.feasible);
  const Plan read = PlanFromJson(PlanToJson(plan), "cairn.json");
  EXPECT_EQ(read.structure.base, 3);
  EXPECT_EQ(read.structure.courses, 3);
}

std::string CairnError(const CairnRequest& request) {
  try {
    CheckCairnRequest(request);
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

TEST(PlanCairn, ABadRequestSaysWhatTheBaseCarries) {
  CairnRequest request = SmallCairn();
  EXPECT_EQ(CairnError(request), "");
  request.base = 1;
  EXPECT_EQ(CairnError(request), "cairn: the base needs 2 to 64 stones, not 1");
  request = SmallCairn();
  request.count = 7;
  EXPECT_EQ(CairnError(request), "cairn: a base of 3 carries 3 to 6 stones in all, not 7");
  request.count = 2;
  EXPECT_EQ(CairnError(request), "cairn: a base of 3 carries 3 to 6 stones in all, not 2");
}

std::string WallError(const WallRequest& request) {
  try {
    CheckWallRequest(request);
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

TEST(PlanWall, ABadRequestNamesItsField) {
  WallRequest request = SmallWall(1);
  EXPECT_EQ(WallError(request), "");
  request.length = 0.0;
  EXPECT_EQ(WallError(request), "wall: length must be a positive number of metres");
  request = SmallWall(1);
  request.thickness = std::nan("");
  EXPECT_EQ(WallError(request), "wall: thickness must be a positive number of metres");
  request = SmallWall(1);
  request.courses = 0;
  EXPECT_EQ(WallError(request), "wall: courses must be at least 1");
}

TEST(PlanDocument, AStructureAndWhatEachStoneRestsOnAreChecked) {
  const Slabs slabs;
  WallRequest request = SmallWall(2);
  request.courses = 1;
  request.evaluate_stability = false;
  const nlohmann::json wall = PlanToJson(PlanWall(slabs.pool(), request));
  nlohmann::json bad = wall;
  bad["structure"]["kind"] = "dome";
  EXPECT_EQ(testing::PlanReadError(bad),
            "plan: structure: structure 'dome' is not one of tower, wall, cairn");
  bad = wall;
  bad["placements"][0]["rests_on"] = {""};
  EXPECT_EQ(testing::PlanReadError(bad),
            "plan: placements[0]: 'rests_on' must list stone ids and \"ground\"");
  bad = wall;
  bad["placements"][0]["rests_on"] = {"slab_9"};
  const Plan plan = PlanFromJson(bad, "plan");
  try {
    StackFromPlan(plan, slabs.pool());
    FAIL() << "no error";
  } catch (const InputError& error) {
    EXPECT_EQ(std::string(error.what()), "plan: stone '" + plan.placements[0].stone_id +
                                             "' rests on 'slab_9', which is not placed before it");
  }
}

}  // namespace
}  // namespace cairn::planning
