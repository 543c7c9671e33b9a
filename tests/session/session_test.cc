// Session without any window: every edit undoes and redoes, the planner runs
// in the background and can be cancelled, the simulation only moves at the
// sync point, and a bad project file leaves the current work untouched.
#include "engine/session/session.h"

#include <gtest/gtest.h>

#include <chrono>

#include "engine/core/atomic_file.h"
#include "tests/studio/test_library.h"

namespace cairn::session {
namespace {

namespace fs = std::filesystem;
using planning::PlacementStatus;

// Small searches keep the tests quick; the planner's own tests cover quality.
void UseQuickPlanner(Session& state) {
  planning::PlannerParameters parameters = planning::PlannerParameters::Default();
  parameters.restarts = 2;
  state.SetPlannerParameters(parameters, 3);
}

fs::path StateFolder() {
  return fs::path(CAIRN_BINARY_DIR) / "test-output" / "session" / "state";
}

// A design placed by hand (no planner): `count` stones side by side on the ground.
struct HandState {
  Session state{StateFolder()};
  explicit HandState(int count) {
    EXPECT_TRUE(state.LoadLibrary(studio::testing::TestLibraryFolder()));
    UseQuickPlanner(state);
    for (int i = 0; i < count; ++i) {
      const stones::Stone& stone = state.stones()[static_cast<size_t>(i)];
      Eigen::AlignedBox3d box;
      for (const Eigen::Vector3d& v : stone.mesh.vertices) box.extend(v);
      Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
      pose.translation() = Eigen::Vector3d(0.3 * i, 0.0, -box.min().z() + 0.0005);
      state.Place(stone.id, pose);
    }
  }
};

struct PlannedState {
  Session state{StateFolder()};
  explicit PlannedState(int count) {
    EXPECT_TRUE(state.LoadLibrary(studio::testing::TestLibraryFolder()));
    UseQuickPlanner(state);
    state.SetTowerCount(count);
    state.PlanTower();
    state.WaitForJob();
  }
};

TEST(Session, PlanTowerProposesGhostsToAcceptOrReject) {
  PlannedState planned(2);
  Session& state = planned.state;
  // The planner may stop early (its outcome is logged); it proposes at least the base.
  ASSERT_GE(state.placements().size(), 1u) << state.log().back().text;
  for (const auto& placement : state.placements()) {
    EXPECT_EQ(placement.status, PlacementStatus::kProposed);
    EXPECT_GT(placement.cost.total, 0.0);
    EXPECT_GT(placement.candidates.tried, 0);
  }
  EXPECT_EQ(state.placements()[0].supported_by, "ground");
  const size_t proposed = state.placements().size();
  state.Accept(0);
  EXPECT_EQ(state.placements()[0].status, PlacementStatus::kAccepted);
  state.RejectAllProposals();
  ASSERT_EQ(state.placements().size(), 1u);
  state.Undo();
  ASSERT_EQ(state.placements().size(), proposed);
  state.Undo();
  EXPECT_EQ(state.placements()[0].status, PlacementStatus::kProposed);
  state.Redo();
  state.Redo();
  EXPECT_EQ(state.placements().size(), 1u);
  // Proposing next keeps the accepted stone and plans above it.
  state.ProposeNext();
  state.WaitForJob();
  EXPECT_EQ(state.placements()[0].status, PlacementStatus::kAccepted);
  if (state.placements().size() == 2u) {
    EXPECT_EQ(state.placements()[1].status, PlacementStatus::kProposed);
    EXPECT_EQ(state.placements()[1].step, 1);
    EXPECT_EQ(state.placements()[1].supported_by, state.placements()[0].stone_id);
  } else {
    EXPECT_NE(state.log().back().text.find("nothing proposed"), std::string::npos);
  }
}

TEST(Session, EveryEditUndoesAndRedoes) {
  HandState hand(3);
  Session& state = hand.state;
  ASSERT_EQ(state.placements().size(), 3u);
  const auto original = state.placements();

  state.Translate(1, {0.01, 0.0, 0.0});
  EXPECT_NEAR(state.placements()[1].settled_pose.translation().x(),
              original[1].settled_pose.translation().x() + 0.01, 1e-12);
  state.Rotate(2, Eigen::Vector3d::UnitZ(), 0.5);
  EXPECT_FALSE(state.placements()[2].settled_pose.isApprox(original[2].settled_pose));
  state.Reorder(1, +1);
  EXPECT_EQ(state.placements()[1].stone_id, original[2].stone_id);
  state.SetLocked(0, true);
  EXPECT_EQ(state.placements()[0].status, PlacementStatus::kLocked);
  state.Remove(2);
  EXPECT_EQ(state.placements().size(), 2u);
  project::StoneOverride heavy;
  heavy.density = 3000;
  const double mass_before = state.FindStone(original[0].stone_id)->mass.mass;
  state.SetOverride(original[0].stone_id, heavy);
  EXPECT_GT(state.FindStone(original[0].stone_id)->mass.mass, mass_before);

  for (int i = 0; i < 6; ++i) state.Undo();
  EXPECT_EQ(state.UndoLabel(), "Place " + original[2].stone_id);
  ASSERT_EQ(state.placements().size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(state.placements()[i].stone_id, original[i].stone_id);
    EXPECT_TRUE(state.placements()[i].settled_pose.isApprox(original[i].settled_pose, 1e-15));
    EXPECT_EQ(state.placements()[i].status, original[i].status);
  }
  EXPECT_DOUBLE_EQ(state.FindStone(original[0].stone_id)->mass.mass, mass_before);
  for (int i = 0; i < 6; ++i) state.Redo();
  EXPECT_EQ(state.placements().size(), 2u);
  EXPECT_EQ(state.placements()[0].status, PlacementStatus::kLocked);
  EXPECT_FALSE(state.CanRedo());
}

TEST(Session, CancelReturnsAtOnceAndDiscardsTheResult) {
  Session state(StateFolder());
  ASSERT_TRUE(state.LoadLibrary(studio::testing::TestLibraryFolder()));
  state.SetTowerCount(5);
  state.PlanTower();
  ASSERT_TRUE(state.job().running());
  const auto start = std::chrono::steady_clock::now();
  state.CancelJob();
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::milliseconds(50));
  EXPECT_FALSE(state.job().running());
  state.Sync(0.016);
  EXPECT_TRUE(state.placements().empty());
}

TEST(Session, AResultForAnOlderDesignIsDiscarded) {
  HandState hand(1);
  Session& state = hand.state;
  state.ProposeNext();
  state.Translate(0, {0.0, 0.0, 0.001});  // the design changes while planning
  state.WaitForJob();
  EXPECT_EQ(state.placements().size(), 1u);
  EXPECT_EQ(state.log().back().level, LogEntry::Level::kWarning);
}

TEST(Session, SimulationMovesOnlyAtTheSyncPoint) {
  HandState hand(2);
  Session& state = hand.state;
  state.RequestSimulation(SimulationRequest::kPlay);
  EXPECT_FALSE(state.simulation().playing);  // recorded, not applied
  state.Sync(0.25);
  EXPECT_TRUE(state.simulation().playing);
  EXPECT_NEAR(state.simulation().time, 0.25, 1.0 / 240.0);
  state.RequestSimulation(SimulationRequest::kPause);
  state.Sync(0.25);
  const double paused_at = state.simulation().time;
  state.Sync(0.25);
  EXPECT_EQ(state.simulation().time, paused_at);
  state.RequestSimulation(SimulationRequest::kStep);
  state.Sync(0.0);
  EXPECT_NEAR(state.simulation().time, paused_at + 1.0 / 240.0, 1e-12);
  state.RequestSimulation(SimulationRequest::kReset);
  state.Sync(0.0);
  EXPECT_EQ(state.simulation().time, 0.0);
  EXPECT_TRUE(state.DisplayPose(1).isApprox(state.placements()[1].settled_pose));
}

TEST(Session, DropTestGivesAVerdictPerStone) {
  HandState hand(2);
  Session& state = hand.state;
  state.DropTest();
  state.WaitForJob();
  ASSERT_TRUE(state.drop_test().has_value());
  const auto& verdict = state.drop_test()->verdict;
  EXPECT_TRUE(verdict.evaluated);
  ASSERT_EQ(verdict.stones.size(), 2u);
  // Two stones lying flat side by side on the ground stand.
  EXPECT_TRUE(verdict.stands) << verdict.stones[0].max_displacement;
  EXPECT_TRUE(state.simulation().playing);
}

TEST(Session, ABadProjectFileLeavesTheCurrentWorkUntouched) {
  HandState hand(1);
  Session& state = hand.state;
  const fs::path folder = fs::path(CAIRN_BINARY_DIR) / "test-output" / "session" / "open";
  fs::create_directories(folder);
  ASSERT_TRUE(state.Save(folder / "good.cairn"));
  state.Translate(0, {0.02, 0, 0});
  const auto before = state.placements();
  WriteFileAtomically(folder / "bad.cairn", "{ not json");
  nlohmann::json newer = project::ProjectToJson(state.project());
  newer["schema"] = "cairn.project/9";
  WriteFileAtomically(folder / "newer.cairn", newer.dump());
  for (const char* name : {"bad.cairn", "newer.cairn", "missing.cairn"}) {
    EXPECT_FALSE(state.Open(folder / name));
    EXPECT_EQ(state.log().back().level, LogEntry::Level::kError);
    EXPECT_NE(state.log().back().text.find(name), std::string::npos) << state.log().back().text;
    ASSERT_EQ(state.placements().size(), before.size());
    EXPECT_TRUE(state.placements()[0].settled_pose.isApprox(before[0].settled_pose, 0));
    EXPECT_TRUE(state.dirty());
    EXPECT_TRUE(state.CanUndo());
    if (std::string(name) == "newer.cairn") {
      EXPECT_NE(state.log().back().text.find("newer Cairn"), std::string::npos);
    }
  }
  // The good file opens, with the poses it was saved with.
  ASSERT_TRUE(state.Open(folder / "good.cairn"));
  EXPECT_FALSE(state.dirty());
  EXPECT_NEAR(state.placements()[0].settled_pose.translation().x(),
              before[0].settled_pose.translation().x() - 0.02, 1e-12);
}

TEST(Session, ImportedFilesJoinTheLibraryAndBadOnesAreRefusedWithAReason) {
  Session state(StateFolder());
  ASSERT_TRUE(state.LoadLibrary(studio::testing::TestLibraryFolder()));
  const size_t before = state.stones().size();
  const fs::path folder = fs::path(CAIRN_BINARY_DIR) / "test-output" / "session" / "import";
  fs::create_directories(folder);
  // A copy of a library stone under a new name imports; a non-mesh is refused.
  fs::copy_file(studio::testing::TestLibraryFolder() / "limestone_000.obj",
                folder / "extra_stone.obj", fs::copy_options::overwrite_existing);
  WriteFileAtomically(folder / "broken.obj", "this is not a mesh\n");
  EXPECT_EQ(state.ImportFiles({folder / "extra_stone.obj", folder / "broken.obj"}, "m"), 1);
  EXPECT_EQ(state.stones().size(), before + 2);
  const stones::Stone* extra = state.FindStone("extra_stone");
  ASSERT_NE(extra, nullptr);
  EXPECT_GT(extra->mass.mass, 0.0);
  EXPECT_EQ(state.FindStone("broken")->status, stones::StoneStatus::kRefused);
  // The same id again is refused, the library unchanged.
  EXPECT_EQ(state.ImportFiles({folder / "extra_stone.obj"}, "m"), 0);
  EXPECT_EQ(state.stones().size(), before + 2);
}

}  // namespace
}  // namespace cairn::session
