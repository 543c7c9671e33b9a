// The fault matrix (issue 21): every fault the cell can inject, at every
// placement of a 4-stone execution, on the real executor with the sim robot
// (a Bullet reality world), the truth sensor with noise, and the measured
// judge, as `cairn execute` judges a real cell. Each must end in its
// documented state (docs/reliability.md, "Fault injection"), and after each:
// no placement lost or made twice, reality holding exactly the stack the
// record says, and the journal and the sim cell's state file readable and
// replayable.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "engine/core/error.h"
#include "engine/execution/executor.h"
#include "engine/execution/fault_injection.h"
#include "engine/execution/journal.h"
#include "engine/execution/sim_driver.h"
#include "engine/stones/stone.h"
#include "tests/execution/test_cell.h"

namespace cairn::execution {
namespace {

namespace fs = std::filesystem;
constexpr double kDeg = M_PI / 180.0;
constexpr int kStones = 4;

// What the documentation promises for each fault.
struct Documented {
  CellFault kind;
  int measurements;  // sensor faults: measurements in a row it hits
  // Where the executor ends when the fault hits: finished (the placement
  // failed), stopped (resumable), or on its way (the executor absorbed it).
  enum End { kFailedAndEnded, kStoppedResumable, kAbsorbed } end;
};

const std::vector<Documented>& Matrix() {
  static const std::vector<Documented> matrix{
      {CellFault::kSlip, 1, Documented::kFailedAndEnded},
      {CellFault::kGraspFails, 1, Documented::kFailedAndEnded},
      {CellFault::kProtectiveStop, 1, Documented::kStoppedResumable},
      {CellFault::kConnectionDrop, 1, Documented::kStoppedResumable},
      {CellFault::kNoFrame, 3, Documented::kStoppedResumable},
      {CellFault::kNoFrame, 1, Documented::kAbsorbed},
      {CellFault::kHole, 1, Documented::kAbsorbed},
      {CellFault::kDetectorEmpty, 3, Documented::kStoppedResumable},
      {CellFault::kMeasurementFar, 1, Documented::kAbsorbed},
  };
  return matrix;
}

fs::path Scratch(const std::string& name) {
  return testing::ScratchFolder("fault-matrix", name);
}

// One 4-stone execution with one fault injected.
struct FaultyCell {
  FaultyCell(const FaultInjection& fault, const fs::path& dir)
      : settings(testing::FastSettings(kStones)),
        state_file(dir / "cell.json"),
        journal_file(dir / "run.journal.jsonl"),
        robot(slabs.all(), settings.planner, settings.reality, settings.placement, state_file),
        sensor(std::make_unique<TruthMeasurement>(PoseNoise{0.0005, 0.2 * kDeg}),
               std::vector<FaultInjection>{fault}),
        judge(slabs.all(), settings.tolerance),
        journal(JournalWriter::Create(journal_file, testing::TestJournalHeader(11))) {
    robot.InjectFaults({fault});
    robot.Connect();
    executor = std::make_unique<Executor>(
        slabs.all(), settings, robot,
        [this](const std::vector<Eigen::Isometry3d>& priors, std::uint64_t seed) {
          return sensor.Measure(robot.reality(), priors, seed);
        },
        judge, 11, 0, &journal);
  }
  // Approves every placement (as the protocol does) until the execution
  // finishes or stops.
  ExecutorStatus RunUntilItEnds() {
    while (true) {
      const ExecutorStatus status = executor->Advance();
      if (status != ExecutorStatus::kAwaitingApproval) return status;
      executor->Approve(ApprovalOf(*executor->pending(), "matrix", "protocol"));
    }
  }

