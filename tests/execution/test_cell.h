#pragma once

// The execution tests' cell: three slabs and settings that make a run fast.

#include <filesystem>
#include <string>
#include <vector>

#include "engine/execution/execution_record.h"
#include "engine/execution/journal.h"
#include "tests/planning/test_stones.h"

namespace cairn::execution::testing {

// Three slabs of different sizes: a stack a planner can build without doubt,
// fast to simulate.
struct Slabs {
  stones::Stone large = cairn::testing::MakeBoxStone("large", {0.16, 0.12, 0.05});
  stones::Stone medium = cairn::testing::MakeBoxStone("medium", {0.13, 0.10, 0.045});
  stones::Stone small = cairn::testing::MakeBoxStone("small", {0.10, 0.08, 0.04});
  std::vector<const stones::Stone*> all() const { return {&large, &medium, &small}; }
};

// Four slabs for a 4-stone execution (the fault matrix): the three above
// and a smaller one for the top.
struct FourSlabs : Slabs {
  stones::Stone tiny = cairn::testing::MakeBoxStone("tiny", {0.08, 0.065, 0.035});
  std::vector<const stones::Stone*> all() const { return {&large, &medium, &small, &tiny}; }
};

// Few restarts and short settling, no placement error: `count` stones in seconds.
inline ExecutionSettings FastSettings(int count) {
  ExecutionSettings settings;
  settings.count = count;
  settings.planner.restarts = 2;
  settings.planner.descent_max_iterations = 2;
  settings.threads = 2;
  settings.SetRobotError(PoseNoise{});  // a robot without error, as the planner knows
  settings.reality.settle_time = 1.5;
  settings.placement.settle_time = 1.0;
  settings.tolerance.hold_time = 1.0;
  return settings;
}

// An empty folder of this build for one test's files: <build>/AREA/NAME.
inline std::filesystem::path ScratchFolder(const std::string& area, const std::string& name) {
  const std::filesystem::path dir = std::filesystem::path(CAIRN_BINARY_DIR) / area / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

// A journal header for an execution of the test cell with `seed`.
inline JournalHeader TestJournalHeader(unsigned long long seed) {
  JournalHeader h;
  h.plan_file = "plan.json";
  h.plan_hash = "00000000000000aa";
  h.library = "lib";
  h.library_hash = "00000000000000bb";
  h.robot = "sim";
  h.measurement = "truth";
  h.seed = seed;
  h.approval_mode = "each";
  return h;
}

}  // namespace cairn::execution::testing
