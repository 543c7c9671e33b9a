#pragma once

// The execution tests' cell: three slabs and settings that make a run fast.

#include <vector>

#include "engine/execution/execution_record.h"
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

}  // namespace cairn::execution::testing
