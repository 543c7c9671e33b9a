// Whole towers from analytic stones: determinism, verticality, the plan file.
#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "engine/core/error.h"
#include "engine/planning/plan.h"
#include "engine/planning/tower_planner.h"
#include "tests/planning/test_stones.h"

namespace cairn::planning {
namespace {

namespace fs = std::filesystem;

std::string Slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

fs::path TempDir() {
  const fs::path dir = fs::path(CAIRN_BINARY_DIR) / "tests" / "planning" / "tmp";
  fs::create_directories(dir);
  return dir;
}

TowerRequest Request(int threads, unsigned long long seed = 5) {
  TowerRequest request;
  request.library = "analytic";
  request.count = 3;
  request.seed = seed;
  request.threads = threads;
  request.record_timing = false;
  request.parameters.restarts = 3;
  request.parameters.verdict_duration = 1.0;
  return request;
}

TEST(TowerPlanner, SameSeedTwiceGivesByteIdenticalPlanJson) {
  testing::BoxPool boxes;
  const fs::path a = TempDir() / "same_seed_a.json";
  const fs::path b = TempDir() / "same_seed_b.json";
  WritePlan(PlanTower(boxes.pool(), Request(2)), a);
  WritePlan(PlanTower(boxes.pool(), Request(2)), b);
  const std::string first = Slurp(a);
  EXPECT_FALSE(first.empty());
  EXPECT_EQ(first, Slurp(b));
}

TEST(TowerPlanner, OneAndTwoThreadsGiveIdenticalPlacements) {
  testing::BoxPool boxes;
  const Plan one = PlanTower(boxes.pool(), Request(1));
  const Plan two = PlanTower(boxes.pool(), Request(2));
  ASSERT_EQ(one.placements.size(), 3u);
  EXPECT_EQ(PlanToJson(one).dump(), PlanToJson(two).dump());
  // Another seed may choose otherwise, but is just as reproducible.
  EXPECT_EQ(PlanToJson(PlanTower(boxes.pool(), Request(1, 6))).dump(),
            PlanToJson(PlanTower(boxes.pool(), Request(2, 6))).dump());
}

TEST(TowerPlanner, EachStoneRestsOnTheOneBelowAndTouchesNothingElse) {
  testing::BoxPool boxes;
  TowerRequest request = Request(0);
  request.count = 4;
  const Plan plan = PlanTower(boxes.pool(), request);
  ASSERT_EQ(plan.outcome, "complete");
  ASSERT_EQ(plan.placements.size(), 4u);
  EXPECT_EQ(plan.placements[0].supported_by, "ground");
  for (size_t i = 1; i < plan.placements.size(); ++i) {
    EXPECT_EQ(plan.placements[i].supported_by, plan.placements[i - 1].stone_id);
    EXPECT_GT(plan.placements[i].center_of_mass.z(), plan.placements[i - 1].center_of_mass.z());
  }
  const auto contacts = StackContacts(PlanningContext(boxes.pool(), request.parameters),
                                      StackFromPlan(plan, boxes.pool()));
  ASSERT_EQ(contacts.size(), 4u);
  EXPECT_EQ(contacts[0], (std::vector<int>{physics::kGround, 1}));
  EXPECT_EQ(contacts[1], (std::vector<int>{0, 2}));
  EXPECT_EQ(contacts[2], (std::vector<int>{1, 3}));
  EXPECT_EQ(contacts[3], (std::vector<int>{2}));
  EXPECT_TRUE(plan.stability.evaluated);
  EXPECT_TRUE(plan.stability.stands);
  // The pebble, if chosen at all, is not put under a flat slab.
  for (size_t i = 0; i + 1 < plan.placements.size(); ++i) {
    EXPECT_NE(plan.placements[i].stone_id, "pebble_d");
  }
}

TEST(TowerPlanner, CostsAreOfOrderOne) {
  testing::BoxPool boxes;
  const Plan plan = PlanTower(boxes.pool(), Request(0));
  for (const Placement& p : plan.placements) {
    EXPECT_GT(p.cost.total, 0.01) << p.stone_id;
    EXPECT_LT(p.cost.total, 3.0) << p.stone_id;
    EXPECT_GT(p.candidates.tried, 0);
    EXPECT_GE(p.candidates.tried, p.candidates.valid);
  }
}

TEST(TowerPlanner, TheWeightedTermsAddUpToEachPlacementsTotal) {
  // Every face shows WeightedTerms; the planner's total must be their sum,
  // mass and top terms included (a tooltip once summed four of six).
  testing::BoxPool boxes;
  TowerRequest request = Request(0);
  request.parameters.w_mass = 0.2;
  request.parameters.w_top = 0.1;
  const Plan plan = PlanTower(boxes.pool(), request);
  ASSERT_FALSE(plan.placements.empty());
  bool some_mass_or_top = false;
  for (const Placement& p : plan.placements) {
    double sum = 0.0;
    for (const WeightedTerm& term : WeightedTerms(p.cost, plan.parameters)) sum += term.weighted;
    EXPECT_EQ(sum, p.cost.total) << p.stone_id;
    EXPECT_EQ(WeightedTotal(p.cost, plan.parameters), p.cost.total) << p.stone_id;
    some_mass_or_top = some_mass_or_top || p.cost.mass_term > 0.0 || p.cost.top_term > 0.0;
  }
  EXPECT_TRUE(some_mass_or_top) << "the test must exercise Cairn's two terms";
  EXPECT_STREQ(WeightedTerms({}, plan.parameters)[4].name, "mass");
}

TEST(TowerPlanner, ACancelStopsTheSearchAndKeepsWhatWasPlaced) {
  testing::BoxPool boxes;
  std::atomic<bool> cancel{false};
  TowerRequest request = Request(2);
  request.cancel = &cancel;
  int searches = 0;
  // Raised while the first stone is reported: the second search stops
  // before any candidate runs.
  const Plan plan = PlanTower(boxes.pool(), request, [&](const StepEvent&) {
    ++searches;
    cancel = true;
  });
  EXPECT_EQ(searches, 1);
  EXPECT_EQ(plan.outcome, "cancelled");
  ASSERT_EQ(plan.placements.size(), 1u);
  const Plan full = PlanTower(boxes.pool(), Request(2));
  EXPECT_EQ(plan.placements[0].stone_id, full.placements[0].stone_id);

  cancel = true;  // raised before the call: nothing is searched
  const Plan none = PlanTower(boxes.pool(), request);
  EXPECT_EQ(none.outcome, "cancelled");
  EXPECT_TRUE(none.placements.empty());
}

TEST(TowerPlanner, CountLargerThanThePoolIsRefused) {
  testing::BoxPool boxes;
  TowerRequest request = Request(1);
  request.count = 6;
  try {
    PlanTower(boxes.pool(), request);
    FAIL() << "no error";
  } catch (const InputError& error) {
    EXPECT_STREQ(error.what(), "count 6: larger than the pool of 5 stones");
  }
}

TEST(PlanFile, WriteReadWriteIsByteIdentical) {
  testing::BoxPool boxes;
  TowerRequest request = Request(0);
  request.record_timing = true;
  Plan plan = PlanTower(boxes.pool(), request);
  plan.placements[0].status = PlacementStatus::kLocked;
  const fs::path a = TempDir() / "roundtrip_a.json";
  const fs::path b = TempDir() / "roundtrip_b.json";
  WritePlan(plan, a);
  const Plan read = ReadPlan(a);
  EXPECT_EQ(read.placements.size(), plan.placements.size());
  EXPECT_EQ(read.placements[0].status, PlacementStatus::kLocked);
  EXPECT_TRUE(read.placements[1].pose.isApprox(plan.placements[1].pose, 1e-15));
  // Everything survives the round trip exactly except the last bit of a
  // rotation (quaternion -> matrix -> quaternion), so compare poses apart.
  auto without_poses = [](const Plan& p) {
    nlohmann::json j = PlanToJson(p);
    for (auto& placement : j["placements"]) {
      placement.erase("pose");
      placement.erase("settled_pose");
    }
    return j.dump();
  };
  EXPECT_EQ(without_poses(read), without_poses(plan));
  for (size_t i = 0; i < plan.placements.size(); ++i) {
    EXPECT_TRUE(read.placements[i].settled_pose.isApprox(plan.placements[i].settled_pose, 1e-15));
  }
  WritePlan(read, b);
  EXPECT_EQ(PoseToJson(ReadPlan(b).placements[2].pose)["position"],
            PoseToJson(plan.placements[2].pose)["position"]);
  const std::string text = Slurp(a);
  EXPECT_NE(text.find("\"schema\": \"cairn.plan/1\""), std::string::npos);
  EXPECT_NE(text.find("\"time_s\""), std::string::npos);
}

TEST(PlanFile, ReadErrorsNameTheFile) {
  const fs::path missing = TempDir() / "no_such_plan.json";
  try {
    ReadPlan(missing);
    FAIL();
  } catch (const InputError& error) {
    EXPECT_EQ(std::string(error.what()), missing.string() + ": cannot read plan file");
  }
  const fs::path wrong = TempDir() / "wrong_schema.json";
  std::ofstream(wrong) << R"({"schema": "cairn.plan/0"})";
  try {
    ReadPlan(wrong);
    FAIL();
  } catch (const InputError& error) {
    EXPECT_EQ(std::string(error.what()),
              wrong.string() + ": schema 'cairn.plan/0' is not cairn.plan/1");
  }
  const fs::path broken = TempDir() / "broken.json";
  std::ofstream(broken) << "{\"schema\": ";
  EXPECT_THROW(ReadPlan(broken), InputError);
}

TEST(PlannerParameters, PaperPresetIsTableOne) {
  const PlannerParameters p = PlannerParameters::Paper();
  EXPECT_EQ(p.w_area, 0.179);
  EXPECT_EQ(p.w_energy, 0.472);
  EXPECT_EQ(p.w_distance, 0.094);
  EXPECT_EQ(p.w_normal, 0.255);
  EXPECT_EQ(p.restarts, 5);
  EXPECT_EQ(p.min_support_area, 1e-5);
  EXPECT_EQ(p.attraction_force, 100.0);
  EXPECT_EQ(p.stable_kinetic_energy, 20.0);
  EXPECT_DOUBLE_EQ(p.initial_angle, M_PI / 4);
  EXPECT_EQ(p.friction, 0.1);
  EXPECT_NO_THROW(p.Validate());
  EXPECT_NO_THROW(PlannerParameters::Default().Validate());
}

TEST(PlannerParameters, SetByNameOrPaperAlias) {
  PlannerParameters p;
  p.Set("w1", "0.2");
  p.Set("restarts", "7");
  p.Set("E_kin_stable", "0.5");
  EXPECT_EQ(p.w_area, 0.2);
  EXPECT_EQ(p.restarts, 7);
  EXPECT_EQ(p.stable_kinetic_energy, 0.5);
  try {
    p.Set("w9", "1");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "parameter 'w9': unknown");
  }
  try {
    p.Set("restarts", "many");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "parameter 'restarts': 'many' is not an integer");
  }
}

