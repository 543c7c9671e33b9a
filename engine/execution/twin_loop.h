#pragma once

// The digital twin's closed loop (Furrer et al. 2017, Fig. 1), with a
// simulated robot and sensor: detect the stones → plan the next best stone
// and pose on the *measured* stack → place it in the reality world →
// measure again → judge by physics → repeat. It stops when the planner finds
// no feasible pose or a placement fails, as the paper does.

#include <Eigen/Geometry>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "engine/execution/execution_record.h"
#include "engine/execution/measurement.h"
#include "engine/execution/placement_check.h"
#include "engine/execution/reality_world.h"
#include "engine/planning/parameters.h"
#include "engine/planning/plan.h"
#include "engine/planning/pose_search.h"

namespace cairn::stones {
struct Stone;
}
namespace cairn::robot {
struct SimArmOptions;
}

namespace cairn::execution {

/// The twin is an execution with the sim robot; its settings are an execution's.
using TwinSettings = ExecutionSettings;

/// Hooks into a run. All may be empty.
struct TwinObservers {
  /// After every step and at the end (to write results incrementally).
  std::function<void(const RunRecord&)> progress;
  /// The stack handed to the planner at each step (tests use it to prove
  /// the planner sees the measured stack, not reality).
  std::function<void(int step, const planning::StackState&)> planner_input;
};

/// Runs the loop once: `stones` lie on the table of a fresh RealityWorld
/// seeded from (seed, run); the planner's pool is the same stones (the
/// planner's model is settings.planner; reality may differ by
/// settings.reality.mismatch); `measurement` is the sensor. An exception
/// from the planner or the sensor ends the run with outcome "error: …"
/// instead of escaping, so a protocol goes on with the next run.
/// @throws cairn::InputError when settings are invalid (count < 1 or more
///   than the stones, bad planner parameters) or a stone is unusable, or
///   when the sensor's survey estimates a stone and `arm` is given (the sim
///   arm grasps by the library's meshes, not by estimates).
/// `plan`, when given, is the approved plan the run follows from its first
/// step (`cairn simulate --plan`), as `cairn execute` does; without one the
/// tower is planned on the measured table. `arm`, when given, puts the
/// cell's arm in the loop (robot::SimArmDriver): every motion is planned in
/// the measured cell and checked against the true one, and a step's
/// arm_clearance and robot_time are the arm's; without it the stone is
/// carried kinematically. (The stones lie where settings.reality says: give
/// it the cell's tray for the arm.)
RunRecord RunTwin(const std::vector<const stones::Stone*>& stones, const TwinSettings& settings,
                  SceneMeasurement& measurement, int run, unsigned long long seed,
                  const TwinObservers& observers = {}, const planning::Plan* plan = nullptr,
                  const robot::SimArmOptions* arm = nullptr);

/// The protocol's stone subsets: every `subset`-of-`pool` combination in a
/// seeded random order, repeated when `runs` exceeds their number (the paper
/// alternated subsets of 4 of its 6 stones over 11 runs). Indices into the pool.
/// @throws cairn::InputError unless 1 ≤ subset ≤ pool and runs ≥ 1.
std::vector<std::vector<int>> ProtocolSubsets(int pool, int subset, int runs,
                                              unsigned long long seed);

/// `count` distinct indices of [0, candidates) in a seeded order (the pool of
/// a protocol drawn from a library). @throws cairn::InputError when count > candidates.
std::vector<int> DrawPool(int candidates, int count, unsigned long long seed);

/// The tallies the paper reports (Section V), over finished runs.
struct TwinSummary {
  int runs = 0;
  int complete = 0;  ///< runs that stacked all requested stones
  double mean_stacked = 0.0;
  std::vector<int> stacked_histogram;   ///< [k]: runs that stacked k stones
  double mean_cost_success = 0.0;       ///< over every successful placement
  double mean_cost_last_success = 0.0;  ///< over each run's last successful placement
  double mean_cost_failure = 0.0;       ///< over the failed placements
  int successes = 0, failures = 0, no_pose = 0, errors = 0;
  PhaseTimes mean_step_times;    ///< per placement step (steps with a placement)
  PhaseTimes sd_step_times;      ///< standard deviation of each phase
  double mean_robot_time = 0.0;  ///< s of simulated robot time per step
  /// With the sim arm: placements whose motions were checked against the
  /// true cell, those in which the arm, gripper or carried stone touched
  /// it, and the least clearance over all of them (m; +inf without an arm).
  int arm_placements = 0;
  int arm_contacts = 0;
  double min_arm_clearance = std::numeric_limits<double>::infinity();
};
TwinSummary Summarize(const std::vector<RunRecord>& runs, int requested);

}  // namespace cairn::execution
