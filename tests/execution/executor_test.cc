// The execution module: approval gates, stop, stale approvals, rejections,
// the journal, and the sim cell that outlives its process. Every test runs
// the real executor on a real sim cell (a Bullet reality world).
#include "engine/execution/executor.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>

#include "engine/core/error.h"
#include "engine/execution/journal.h"
#include "engine/execution/measurement.h"
#include "engine/execution/sim_driver.h"
#include "tests/execution/test_cell.h"

namespace cairn::execution {
namespace {

namespace fs = std::filesystem;
constexpr double kDeg = M_PI / 180.0;

using testing::FastSettings;
using testing::Slabs;

// The sim driver with every motion command counted: the real cell moves, the
// count proves when it was told to.
class CountingDriver : public SimDriver {
 public:
  using SimDriver::SimDriver;
  DriverResult Pick(int stone, const Eigen::Isometry3d& pose) override {
    ++motions;
    return SimDriver::Pick(stone, pose);
  }
  DriverResult Carry(const Eigen::Isometry3d& target) override {
    ++motions;
    return SimDriver::Carry(target);
  }
  DriverResult Place(const Eigen::Isometry3d& target) override {
    ++motions;
    return SimDriver::Place(target);
  }
  int motions = 0;
};

// One executor on the slabs with the truth sensor (with noise, so that every
// measurement differs) and the measured judge, as a real cell would judge.
struct Cell {
  explicit Cell(int count = 2, JournalWriter* journal = nullptr, fs::path cell_file = {})
      : settings(FastSettings(count)),
        robot(slabs.all(), settings.planner, settings.reality, settings.placement, cell_file),
        sensor(PoseNoise{0.0005, 0.2 * kDeg}),
        judge(slabs.all(), settings.tolerance) {
    robot.Connect();
    executor = std::make_unique<Executor>(
        slabs.all(), settings, robot,
        [this](const std::vector<Eigen::Isometry3d>& priors, std::uint64_t seed) {
          return sensor.Measure(robot.reality(), priors, seed);
        },
        judge, 7, 0, journal);
  }
  Slabs slabs;
  ExecutionSettings settings;
  CountingDriver robot;
  TruthMeasurement sensor;
  MeasuredJudge judge;
  std::unique_ptr<Executor> executor;
};

std::string MessageOf(const std::function<void()>& action) {
  try {
    action();
  } catch (const InputError& error) {
    return error.what();
  }
  return "(nothing thrown)";
}

TEST(Executor, TheRobotGetsNoMotionBeforeApprovalAndNoneAfterStop) {
  Cell cell;
  Executor& executor = *cell.executor;
  ASSERT_EQ(executor.Advance(), ExecutorStatus::kAwaitingApproval);
  ASSERT_NE(executor.pending(), nullptr);
  EXPECT_EQ(executor.pending()->step, 0);
  EXPECT_EQ(cell.robot.motions, 0) << "the driver moved before the operator approved";
  // Asking again changes nothing: still waiting, still not moved.
  EXPECT_EQ(executor.Advance(), ExecutorStatus::kAwaitingApproval);
  EXPECT_EQ(cell.robot.motions, 0);

  executor.Approve(ApprovalOf(*executor.pending(), "ada"));
  ASSERT_EQ(executor.Advance(), ExecutorStatus::kAwaitingApproval);
  EXPECT_EQ(executor.record().stacked, 1);
  EXPECT_EQ(executor.record().steps.at(0).approved_by, "ada");
  EXPECT_EQ(executor.record().steps.at(0).state, PlacementState::kPlaced);
  const int after_first = cell.robot.motions;
  EXPECT_EQ(after_first, 3);  // pick, carry, place

  // Stop while the second placement awaits approval, then try to approve it.
  const ApprovalRequest second = *executor.pending();
  executor.Stop();
  EXPECT_EQ(executor.Advance(), ExecutorStatus::kStopped);
  EXPECT_EQ(executor.pending(), nullptr);
  EXPECT_EQ(MessageOf([&] { executor.Approve(ApprovalOf(second, "ada")); }),
            "no placement is awaiting approval");
  EXPECT_EQ(executor.Advance(), ExecutorStatus::kStopped);
  EXPECT_EQ(cell.robot.motions, after_first) << "the driver moved after Stop";
  EXPECT_TRUE(cell.robot.ReadState().stopped);

  // Resumed: measured afresh and asked again; nothing moves until approved.
  executor.Resume();
  ASSERT_EQ(executor.Advance(), ExecutorStatus::kAwaitingApproval);
  EXPECT_EQ(cell.robot.motions, after_first);
  executor.Approve(ApprovalOf(*executor.pending(), "ada"));
  EXPECT_EQ(executor.Advance(), ExecutorStatus::kFinished);
  EXPECT_EQ(executor.record().stacked, 2);
  EXPECT_EQ(executor.record().outcome, "complete");
}

TEST(Executor, AStaleApprovalIsRefusedWithItsExactMessage) {
  Cell cell;
  Executor& executor = *cell.executor;
  ASSERT_EQ(executor.Advance(), ExecutorStatus::kAwaitingApproval);
  const ApprovalRequest shown = *executor.pending();

  // Another step, another revision: each refused by name.
  Approval wrong_step = ApprovalOf(shown, "ada");
  wrong_step.step = 1;
  EXPECT_EQ(MessageOf([&] { executor.Approve(wrong_step); }),
            "approval of step 1 does not match the placement awaiting approval (step 0)");
  Approval old_plan = ApprovalOf(shown, "ada");
  old_plan.plan_revision = "0123456789abcdef";
  EXPECT_EQ(MessageOf([&] { executor.Approve(old_plan); }),
            "approval of step 0 is stale: the plan was revised (approved 0123456789abcdef, now " +
                shown.plan_revision + ")");

  // A re-measure (stop, resume) changes the measured state: the approval of
  // what was shown before is void, and the operator is asked again.
  executor.Stop();
  executor.Advance();
  executor.Resume();
  ASSERT_EQ(executor.Advance(), ExecutorStatus::kAwaitingApproval);
  const ApprovalRequest now = *executor.pending();
  ASSERT_NE(now.state_hash, shown.state_hash);
  EXPECT_EQ(MessageOf([&] { executor.Approve(ApprovalOf(shown, "ada")); }),
            "approval of step 0 is stale: the measured state changed since it was shown "
            "(approved " +
                shown.state_hash + ", now " + now.state_hash + ")");
  EXPECT_EQ(cell.robot.motions, 0);
  executor.Approve(ApprovalOf(now, "ada"));
  EXPECT_EQ(executor.Advance(), ExecutorStatus::kAwaitingApproval);
  EXPECT_EQ(executor.record().stacked, 1);
}

TEST(Executor, RejectSkipsOrReplansWithoutTheStone) {
  Cell cell(2);
  Executor& executor = *cell.executor;
  ASSERT_EQ(executor.Advance(), ExecutorStatus::kAwaitingApproval);
  const std::string first = executor.pending()->stone_id;
  executor.Reject(0, RejectChoice::kReplanWithout, "ada");
  ASSERT_EQ(executor.Advance(), ExecutorStatus::kAwaitingApproval);
  const std::string second = executor.pending()->stone_id;
  EXPECT_NE(second, first);
  EXPECT_EQ(executor.pending()->step, 0);
  executor.Reject(0, RejectChoice::kSkip, "ada");
  ASSERT_EQ(executor.Advance(), ExecutorStatus::kAwaitingApproval);
  const std::string third = executor.pending()->stone_id;
  EXPECT_NE(third, first);
  EXPECT_NE(third, second);
  executor.Approve(ApprovalOf(*executor.pending(), "ada"));
  // The skipped stone may come back at the next step; the excluded one never.
  ASSERT_EQ(executor.Advance(), ExecutorStatus::kAwaitingApproval) << executor.record().outcome;
  EXPECT_EQ(executor.pending()->stone_id, second);
  for (const StepRecord& s : executor.record().steps) EXPECT_NE(s.stone_id, first);
  EXPECT_EQ(cell.robot.motions, 3);
  executor.Reject(1, RejectChoice::kStop, "ada");
  EXPECT_EQ(executor.Advance(), ExecutorStatus::kStopped);
  EXPECT_EQ(cell.robot.motions, 3);
}

TEST(Executor, StopAfterApprovalMovesNothingAndIsResumable) {
  Cell cell(1);
  Executor& executor = *cell.executor;
  ASSERT_EQ(executor.Advance(), ExecutorStatus::kAwaitingApproval);
  executor.Approve(ApprovalOf(*executor.pending(), "ada"));
  cell.executor->Stop();  // before the motion starts: the driver refuses it
  EXPECT_EQ(executor.Advance(), ExecutorStatus::kStopped);
  EXPECT_EQ(cell.robot.ReadState().held_stone, -1);
  executor.Resume();
  ASSERT_EQ(executor.Advance(), ExecutorStatus::kAwaitingApproval)
      << "an interrupted placement is asked again";
  executor.Approve(ApprovalOf(*executor.pending(), "ada"));
  EXPECT_EQ(executor.Advance(), ExecutorStatus::kFinished);
  EXPECT_EQ(executor.record().stacked, 1);
  EXPECT_EQ(cell.robot.pick_counts(), (std::vector<int>{1, 0, 0})) << "picked twice";
}

fs::path Scratch(const std::string& name) {
  return testing::ScratchFolder("executor-test", name);
}

JournalHeader Header() {
  return testing::TestJournalHeader(7);
}

TEST(Journal, EveryTransitionIsALineAndACutLastLineIsDroppedWithAWarning) {
  const fs::path dir = Scratch("journal");
  const fs::path path = dir / "run.jsonl";
  {
    JournalWriter journal = JournalWriter::Create(path, Header());
    Cell cell(1, &journal);
    ASSERT_EQ(cell.executor->Advance(), ExecutorStatus::kAwaitingApproval);
    cell.executor->Approve(ApprovalOf(*cell.executor->pending(), "ada"));
    ASSERT_EQ(cell.executor->Advance(), ExecutorStatus::kFinished);
  }
  JournalReplay replay = ReadJournal(path);
  EXPECT_TRUE(replay.warning.empty());
  EXPECT_EQ(replay.header.plan_hash, "00000000000000aa");
  std::vector<std::string> states;
  for (const auto& e : replay.entries) {
    if (e.at("event") == "transition") states.push_back(e.at("state"));
    if (e.at("event") == "transition" && e.at("state") == "approved") {
      EXPECT_EQ(e.at("operator"), "ada");
      EXPECT_EQ(e.at("face"), "cli") << "the journal says where the operator approved";
    }
    EXPECT_TRUE(e.contains("seq") && e.contains("time"));
  }
  EXPECT_EQ(states, (std::vector<std::string>{"awaiting_approval", "approved", "picking", "moving",
                                              "placing", "releasing", "measuring", "placed"}));
  EXPECT_THROW(JournalWriter::Create(path, Header()), InputError);

  // Power loss in the middle of a line.
  const size_t entries = replay.entries.size();
  { std::ofstream(path, std::ios::app) << R"({"event":"transition","step":1,"sta)"; }
  replay = ReadJournal(path);
  EXPECT_EQ(replay.warning, path.string() + ": line " + std::to_string(entries + 2) +
                                " was cut mid-write (power loss?) and is dropped");
  EXPECT_EQ(replay.entries.size(), entries);
  { JournalWriter::Continue(path).Append({{"event", "resumed"}}); }
  replay = ReadJournal(path);
  EXPECT_TRUE(replay.warning.empty());
  EXPECT_EQ(replay.entries.size(), entries + 1);

  // Broken in the middle, or not a journal at all: refused by name.
  { std::ofstream(dir / "bad.jsonl") << HeaderToJson(Header()).dump() << "\n{oops\n{}\n"; }
  EXPECT_EQ(MessageOf([&] { ReadJournal(dir / "bad.jsonl"); }),
            (dir / "bad.jsonl").string() + ": line 2 is not valid JSON");
  {
    std::ofstream(dir / "plan.jsonl") << R"({"schema":"cairn.plan/1"})"
                                      << "\n";
  }
  EXPECT_EQ(MessageOf([&] { ReadJournal(dir / "plan.jsonl"); }),
            (dir / "plan.jsonl").string() +
                ": not an execution journal (its first line is no cairn.journal/1 header)");
}

TEST(SimDriver, TheCellOutlivesItsProcessBitForBit) {
  const fs::path dir = Scratch("cell");
  const fs::path file = dir / "cell.json";
  const Slabs slabs;
  const ExecutionSettings settings = FastSettings(1);
  Eigen::Isometry3d target = Eigen::Isometry3d::Identity();
  target.translation() = Eigen::Vector3d(0, 0, 0.025);
  std::vector<Eigen::Isometry3d> poses;
  {
    SimDriver robot(slabs.all(), settings.planner, settings.reality, settings.placement, file);
    EXPECT_FALSE(robot.restored());
    robot.Connect();
    ASSERT_TRUE(robot.Pick(1, robot.reality().TrueMeshPose(1)).ok());
    ASSERT_TRUE(robot.Carry(target).ok());
    for (int i = 0; i < 3; ++i) poses.push_back(robot.reality().TrueMeshPose(i));
  }
  SimDriver again(slabs.all(), settings.planner, settings.reality, settings.placement, file);
  EXPECT_TRUE(again.restored());
  EXPECT_EQ(again.ReadState().held_stone, 1);
  EXPECT_EQ(again.pick_counts(), (std::vector<int>{0, 1, 0}));
  for (int i = 0; i < 3; ++i) {
    EXPECT_TRUE(again.reality().TrueMeshPose(i).isApprox(poses[static_cast<size_t>(i)], 0.0))
        << "stone " << i << " moved between processes";
  }
  again.Connect();
  EXPECT_EQ(again.Pick(0, Eigen::Isometry3d::Identity()).reason,
            "the gripper already holds medium");

  // Other stones, or not a cell state: refused with the file's name.
  const Slabs other;
  std::vector<const stones::Stone*> two = {&other.large, &other.small};
  EXPECT_EQ(MessageOf([&] {
              SimDriver(two, settings.planner, settings.reality, settings.placement, file);
            }),
            file.string() + ": the sim cell holds other stones than this execution");
  // Another engine's reality: refused, not continued in the wrong physics.
  RealityOptions mujoco = settings.reality;
  mujoco.engine = physics::Engine::kMujoco;
  EXPECT_EQ(MessageOf([&] {
              SimDriver(slabs.all(), settings.planner, mujoco, settings.placement, file);
            }),
            file.string() + ": the sim cell ran in bullet, this execution in mujoco");
}

TEST(SimDriver, AMujocoCellOutlivesItsProcessBitForBit) {
  const fs::path file = Scratch("mujoco-cell") / "cell.json";
  const Slabs slabs;
  ExecutionSettings settings = FastSettings(1);
  settings.reality.engine = physics::Engine::kMujoco;
  Eigen::Isometry3d target = Eigen::Isometry3d::Identity();
  target.translation() = Eigen::Vector3d(0, 0, 0.025);
  std::vector<Eigen::Isometry3d> poses;
  {
    SimDriver robot(slabs.all(), settings.planner, settings.reality, settings.placement, file);
    robot.Connect();
    ASSERT_TRUE(robot.Pick(1, robot.reality().TrueMeshPose(1)).ok());
    ASSERT_TRUE(robot.Carry(target).ok());
    ASSERT_TRUE(robot.Place(target).ok());
    for (int i = 0; i < 3; ++i) poses.push_back(robot.reality().TrueMeshPose(i));
  }
  SimDriver again(slabs.all(), settings.planner, settings.reality, settings.placement, file);
  EXPECT_TRUE(again.restored());
  EXPECT_EQ(again.reality().engine(), physics::Engine::kMujoco);
  for (int i = 0; i < 3; ++i) {
    EXPECT_TRUE(again.reality().TrueMeshPose(i).isApprox(poses[static_cast<size_t>(i)], 0.0))
        << "stone " << i << " moved between processes";
  }
}

}  // namespace
}  // namespace cairn::execution
