#include "engine/session/execution_console.h"

#include <algorithm>

#include "engine/core/error.h"
#include "engine/execution/journal.h"
#include "engine/execution/measurement.h"
#include "engine/execution/sim_driver.h"
#include "engine/robot/sim_arm_driver.h"
#include "engine/stones/stone.h"

namespace cairn::session {

// Everything one execution owns; shared with the worker thread, which alone
// touches it while busy_.
struct ExecutionConsole::Run {
  Run(std::vector<const stones::Stone*> stones_in, const execution::ExecutionSettings& s,
      unsigned long long seed, const ExecutionSetup& setup,
      std::optional<execution::JournalWriter> journal_in)
      : journal(std::move(journal_in)),
        stones(std::move(stones_in)),
        settings(s),
        robot(stones, settings.planner, settings.reality, settings.placement),
        external(setup.robot ? setup.robot(robot, stones, *setup.robot_cell) : nullptr),
        arm(setup.robot_cell && !external ? std::make_unique<robot::SimArmDriver>(
                                                ArmOptions(*setup.robot_cell), robot, stones)
                                          : nullptr),
        sensor(execution::ParsePoseNoise("pos=1mm,rot=0.5deg")),
        judge(stones, settings.tolerance),
        executor(
            stones, settings, driver(),
            [this](const std::vector<Eigen::Isometry3d>& priors, std::uint64_t measure_seed) {
              return sensor.Measure(robot.reality(), priors, measure_seed);
            },
            judge, seed, 0, journal ? &*journal : nullptr) {
    if (const execution::DriverResult connected = driver().Connect(); !connected.ok()) {
      throw InputError("robot " + driver().name() + ": " + connected.reason);
    }
  }

  static robot::SimArmOptions ArmOptions(const robot::Cell& cell) {
    robot::SimArmOptions options;
    options.cell = cell;
    return options;
  }
  execution::RobotDriver& driver() {
    if (external) return *external;
    return arm ? static_cast<execution::RobotDriver&>(*arm) : robot;
  }

  ExecutionView Snapshot() const {
    ExecutionView view;
    view.active = true;
    if (journal) view.journal = journal->path();
    view.status = executor.status();
    const execution::RunRecord& record = executor.record();
    for (const execution::StepRecord& s : record.steps) {
      view.rows.push_back({s.step, s.stone_id, s.state, s.approved_by, s.failure});
    }
    if (const execution::ApprovalRequest* pending = executor.pending()) {
      view.pending = *pending;
      view.rows.push_back(
          {pending->step, pending->stone_id, execution::PlacementState::kAwaitingApproval, "", ""});
    }
    const execution::RealityWorld& reality = robot.reality();
    for (int i = 0; i < reality.stone_count(); ++i) {
      view.cell_ids.push_back(reality.stone(i).id);
      view.cell_poses.push_back(reality.TrueMeshPose(i));
    }
    view.stack = executor.StackIndices();
    if (arm) {
      view.cell = arm->robot_cell();
      view.arm_joints = arm->joints();
      view.gripper_opening = arm->opening();
      view.arm_path = arm->last_motion().TcpPath(view.cell->model, view.cell->mount);
    }
    view.outcome = record.outcome;
    view.placed = record.stacked;
    view.requested = record.requested;
    return view;
  }