TEST(PlannerParameters, JsonRoundTripsAndBadFilesAreOneLineErrors) {
  PlannerParameters p = PlannerParameters::Paper();
  p.w_normal = 0.3;
  const PlannerParameters back =
      ParametersFromJson(ParametersToJson(p), PlannerParameters::Default(), "test");
  EXPECT_EQ(ParametersToJson(back), ParametersToJson(p));
  const fs::path bad = TempDir() / "bad_params.json";
  std::ofstream(bad) << "{\"w1\": 0.2,";
  try {
    ReadParametersFile(bad.string(), PlannerParameters::Default());
    FAIL();
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind(bad.string() + ": not valid JSON (", 0), 0u) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
  }
  const fs::path unknown = TempDir() / "unknown_params.json";
  std::ofstream(unknown) << R"({"w1": 0.2, "wobble": 3})";
  try {
    ReadParametersFile(unknown.string(), PlannerParameters::Default());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), unknown.string() + ": unknown parameter 'wobble'");
  }
  const fs::path negative = TempDir() / "negative_params.json";
  std::ofstream(negative) << R"({"restarts": 0})";
  try {
    ReadParametersFile(negative.string(), PlannerParameters::Default());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), negative.string() + ": parameter 'restarts': must be >= 1");
  }
}

}  // namespace
}  // namespace cairn::planning

