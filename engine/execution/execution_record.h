#pragma once

// What an execution records: its settings, and per placement step what was
// chosen, what the robot did, what was measured and how it was judged. The
// executor (executor.h) fills these; the twin's reports (twin_report.h) and
// `cairn execute`'s report read them.

#include <Eigen/Geometry>
#include <limits>
#include <string>
#include <vector>

#include "engine/execution/placement_check.h"
#include "engine/execution/pose_noise.h"
#include "engine/execution/reality_world.h"
#include "engine/planning/parameters.h"
#include "engine/planning/plan.h"
#include "engine/planning/pose_search.h"

namespace cairn::execution {

/// Where one placement is in its life (docs/execution.md has the diagram):
/// pending → awaiting_approval → approved → picking → moving → placing →
/// releasing → measuring → placed, or rejected, failed (with a reason),
/// stopped (resumable).
enum class PlacementState {
  kPending,
  kAwaitingApproval,
  kApproved,
  kPicking,
  kMoving,
  kPlacing,
  kReleasing,
  kMeasuring,
  kPlaced,
  kRejected,
  kFailed,
  kStopped,
};
/// "pending", "awaiting_approval", …, "stopped".
const char* ToString(PlacementState state);
/// @throws InputError "<source>: unknown placement state '<text>'".
PlacementState PlacementStateFromString(const std::string& text, const std::string& source);
/// Between approval and the end of measuring: the robot was told to move.
bool InFlight(PlacementState state);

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

/// Everything one execution (a twin run, or `cairn execute`) needs besides
/// the stones, the robot and the sensor.
struct ExecutionSettings {
  /// The robot's placement error: the planner's model of the robot, which the
  /// sim robot also draws from (one model; `--noise` sets both).
  PoseNoise RobotError() const {
    return {planner.robust_position_sigma, planner.robust_rotation_sigma};
  }
  void SetRobotError(const PoseNoise& error) {
    planner.robust_position_sigma = error.position_sigma;
    planner.robust_rotation_sigma = error.rotation_sigma;
  }
  planning::PlannerParameters planner = planning::PlannerParameters::Default();
  int count = 4;  ///< stones to stack
  PlacementSettings placement;
  RealityOptions reality;  ///< the sim cell; its seed is replaced per run (ExecutionStream)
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
  /// Ask the robot whether it can place each candidate that stands in the
  /// model (RobotDriver::CanPlace: a grasp reachable at the tray and at the
  /// tower, the arm clear), and choose only such a one. Needs
  /// verify_placements. A robot without an arm model answers yes.
  bool check_reach = true;
  /// A measurement that cannot be used — no frame from the camera, or (for
  /// a judge that decides by the measurement) the placed stone not seen;
  /// after a resume, a stone of the stack or the one in flight not seen —
  /// is taken again up to this many more times
  /// before the execution stops for the operator (resumable). Two: a
  /// camera's dropped frame or a detection lost to a reflection does not
  /// repeat three times in a row, while a camera that is off or covered
  /// does, and then waiting longer helps nobody.
  int measurement_retries = 2;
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
  int unreachable = 0;            ///< of them, standing but the robot cannot place (CanPlace)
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
  std::string failure;               ///< why it failed (or stopped), empty on success
  double placed_displacement = 0.0;  ///< m, CoM from the planned CoM
  double placed_rotation = 0.0;      ///< rad, from the planned orientation
  double stack_displacement = 0.0;   ///< m, largest of the stones below
  double stack_rotation = 0.0;       ///< rad
  double creep = 0.0;                ///< m, largest motion of any stack stone during the hold
  PhaseTimes times;
  double robot_time = 0.0;  ///< s of simulated robot motion
  /// With the sim arm (engine/robot/sim_arm_driver.h): the least distance
  /// (m) its links, gripper and carried stone kept from the cell's true
  /// stones and table over the placement's motions — <= 0 is a hit; +inf
  /// without an arm.
  double arm_clearance = std::numeric_limits<double>::infinity();
  PlacementState state = PlacementState::kPending;
  std::string approved_by;  ///< the operator of the approval that was executed
  bool reconciled = false;  ///< resumed: judged done from a fresh measurement after a crash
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
  /// Stones the sensor had no model of, planned by their estimated shapes
  /// (SceneMeasurement::Survey), with the estimate's volume and the true one, m³.
  struct Estimated {
    std::string id;
    double volume = 0.0;
    double true_volume = 0.0;
  };
  std::vector<Estimated> estimated;
  std::vector<StepRecord> steps;
  /// Where every stone of the run is at the end, true (for renders).
  std::vector<Eigen::Isometry3d> final_true_poses;
  /// Indices of the stones standing on the stack at the end, bottom first.
  std::vector<int> stack;
  double wall_time = 0.0;
};

}  // namespace cairn::execution