  testing::FourSlabs slabs;
  ExecutionSettings settings;
  fs::path state_file;
  fs::path journal_file;
  SimDriver robot;
  FaultySensor sensor;
  MeasuredJudge judge;
  JournalWriter journal;
  std::unique_ptr<Executor> executor;
};

std::vector<nlohmann::json> Events(const fs::path& journal, const std::string& event) {
  std::vector<nlohmann::json> found;
  for (const nlohmann::json& e : ReadJournal(journal).entries) {
    if (e.at("event") == event) found.push_back(e);
  }
  return found;
}

// The invariants after every fault: nothing lost, nothing made twice, and
// what is saved can be read back and continued.
// `in_flight`: the stone of a placement the fault interrupted (stopped, to
// be reconciled on resume), which may or may not stand at its target yet;
// -1 for none.
void ExpectNothingLostOrDuplicated(FaultyCell& cell, const std::string& where, int in_flight = -1) {
  SCOPED_TRACE(where);
  const RunRecord& record = cell.executor->record();
  const std::vector<int> stack = cell.executor->StackIndices();
  const std::vector<const stones::Stone*> stones = cell.slabs.all();
  // The record: each stone placed at most once, the stack exactly the
  // placed steps, in order.
  std::map<std::string, int> placed_steps;
  std::vector<std::string> placed_order;
  std::vector<Eigen::Isometry3d> targets;
  for (const StepRecord& s : record.steps) {
    if (s.state != PlacementState::kPlaced) continue;
    ++placed_steps[s.stone_id];
    placed_order.push_back(s.stone_id);
    targets.push_back(s.target);
  }
  for (const auto& [id, times] : placed_steps) EXPECT_EQ(times, 1) << id << " placed twice";
  ASSERT_EQ(record.stacked, static_cast<int>(placed_order.size()));
  ASSERT_EQ(stack.size(), placed_order.size());
  for (size_t k = 0; k < stack.size(); ++k) {
    EXPECT_EQ(stones[static_cast<size_t>(stack[k])]->id, placed_order[k]);
  }
  // Reality: every stone the record calls placed is at its target, and
  // every other stone (but the one in flight) touches none of the stack
  // (not placed unrecorded).
  const RealityWorld& reality = cell.robot.reality();
  for (int i = 0; i < kStones; ++i) {
    const Eigen::Vector3d com = reality.TrueCenterOfMass(i);
    const auto on_stack = std::find(stack.begin(), stack.end(), i);
    if (on_stack != stack.end()) {
      const Eigen::Isometry3d& target = targets[static_cast<size_t>(on_stack - stack.begin())];
      EXPECT_LT((com - target * stones[static_cast<size_t>(i)]->mass.center_of_mass).norm(),
                cell.settings.tolerance.placed_displacement)
          << stones[static_cast<size_t>(i)]->id << " is recorded placed but is not at its target";
      EXPECT_EQ(cell.robot.pick_counts()[static_cast<size_t>(i)], 1)
          << stones[static_cast<size_t>(i)]->id << " was picked again after it was placed";
    } else {
      if (i != in_flight) {
        for (int touched : reality.Touching(i)) {
          EXPECT_EQ(std::find(stack.begin(), stack.end(), touched), stack.end())
              << stones[static_cast<size_t>(i)]->id << " touches the stack, unrecorded";
        }
      }
      EXPECT_LE(cell.robot.pick_counts()[static_cast<size_t>(i)], 1);
    }
  }
  // What is saved: the journal reads without a warning and replays into the
  // same stack; the sim cell's state file loads into the same cell.
  const JournalReplay replay = ReadJournal(cell.journal_file);
  EXPECT_TRUE(replay.warning.empty()) << replay.warning;
  SimDriver reopened(stones, cell.settings.planner, cell.settings.reality, cell.settings.placement,
                     cell.state_file);
  // (The cell writes its state after the first call that changed it: a
  // grasp that failed first changed nothing.)
  EXPECT_EQ(reopened.restored(), fs::exists(cell.state_file));
  EXPECT_EQ(reopened.pick_counts(), cell.robot.pick_counts());
  MeasuredJudge judge(stones, cell.settings.tolerance);
  TruthMeasurement truth(PoseNoise{});
  Executor replayed(
      stones, cell.settings, reopened,
      [&](const std::vector<Eigen::Isometry3d>& priors, std::uint64_t seed) {
        return truth.Measure(reopened.reality(), priors, seed);
      },
      judge, 11, 0);
  EXPECT_NO_THROW(replayed.Replay(replay, cell.journal_file.string()));
  EXPECT_EQ(replayed.record().stacked, record.stacked);
  EXPECT_EQ(replayed.StackIndices(), stack);
}

// The stone of the last placement the journal shows in flight.
int InFlight(FaultyCell& cell) {
  int stone = -1;
  for (const nlohmann::json& e : ReadJournal(cell.journal_file).entries) {
    if (e.at("event") == "transition") stone = e.at("stone_index");
  }
  return stone;
}

// The reason the journal gives for the last stop.
std::string LastStopReason(const fs::path& journal) {
  std::string reason;
  for (const nlohmann::json& e : ReadJournal(journal).entries) {
    if (e.at("event") == "transition" && e.at("state") == "stopped") reason = e.at("reason");
    if (e.at("event") == "stopped" && e.contains("reason")) reason = e.at("reason");
  }
  return reason;
}

class FaultMatrix : public ::testing::TestWithParam<Documented> {};

TEST_P(FaultMatrix, EveryPlacementEndsInItsDocumentedState) {
  const Documented& documented = GetParam();
  for (int placement = 0; placement < kStones; ++placement) {
    FaultInjection fault{documented.kind, placement, documented.measurements,
                         static_cast<std::uint64_t>(placement + 1)};
    const std::string name = std::string(ToString(fault.kind)) + "-x" +
                             std::to_string(fault.measurements) + "-at-" +
                             std::to_string(placement);
    SCOPED_TRACE(name);
    FaultyCell cell(fault, Scratch(name));
    const ExecutorStatus first = cell.RunUntilItEnds();
    const RunRecord& record = cell.executor->record();
    const std::string stone =
        record.steps.empty() ? "" : record.steps.back().stone_id;  // the faulted one, if it ended
    switch (documented.end) {
      case Documented::kFailedAndEnded: {
        ASSERT_EQ(first, ExecutorStatus::kFinished);
        EXPECT_EQ(record.stacked, placement);
        ASSERT_EQ(record.steps.back().state, PlacementState::kFailed);
        const std::string expected =
            fault.kind == CellFault::kSlip
                ? "robot: carry: the stone slipped out of the gripper during the carry: " + stone +
                      " fell"
                : "robot: pick: the gripper closed empty on " + stone + ": no object detected";
        EXPECT_EQ(record.outcome,
                  "placement failed at step " + std::to_string(placement) + ": " + expected);
        ExpectNothingLostOrDuplicated(cell, "after the fault");
        break;
      }
      case Documented::kStoppedResumable: {
        ASSERT_EQ(first, ExecutorStatus::kStopped) << record.outcome;
        EXPECT_EQ(record.stacked, placement) << "the faulted placement is not counted yet";
        const std::string reason = LastStopReason(cell.journal_file);
        if (fault.kind == CellFault::kProtectiveStop) {
          EXPECT_EQ(reason.rfind("protective stop before the ", 0), 0u) << reason;
        } else if (fault.kind == CellFault::kConnectionDrop) {
          EXPECT_EQ(reason.rfind("connection lost before the ", 0), 0u) << reason;
        } else if (fault.kind == CellFault::kNoFrame) {
          EXPECT_EQ(reason,
                    "the sensor: the camera returned no frame (3 measurements); check the camera "
                    "and the cell, then resume");
        } else {
          EXPECT_EQ(reason,
                    "the sensor: " + cell.slabs.all()[static_cast<size_t>(InFlight(cell))]->id +
                        " not seen (3 measurements); check the camera and the cell, then "
                        "resume");
        }
        ExpectNothingLostOrDuplicated(cell, "stopped by the fault", InFlight(cell));
        cell.executor->Resume();
        ASSERT_EQ(cell.RunUntilItEnds(), ExecutorStatus::kFinished);
        EXPECT_EQ(record.outcome, "complete");
        EXPECT_EQ(record.stacked, kStones);
        if (IsSensorFault(fault.kind)) {
          // The placement happened; the fresh measurement after the resume
          // found it at its target and marked it placed, never repeated.
          const std::vector<nlohmann::json> reconciled = Events(cell.journal_file, "reconciled");
          ASSERT_EQ(reconciled.size(), 1u);
          EXPECT_EQ(reconciled[0].at("finding"), "placed: measured at its target");
          EXPECT_EQ(Events(cell.journal_file, "measurement_refused").size(), 3u);
        }
        if (fault.kind == CellFault::kConnectionDrop) {
          const std::vector<nlohmann::json> reconnected = Events(cell.journal_file, "reconnected");
          ASSERT_EQ(reconnected.size(), 1u);
          EXPECT_EQ(reconnected[0].at("status"), "ok");
        }
        ExpectNothingLostOrDuplicated(cell, "resumed to the end");
        break;
      }
      case Documented::kAbsorbed: {
        ASSERT_EQ(first, ExecutorStatus::kFinished);
        EXPECT_EQ(record.outcome, "complete");
        EXPECT_EQ(record.stacked, kStones);
        const std::vector<nlohmann::json> refused =
            Events(cell.journal_file, "measurement_refused");
        ASSERT_EQ(refused.size(), 1u) << "the faulted measurement is journalled";
        EXPECT_EQ(refused[0].at("step"), placement);
        const std::string reason = refused[0].at("reason");
        if (fault.kind == CellFault::kMeasurementFar) {
          EXPECT_NE(reason.find("from its target, not confirmed by a second measurement"),
                    std::string::npos)
              << reason;
        } else if (fault.kind == CellFault::kNoFrame) {
          EXPECT_EQ(reason, "the camera returned no frame");
        } else {
          EXPECT_NE(reason.find(" not seen"), std::string::npos) << reason;
        }
        ExpectNothingLostOrDuplicated(cell, "absorbed");
        break;
      }
    }
  }
}

std::string MatrixName(const ::testing::TestParamInfo<Documented>& info) {
  std::string name =
      std::string(ToString(info.param.kind)) + "_x" + std::to_string(info.param.measurements);
  for (char& c : name) {
    if (c == '-') c = '_';
  }
  return name;
}

INSTANTIATE_TEST_SUITE_P(EveryFault, FaultMatrix, ::testing::ValuesIn(Matrix()), MatrixName);

TEST(FaultInjection, BadSpecificationsAreRefusedWithOneLine) {
  const auto message = [](const std::string& text) {
    try {
      ParseFaultInjection(text);
    } catch (const InputError& error) {
      return std::string(error.what());
    }
    return std::string("(nothing thrown)");
  };
  EXPECT_EQ(message("slip"), "--inject 'slip': needs @PLACEMENT (e.g. slip@2)");
  EXPECT_EQ(message("melt@1"),
            "--inject 'melt@1': unknown fault 'melt' (known: slip, grasp-fails, protective-stop, "
            "connection-drop, no-frame, hole, detector-empty, measurement-far)");
  EXPECT_EQ(message("slip@-1"), "--inject 'slip@-1': the placement must be a whole number >= 0");
  EXPECT_EQ(message("slip@1x3"), "--inject 'slip@1x3': xMEASUREMENTS is for sensor faults only");
  EXPECT_EQ(message("hole@1x0"),
            "--inject 'hole@1x0': the measurements must be a whole number >= 1");
  const FaultInjection hole = ParseFaultInjection("hole@2x3", 9);
  EXPECT_EQ(hole.kind, CellFault::kHole);
  EXPECT_EQ(hole.placement, 2);
  EXPECT_EQ(hole.measurements, 3);
  EXPECT_EQ(hole.seed, 9u);
}

}  // namespace
}  // namespace cairn::execution