namespace cairn::planning {
namespace {

// A heavy square pyramid and a lighter box. Greedy (heaviest first, no top
// term) puts the pyramid at the bottom, and nothing rests on its point; the
// tower search backs up and puts the box first.
TEST(TowerPlanner, BacktracksWhenNothingRestsOnTheGreedyChoice) {
  geometry::TriangleMesh pyramid;
  pyramid.vertices = {
      {-0.06, -0.06, 0}, {0.06, -0.06, 0}, {0.06, 0.06, 0}, {-0.06, 0.06, 0}, {0, 0, 0.08}};
  pyramid.faces = {{0, 2, 1}, {0, 3, 2}, {0, 1, 4}, {1, 2, 4}, {2, 3, 4}, {3, 0, 4}};
  const std::vector<stones::Stone> stones{
      testing::MakeAnalyticStone("pyramid", pyramid),
      testing::MakeBoxStone("box", {0.09, 0.09, 0.04}),
  };
  ASSERT_GT(stones[0].mass.mass, stones[1].mass.mass);
  const std::vector<const stones::Stone*> pool{&stones[0], &stones[1]};
  TowerRequest request = Request(1);
  request.count = 2;
  request.parameters.w_top = 0.0;
  request.parameters.w_mass = 10.0;
  request.parameters.max_searches_per_stone = 1;  // greedy
  request.parameters.retry_rounds = 0;            // back up at once
  const Plan greedy = PlanTower(pool, request);
  EXPECT_EQ(greedy.outcome, "no feasible pose at step 1");
  ASSERT_EQ(greedy.placements.size(), 1u);
  EXPECT_EQ(greedy.placements[0].stone_id, "pyramid");
  EXPECT_EQ(greedy.backtracks, 0);

  request.parameters.max_searches_per_stone = 3;
  const Plan searched = PlanTower(pool, request);
  EXPECT_EQ(searched.outcome, "complete");
  ASSERT_EQ(searched.placements.size(), 2u);
  EXPECT_EQ(searched.placements[0].stone_id, "box");
  EXPECT_EQ(searched.placements[1].stone_id, "pyramid");
  EXPECT_EQ(searched.backtracks, 1);
  EXPECT_TRUE(searched.stability.stands);
  // The record survives the plan file.
  EXPECT_EQ(PlanFromJson(PlanToJson(searched), "plan").backtracks, 1);
}

// Nothing rests on a pyramid's point: no tower of two exists. The bounded
// search ends without one, starts over with a fresh seed tower_restarts
// times, and reports the deepest tower (one stone) and how often it began.
TEST(TowerPlanner, AFailedTowerSearchStartsOverWithFreshSeeds) {
  geometry::TriangleMesh pyramid;
  pyramid.vertices = {
      {-0.06, -0.06, 0}, {0.06, -0.06, 0}, {0.06, 0.06, 0}, {-0.06, 0.06, 0}, {0, 0, 0.08}};
  pyramid.faces = {{0, 2, 1}, {0, 3, 2}, {0, 1, 4}, {1, 2, 4}, {2, 3, 4}, {3, 0, 4}};
  const std::vector<stones::Stone> stones{testing::MakeAnalyticStone("pyramid_a", pyramid),
                                          testing::MakeAnalyticStone("pyramid_b", pyramid)};
  const std::vector<const stones::Stone*> pool{&stones[0], &stones[1]};
  TowerRequest request = Request(1);
  request.count = 2;
  request.parameters.max_searches_per_stone = 2;
  request.parameters.retry_rounds = 0;
  request.parameters.tower_restarts = 2;
  std::vector<int> attempts;
  const Plan plan = PlanTower(pool, request, [&](const StepEvent& event) {
    const int attempt = event.search.tower_attempt;
    if (attempts.empty() || attempts.back() != attempt) attempts.push_back(attempt);
  });
  EXPECT_EQ(plan.outcome, "no feasible pose at step 1");
  EXPECT_EQ(plan.placements.size(), 1u);
  EXPECT_EQ(plan.tower_restarts, 2);
  EXPECT_EQ(attempts, (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(PlanFromJson(PlanToJson(plan), "plan").tower_restarts, 2);

  request.parameters.tower_restarts = 0;
  EXPECT_EQ(PlanTower(pool, request).tower_restarts, 0);
}

}  // namespace
}  // namespace cairn::planning