  std::optional<execution::JournalWriter> journal;  // first: the executor writes to it
  std::shared_ptr<const void> keep_alive;           // owns what `stones` point into
  std::vector<const stones::Stone*> stones;
  execution::ExecutionSettings settings;
  execution::SimDriver robot;
  std::unique_ptr<execution::RobotDriver>
      external;                              // a robot handed in (a UR), mirrored by `robot`
  std::unique_ptr<robot::SimArmDriver> arm;  // with a robot cell: the arm that moves `robot`
  execution::TruthMeasurement sensor;
  execution::MeasuredJudge judge;
  execution::Executor executor;
};

ExecutionConsole::ExecutionConsole() = default;

ExecutionConsole::~ExecutionConsole() {
  if (run_) run_->executor.Stop();
  if (worker_.joinable()) worker_.join();
}

void ExecutionConsole::Start(const planning::Plan& plan, std::vector<const stones::Stone*> cell,
                             std::shared_ptr<const void> keep_alive, ExecutionSetup setup) {
  RequireIdle();
  if (plan.placements.empty()) throw InputError("execute: the design has no placements");
  execution::ExecutionSettings settings;
  if (setup.robot && !setup.robot_cell) {
    throw InputError("execute: " + setup.robot_name + " needs the robot cell (--cell)");
  }
  const std::optional<robot::Cell>& robot_cell = setup.robot_cell;
  if (robot_cell) robot::LayStonesInTray(*robot_cell, settings.reality);
  if (static_cast<int>(cell.size()) > execution::TableSlots(settings.reality)) {
    cell.resize(static_cast<size_t>(execution::TableSlots(settings.reality)));
  }
  settings.planner = plan.parameters;
  // A gripper from above cannot turn a stone over (simulate --cell does the same).
  if (robot_cell && !(settings.planner.max_tray_tilt > 0.0)) {
    settings.planner.max_tray_tilt = robot::kArmTrayTilt;
  }
  settings.count = static_cast<int>(plan.placements.size());
  settings.threads = setup.threads;
  settings.reality.seed = execution::StreamSeed(plan.seed, 0, execution::ExecutionStream::kReality);
  if (worker_.joinable()) worker_.join();
  std::optional<execution::JournalWriter> journal;
  if (!setup.journal.empty()) {
    execution::JournalHeader header;
    header.plan_file = setup.plan_file.empty() ? "(unsaved design)" : setup.plan_file;
    header.plan_hash = execution::Fingerprint(planning::PlanToJson(plan).dump());
    header.library = plan.library;
    header.robot = setup.robot  ? setup.robot_name
                   : robot_cell ? "sim:" + robot_cell->model.name
                                : "sim";
    header.measurement = "truth";
    header.seed = plan.seed;
    header.approval_mode = "each";
    std::error_code error;
    std::filesystem::create_directories(setup.journal.parent_path(), error);
    journal.emplace(execution::JournalWriter::Create(setup.journal, header));
  }
  auto run = std::make_shared<Run>(std::move(cell), settings, plan.seed, setup, std::move(journal));
  run->executor.Follow(plan);
  run->keep_alive = std::move(keep_alive);
  run_ = std::move(run);
  operator_ = std::move(setup.operator_name);
  view_ = ExecutionView{};
  rejected_.clear();
  view_.active = true;
  view_.requested = settings.count;
  Advance();
}

void ExecutionConsole::RequireIdle() const {
  if (busy_.load()) throw InputError("the execution is busy: wait for it, or stop it");
}

void ExecutionConsole::Approve(const ExecutionDecision& decision) {
  RequireIdle();
  if (!run_ || !view_.pending) throw InputError("no placement is awaiting approval");
  execution::Approval approval = execution::ApprovalOf(
      *view_.pending, decision.operator_name.empty() ? operator_ : decision.operator_name,
      decision.face);
  if (decision.step) {
    approval.step = *decision.step;
    approval.plan_revision = decision.plan_revision;
    approval.state_hash = decision.state_hash;
  }
  run_->executor.Approve(approval);
  Advance();
}

void ExecutionConsole::Reject(execution::RejectChoice choice, const ExecutionDecision& decision) {
  RequireIdle();
  if (!run_ || !view_.pending) throw InputError("no placement is awaiting approval");
  const std::string who = decision.operator_name.empty() ? operator_ : decision.operator_name;
  run_->executor.Reject(decision.step.value_or(view_.pending->step), choice, who, decision.face);
  // The executor records placements that ran; the console also lists the
  // operator's rejections.
  rejected_.push_back({view_.pending->step, view_.pending->stone_id,
                       execution::PlacementState::kRejected, who, ""});
  Advance();
}

void ExecutionConsole::Stop() {
  if (!run_) return;
  run_->executor.Stop();
  if (!busy_.load()) Advance();  // records the stop
}

void ExecutionConsole::Resume() {
  RequireIdle();
  if (!run_) throw InputError("no execution to resume");
  run_->executor.Resume();
  Advance();
}

void ExecutionConsole::Advance() {
  if (worker_.joinable()) worker_.join();
  busy_.store(true);
  view_.pending.reset();  // nothing to approve while the worker runs
  view_.status = execution::ExecutorStatus::kRunning;
  worker_ = std::thread([this, run = run_, before = view_] {
    ExecutionView view;
    try {
      run->executor.Advance();
      view = run->Snapshot();
    } catch (const std::exception& error) {  // Advance keeps its errors; a snapshot may not
      view = before;
      view.outcome = std::string("error: ") + error.what();
      view.status = execution::ExecutorStatus::kFinished;
    }
    std::lock_guard<std::mutex> lock(mutex_);
    ready_ = std::move(view);
    busy_.store(false);
  });
}

bool ExecutionConsole::Sync() {
  std::optional<ExecutionView> ready;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ready.swap(ready_);
  }
  if (!ready) return false;
  if (worker_.joinable()) worker_.join();
  view_ = std::move(*ready);
  // Rejections in step order, each before what its step became.
  view_.rows.insert(view_.rows.begin(), rejected_.begin(), rejected_.end());
  std::stable_sort(view_.rows.begin(), view_.rows.end(),
                   [](const ExecutionRow& a, const ExecutionRow& b) { return a.step < b.step; });
  return true;
}

void ExecutionConsole::Wait() {
  if (worker_.joinable()) worker_.join();
  Sync();
}

}  // namespace cairn::session
