#pragma once

// The operator console's engine side: the executor (engine/execution) with
// the sim robot, run one Advance at a time on a worker thread so that the
// face's thread (the studio's frame, the web server's session loop) never
// blocks. A face records decisions through the methods below (the same
// executor API `cairn execute` calls); what the worker found is applied at
// the session's sync point (Sync), as its other background results are.
// No GL, no UI toolkit, no sockets.

#include <Eigen/Geometry>
#include <atomic>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "engine/execution/executor.h"
#include "engine/execution/sim_driver.h"
#include "engine/planning/plan.h"
#include "engine/robot/cell.h"

namespace cairn::stones {
struct Stone;
}

namespace cairn::session {

/// One placement as the console lists it.
struct ExecutionRow {
  int step = 0;
  std::string stone_id;
  execution::PlacementState state = execution::PlacementState::kPending;
  std::string approved_by;
  std::string failure;
};

/// What the console shows: a copy taken by the worker when its Advance ended.
struct ExecutionView {
  bool active = false;  ///< an execution was started
  execution::ExecutorStatus status = execution::ExecutorStatus::kRunning;
  std::vector<ExecutionRow> rows;
  std::optional<execution::ApprovalRequest> pending;
  /// The sim cell as it really stands: every stone's id and true pose, and
  /// the indices on the stack, bottom first.
  std::vector<std::string> cell_ids;
  std::vector<Eigen::Isometry3d> cell_poses;
  std::vector<int> stack;
  /// With a robot cell (the sim arm): the cell, the arm's joints now, the
  /// gripper's opening (m) and the TCP's path through its last motion (cell
  /// frame, m). Without one, `cell` is empty: the sim robot has no arm.
  std::optional<robot::Cell> cell;
  robot::Joints arm_joints{};
  double gripper_opening = 0.0;
  std::vector<Eigen::Vector3d> arm_path;
  std::string outcome;
  std::filesystem::path journal;  ///< the execution's journal file, when it keeps one
  int placed = 0;
  int requested = 0;
};

/// Who decides and where, and what they saw.
struct ExecutionDecision {
  std::string operator_name;    ///< "" : the operator Start was given
  std::string face = "studio";  ///< recorded in the journal beside the operator
  /// What a remote face showed its operator (the web console sends it
  /// back): when set, the approval binds to it, so the executor refuses it
  /// when the placement, the plan or the measured state changed since.
  std::optional<int> step;
  std::string plan_revision;
  std::string state_hash;
};

/// Makes the robot an execution drives, given the sim cell it mirrors (the
/// digital twin whose stones the measurement sees), the cell's stones and
/// the robot cell the session loaded: how a face that may link sockets
/// (cairn serve) hands in a UR driver, which engine/session cannot link.
using RobotFactory = std::function<std::unique_ptr<execution::RobotDriver>(
    execution::SimDriver& twin, std::vector<const stones::Stone*> stones, const robot::Cell& cell)>;

/// How an execution runs.
struct ExecutionSetup {
  int threads = 1;            ///< the planner's, when it plans again
  std::string operator_name;  ///< who decides when a decision names no one
  /// The robot cell: its stones lie in its tray, a plan made for any
  /// orientation is re-planned within robot::kArmTrayTilt of how they lie,
  /// and without `robot` the sim robot is the cell's arm (robot::SimArmDriver).
  std::optional<robot::Cell> robot_cell;
  /// The robot to drive instead of the sim (e.g. a UR over RTDE), with its
  /// name for the journal ("ur://host"). Needs robot_cell.
  RobotFactory robot;
  std::string robot_name;
  /// Every transition is journaled here (created: it must not exist), with
  /// the face and operator of each decision; the header names `plan_file`
  /// as what was approved. Empty: no journal.
  std::filesystem::path journal;
  std::string plan_file;
};

class ExecutionConsole {
 public:
  ExecutionConsole();
  ~ExecutionConsole();  ///< stops the robot and joins the worker
  ExecutionConsole(const ExecutionConsole&) = delete;
  ExecutionConsole& operator=(const ExecutionConsole&) = delete;

  /// Starts executing `plan` in a sim cell of `cell` (the plan's placed
  /// stones first; `keep_alive` owns what they point into), the truth
  /// sensor with its default noise, approvals one by one (see
  /// ExecutionSetup). Replaces a finished or stopped execution.
  /// @throws InputError when the plan has no placements, names a stone not
  ///   in the cell, an execution is still running, or the robot cannot be
  ///   reached (naming it and why).
  void Start(const planning::Plan& plan, std::vector<const stones::Stone*> cell,
             std::shared_ptr<const void> keep_alive, ExecutionSetup setup);
  /// Approves the placement the view shows (or, with `decision.step`, the one
  /// the operator saw: a stale one is refused by the executor).
  /// @throws InputError as Executor::Approve, or "the execution is busy"
  ///   while the worker runs.
  void Approve(const ExecutionDecision& decision = {});
  /// @throws InputError as Approve.
  void Reject(execution::RejectChoice choice, const ExecutionDecision& decision = {});
  /// Thread safe, any time: the robot stops at once.
  void Stop();
  /// After a stop: measures afresh and asks again. @throws InputError when busy.
  void Resume();

  bool busy() const { return busy_.load(); }
  const ExecutionView& view() const { return view_; }
  /// Applies what a finished Advance found. Returns true when the view changed.
  bool Sync();
  /// Blocks until the worker is idle, then Sync (scripts and tests).
  void Wait();

 private:
  struct Run;
  void Advance();
  void RequireIdle() const;

  std::shared_ptr<Run> run_;
  std::thread worker_;
  std::atomic<bool> busy_{false};
  std::mutex mutex_;
  std::optional<ExecutionView> ready_;
  ExecutionView view_;
  std::vector<ExecutionRow> rejected_;  // the operator's rejections, shown with the rows
  std::string operator_;
};

}  // namespace cairn::session
