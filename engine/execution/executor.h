#pragma once

// The execution module: an approved plan built by a robot, one placement at
// a time, each one approved by an operator before the robot moves.
//
// Per placement the executor
//   chooses  — the followed plan's next placement re-anchored on the measured
//              stone below and checked in the planner's model on the measured
//              stack; when that fails (or no plan is left), the rest of the
//              tower is planned again from what was measured;
//   asks     — awaiting_approval: the driver gets no motion command until
//              Approve() with an approval bound to this plan revision, this
//              placement and a fingerprint of the measured state it was
//              chosen on (a stale approval is refused, as MoveIt refuses to
//              execute from a stale start state);
//   executes — picking → moving → placing → releasing, one driver call each;
//   judges   — measuring: waits for the stack to settle, measures the cell,
//              and a PlacementJudge decides success.
// The digital twin is this executor with the sim driver, the twin's truth
// judge and approvals given by the protocol (twin_loop.h): one loop, not two.
//
// Threads: every call but Stop() comes from one thread. Stop() may come from
// any thread at any moment; the driver stops at once and the executor ends
// its current call in `stopped`. Resume() measures afresh and asks again.

#include <Eigen/Geometry>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "engine/execution/execution_record.h"
#include "engine/execution/journal.h"
#include "engine/execution/measurement.h"
#include "engine/execution/robot_driver.h"
#include "engine/planning/plan.h"
#include "engine/planning/pose_search.h"

namespace cairn::stones {
struct Stone;
}

namespace cairn::execution {

class RealityWorld;

/// The independent random streams of one execution, each keyed by (seed,
/// run, stream, step), so that a change in one purpose never shifts another.
enum class ExecutionStream : std::uint64_t {
  kReality = 0xA1,      ///< the sim cell: how the stones lie on the table
  kPlanner = 0xA2,      ///< the planner's searches
  kPlacement = 0xA3,    ///< the robot's placement error (sim)
  kMeasurement = 0xA4,  ///< the sensor's noise
};
std::uint64_t StreamSeed(unsigned long long seed, int run, ExecutionStream stream, int step = 0);

/// What the operator sees before deciding, and what an approval binds to.
struct ApprovalRequest {
  int step = 0;  ///< the placement's index in the execution (0: on the ground)
  std::string stone_id;
  int stone_index = 0;                                       ///< into the execution's stones
  Eigen::Isometry3d target = Eigen::Isometry3d::Identity();  ///< mesh-file frame, world
  planning::CostBreakdown cost;
  int robust_trials = 0;       ///< the predicted margin: of robust_trials placements with
  int robust_passed = 0;       ///< the robot's error in the model, how many stayed
  bool verified = false;       ///< stood in the planner's model on the measured stack
  bool followed_plan = false;  ///< the plan's placement, re-anchored (else planned here)
  /// The measured stack it was chosen on, bottom first (stone id, mesh pose).
  std::vector<std::pair<std::string, Eigen::Isometry3d>> measured_stack;
  std::string plan_revision;  ///< fingerprint of the plan being followed
  std::string state_hash;     ///< fingerprint of the measured state
};

/// An operator's yes to one ApprovalRequest.
struct Approval {
  int step = 0;
  std::string plan_revision;
  std::string state_hash;
  std::string operator_name;
  /// Which face the operator decided in: "cli", "studio", "web", "protocol"
  /// (the twin). The journal records it beside the operator.
  std::string face;
};
/// The approval of exactly `request`.
Approval ApprovalOf(const ApprovalRequest& request, std::string operator_name,
                    std::string face = "cli");

/// What a rejection asks for.
enum class RejectChoice {
  kSkip,           ///< leave this stone out of this step (it may come back later)
  kReplanWithout,  ///< leave this stone out of the rest of the execution
  kStop,           ///< stop the execution (resumable)
};
/// "skip", "replan", "stop". @throws InputError for any other text.
RejectChoice RejectChoiceFromString(const std::string& text);

/// Decides whether a placement succeeded. The executor calls BeforePlacement
/// once the robot was approved, AfterRelease when the released stone came to
/// rest, and Judge after the hold, with the fresh measurement.
class PlacementJudge {
 public:
  virtual ~PlacementJudge() = default;
  /// `stack`: the stones on the stack (indices), bottom first; `measured`:
  /// every stone's pose as last measured (index order).
  virtual void BeforePlacement(int stone, const std::vector<int>& stack,
                               const std::vector<Eigen::Isometry3d>& measured) = 0;
  virtual void AfterRelease(int stone) = 0;
  /// Fills `step`'s success, failure and the motion measures.
  virtual void Judge(int stone, const std::vector<int>& stack, const MeasuredScene& after,
                     StepRecord& step) = 0;
  /// Whether Judge decides by `after` (a real cell's judge): the executor
  /// then hands it only measurements that see the placed stone, and
  /// confirms a failure with a second measurement before it counts. A judge
  /// that reads the truth needs neither.
  virtual bool JudgesByMeasurement() const { return true; }
};

/// The judge of a real cell: by the measured stack only. The placed stone's
/// measured centre of mass must be within the tolerance of its target, and
/// each stone below within the tolerance of where it was measured before.
class MeasuredJudge : public PlacementJudge {
 public:
  MeasuredJudge(std::vector<const stones::Stone*> stones, SuccessTolerance tolerance);
  void BeforePlacement(int stone, const std::vector<int>& stack,
                       const std::vector<Eigen::Isometry3d>& measured) override;
  void AfterRelease(int) override {}
  void Judge(int stone, const std::vector<int>& stack, const MeasuredScene& after,
             StepRecord& step) override;

