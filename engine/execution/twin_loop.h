#pragma once

// The digital twin's closed loop (Furrer et al. 2017, Fig. 1), with a
// simulated robot and sensor: detect the stones → plan the next best stone
// and pose on the *measured* stack → place it in the reality world →
// measure again → judge by physics → repeat. It stops when the planner finds
// no feasible pose or a placement fails, as the paper does.

#include <Eigen/Geometry>
#include <functional>
#include <string>
#include <vector>

#include "engine/execution/measurement.h"
#include "engine/execution/placement_check.h"
#include "engine/execution/reality_world.h"
#include "engine/planning/parameters.h"
#include "engine/planning/plan.h"
#include "engine/planning/pose_search.h"

namespace cairn::stones {
struct Stone;
}

namespace cairn::execution {

/// When a placement counts as a success: judged in the reality world after
/// the stone settled, never from the planner's cost.
struct SuccessTolerance {
  /// The placed stone's CoM may end this far (m) from where the plan put it…
  double placed_displacement = 0.02;
  /// …and its orientation turn this far (rad, 10°).
  double placed_rotation = 0.17453292519943295;
  /// Each stone already on the stack may move this far (m) and turn this far
  /// (rad, 5°) while the new one is placed and settles.
  double stack_displacement = 0.01;
  double stack_rotation = 0.08726646259971647;
  /// After settling, the world runs `hold_time` s more: no stack stone may
  /// creep farther than `creep_displacement` (m) — the tower stands.
  double hold_time = 2.0;
  double creep_displacement = 0.002;
};

/// Everything one run needs besides the stones and the sensor.
struct TwinSettings {
  planning::PlannerParameters planner = planning::PlannerParameters::Default();
  int count = 4;  ///< stones to stack
  PlacementSettings placement;
  RealityOptions reality;  ///< its seed is replaced per run (see RunTwin)
  SuccessTolerance tolerance;
  /// Check the planner's candidates in its own model before executing one
  /// (placement_check.h); off, the cheapest is executed as in the paper.
  bool verify_placements = true;
  VerificationTolerance verification;
  /// When no candidate of a search stands in the model, search again with a
  /// fresh random stream (new initial orientations) up to this many more
  /// times before executing the cheapest unverified one.
  int replan_rounds = 3;
  /// Before each step, plan the rest of the tower from the measured stack
  /// (planning::PlanTowerOn, with backtracking) and execute that plan's first
  /// placement; off (default), the next stone is the greedy choice, as in
  /// the paper. Off by default: on the seed-1 protocol both stacked 2.18
  /// stones per run on average, and looking ahead took 7.3 s per step
  /// instead of 0.26 s.
  bool lookahead = false;
  /// Plan the whole tower first (planning::PlanTowerOn, with backtracking)
  /// and follow it: each step takes the plan's next placement, re-anchored
  /// on the measured pose of the stone below (the plan's pose relative to
  /// it), checked in the model on the measured stack; only when that check
  /// fails (or the plan ran out) is the rest of the tower planned again from
  /// what was measured. Off: the search of each step alone decides (greedy
  /// as in the paper, or `lookahead`).
  bool follow_plan = true;
  int threads = 0;  ///< pose-search threads, 0: all cores
};

/// Wall time of one step by phase, as Table II of the paper, seconds.
struct PhaseTimes {
  double pose_search = 0.0;
  double detection = 0.0;
  double manipulation = 0.0;  ///< simulating the robot's placement and the settling
  double other = 0.0;         ///< judging, bookkeeping
  double total() const { return pose_search + detection + manipulation + other; }
  PhaseTimes& operator+=(const PhaseTimes& o);
};

/// One step of the loop.
struct StepRecord {
  int step = 0;
  bool planned = false;  ///< the planner found a feasible pose
  std::string stone_id;  ///< chosen stone (empty when none was found)
  planning::CostBreakdown cost;
  planning::CandidateSummary candidates;
  int restart = 0;
  int robust_trials = 0;          ///< the planner's robustness estimate of the chosen pose:
  int robust_passed = 0;          ///< of robust_trials model placements with error, how many stayed
  int available = 0;              ///< stones the planner could choose from
  bool verified = false;          ///< the chosen pose stood in the planner's model
  int verification_checked = 0;   ///< candidates checked
  int verification_rejected = 0;  ///< of them, unstable in the planner's model
  int search_rounds = 0;          ///< searches run (1 + replanning rounds used)
  bool followed_plan = false;     ///< follow_plan: the plan's placement, re-anchored, was used
  bool replanned = false;         ///< follow_plan: the rest of the tower was planned at this step
  Eigen::Isometry3d target = Eigen::Isometry3d::Identity();  ///< planned mesh pose
  PlacementExecution execution;
  Eigen::Isometry3d true_pose = Eigen::Isometry3d::Identity();      ///< after settling and hold
  Eigen::Isometry3d measured_pose = Eigen::Isometry3d::Identity();  ///< what the sensor said
  bool measured_found = false;
  double measurement_position_error = 0.0;  ///< m, measured vs true CoM, placed stone
  double measurement_rotation_error = 0.0;  ///< rad
  bool success = false;
  std::string failure;               ///< why it failed, empty on success
  double placed_displacement = 0.0;  ///< m, CoM from the planned CoM
  double placed_rotation = 0.0;      ///< rad, from the planned orientation
  double stack_displacement = 0.0;   ///< m, largest of the stones below
  double stack_rotation = 0.0;       ///< rad
  double creep = 0.0;                ///< m, largest motion of any stack stone during the hold
  PhaseTimes times;
  double robot_time = 0.0;  ///< s of simulated robot motion
};

/// One run of the protocol.
struct RunRecord {
  int run = 0;
  unsigned long long seed = 0;
  std::vector<std::string> stone_ids;  ///< the run's stones, index order
  std::string measurement;             ///< sensor name
  int stacked = 0;                     ///< successful placements
  int requested = 0;
  bool finished = false;  ///< the run ended (normally or by an error)
  /// "complete", "no feasible pose at step k", "placement failed at step k:
  /// …" or "error: …".
  std::string outcome;
  double table_detection_time = 0.0;  ///< s, the first measurement of the table
  int table_missed = 0;               ///< stones the first measurement missed
  std::vector<StepRecord> steps;
  /// Where every stone of the run is at the end, true (for renders).
  std::vector<Eigen::Isometry3d> final_true_poses;
  /// Indices of the stones standing on the stack at the end, bottom first.
  std::vector<int> stack;
  double wall_time = 0.0;
};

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
///   than the stones, bad planner parameters) or a stone is unusable.
RunRecord RunTwin(const std::vector<const stones::Stone*>& stones, const TwinSettings& settings,
                  SceneMeasurement& measurement, int run, unsigned long long seed,
                  const TwinObservers& observers = {});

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
};
TwinSummary Summarize(const std::vector<RunRecord>& runs, int requested);

}  // namespace cairn::execution