 private:
  std::vector<const stones::Stone*> stones_;
  SuccessTolerance tolerance_;
  std::vector<Eigen::Isometry3d> stack_before_;  // measured before the placement
};

/// The twin's judge: reads the reality world's truth, settled and after the
/// hold (the planner never does).
class TruthJudge : public PlacementJudge {
 public:
  TruthJudge(const RealityWorld& reality, SuccessTolerance tolerance);
  void BeforePlacement(int stone, const std::vector<int>& stack,
                       const std::vector<Eigen::Isometry3d>& measured) override;
  void AfterRelease(int stone) override;
  void Judge(int stone, const std::vector<int>& stack, const MeasuredScene& after,
             StepRecord& step) override;
  bool JudgesByMeasurement() const override { return false; }

 private:
  const RealityWorld& reality_;
  SuccessTolerance tolerance_;
  std::vector<int> stack_;
  std::vector<Eigen::Vector3d> com_before_;
  std::vector<Eigen::Isometry3d> pose_before_;
  std::vector<Eigen::Vector3d> com_settled_;
  Eigen::Vector3d placed_settled_ = Eigen::Vector3d::Zero();
};

/// The sensor as the executor sees it: measures the cell now. `priors` are the
/// poses believed before (one per stone): a stone it misses keeps its prior.
using MeasureCell =
    std::function<MeasuredScene(const std::vector<Eigen::Isometry3d>& priors, std::uint64_t seed)>;

/// Hooks into an execution. All may be empty.
struct ExecutorObservers {
  /// After every placement and at the end (to write results incrementally).
  std::function<void(const RunRecord&)> progress;
  /// The stack handed to the planner at each step.
  std::function<void(int step, const planning::StackState&)> planner_input;
  /// A placement was judged, before it is recorded (the twin adds the sim
  /// robot's own record of the placement).
  std::function<void(StepRecord&)> judged;
  /// Every state change (the studio and the CLI show them live).
  std::function<void(const StepRecord&)> transition;
};

/// Where the executor is.
enum class ExecutorStatus {
  kRunning,           ///< Advance() has work to do
  kAwaitingApproval,  ///< pending() is the placement to decide on
  kStopped,           ///< Stop() was honoured; Resume() continues
  kFinished,          ///< every placement done, or it ended (record().outcome says how)
};

class Executor {
 public:
  /// `stones`: the cell's stones, index order (the sim cell's table). The
  /// references must outlive the executor. `journal`, when non-null,
  /// receives every transition.
  /// @throws cairn::InputError when settings.count is not in 1..stones.size()
  ///   or the planner parameters are invalid.
  Executor(std::vector<const stones::Stone*> stones, const ExecutionSettings& settings,
           RobotDriver& driver, MeasureCell measure, PlacementJudge& judge, unsigned long long seed,
           int run, JournalWriter* journal = nullptr, ExecutorObservers observers = {});
  ~Executor();
  Executor(const Executor&) = delete;
  Executor& operator=(const Executor&) = delete;

  /// The approved plan to follow (before the first Advance). Without one,
  /// the tower is planned at the first step from the measured table.
  /// @throws cairn::InputError when the plan names a stone not in the cell.
  void Follow(const planning::Plan& plan);

  /// Rebuilds from a journal written by an earlier process (after a crash or
  /// a stop) before the first Advance: the followed plan and the placements
  /// the journal says were placed. The first Advance then measures the cell
  /// afresh and reconciles: a placement in flight that the measurement shows
  /// at its target is marked placed (never repeated); one that did not
  /// happen goes back to pending and is asked again; a journal-placed stone
  /// that is no longer where it was measured is taken off the stack.
  /// @throws cairn::InputError "<journal>: …" when an entry is malformed.
  void Replay(const JournalReplay& journal, const std::string& source);

  /// Runs until a placement awaits approval, the execution stopped, or it
  /// finished. Errors of the planner or the sensor end it with outcome
  /// "error: …" instead of escaping.
  ExecutorStatus Advance();

  /// The placement awaiting approval, or null.
  const ApprovalRequest* pending() const;
  /// Approves the pending placement; the next Advance executes it.
  /// @throws cairn::InputError "no placement is awaiting approval",
  ///   "approval of step N does not match the placement awaiting approval
  ///   (step M)", "approval of step N is stale: the plan was revised (…)",
  ///   "approval of step N is stale: the measured state changed since it was
  ///   shown (…)".
  void Approve(const Approval& approval);
  /// Rejects the pending placement. @throws InputError as Approve.
  void Reject(int step, RejectChoice choice, const std::string& operator_name,
              const std::string& face = "cli");
  /// Thread safe, honoured in every state: the driver stops at once.
  void Stop();
  /// After a stop: the next Advance measures afresh and asks again.
  void Resume();

  ExecutorStatus status() const;
  /// The record so far (steps, outcome, stack).
  const RunRecord& record() const;
  /// Indices of the stones on the stack, bottom first.
  std::vector<int> StackIndices() const;
  /// The plan being followed (empty before one exists).
  const planning::Plan& followed_plan() const;
  int followed_plan_base() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cairn::execution
