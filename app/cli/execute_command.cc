// `cairn execute`: builds an approved plan (or a project's plan) with a
// robot, asking the operator before every placement, journalling every
// transition so that a crash is resumed with --resume (docs/execution.md).
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "app/cli/commands.h"
#include "engine/core/atomic_file.h"
#include "engine/core/error.h"
#include "engine/core/text.h"
#include "engine/execution/detector_measurement.h"
#include "engine/execution/executor.h"
#include "engine/execution/fault_injection.h"
#include "engine/execution/journal.h"
#include "engine/execution/measurement.h"
#include "engine/execution/plan_cell.h"
#include "engine/execution/pose_noise.h"
#include "engine/execution/sim_driver.h"
#include "engine/perception/library_models.h"
#include "engine/planning/plan.h"
#include "engine/robot/camera_view.h"
#include "engine/robot/cell.h"
#include "engine/robot/sim_arm_driver.h"
#include "engine/robot/ur/ur_clients.h"
#include "engine/robot/ur/ur_driver.h"
#include "engine/stones/stone_library.h"
#include "ui/render/figures.h"

namespace cairn::cli {
namespace {

// "0.012 area + 0.004 energy + …": the terms as they count in the total.
std::string WeightedTermsText(const planning::CostBreakdown& cost,
                              const planning::PlannerParameters& parameters) {
  std::string text;
  for (const planning::WeightedTerm& term : planning::WeightedTerms(cost, parameters)) {
    if (term.weight == 0.0) continue;
    text += (text.empty() ? "" : " + ") + Fixed(term.weighted, 3) + " " + term.name;
  }
  return text;
}

namespace fs = std::filesystem;
using execution::ExecutorStatus;
using nlohmann::json;

struct ExecuteArgs {
  std::string input;  // plan or project
  std::string library;
  std::string unit = "cm";
  std::string robot = "sim";
  std::string journal;
  bool resume = false;
  std::string approve = "each";
  std::string operator_name;
  std::string measure = "detect";
  std::string measure_noise = "pos=1mm,rot=0.5deg";
  std::string noise;               // empty: the plan's model of the robot
  std::string reality = "bullet";  // the sim cell's engine
  unsigned long long seed = 1;
  int threads = 0;
  std::string output;
  bool no_render = false;
  std::string cell;    // ur://: the robot cell file
  double speed = 0.1;  // ur://: fraction of the arm's limits
  bool dry_run = false;
  std::vector<std::string> inject;  // sim: faults to inject (fault_injection.h)
};

std::string DefaultOperator() {
  if (const char* user = std::getenv("USER"); user != nullptr && *user != '\0') return user;
  if (const char* login = getlogin(); login != nullptr) return login;
  return "operator";
}

// The operator's answers: a terminal is asked, a pipe or file is read one
// answer per line (scripts and tests drive it that way).
class OperatorConsole {
 public:
  explicit OperatorConsole(bool approve_all) : approve_all_(approve_all), tty_(isatty(0) != 0) {}

  // "a", "r", "s", or "" when standard input ended.
  std::string Ask(const std::string& question) {
    if (tty_) std::cout << question << std::flush;
    std::string line;
    if (!std::getline(std::cin, line)) return "";
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
    while (!line.empty() && line.front() == ' ') line.erase(line.begin());
    if (!tty_) std::cout << question << line << "\n";
    return line;
  }
  bool approve_all() const { return approve_all_; }

 private:
  bool approve_all_;
  bool tty_;
};

class ExecuteSession {
 public:
  explicit ExecuteSession(const ExecuteArgs& args) : args_(args) {}
  int Run();

 private:
  void CheckArgs() const;
  void OpenJournal(const execution::JournalHeader& header);
  void Preview(const execution::ApprovalRequest& request);
  bool Decide(execution::Executor& executor);
  void WriteReport(const execution::Executor& executor);

  const ExecuteArgs& args_;
  fs::path output_;
  planning::Plan plan_;
  std::vector<const stones::Stone*> stones_;
  std::optional<execution::JournalReplay> replay_;
  std::optional<execution::JournalWriter> journal_;
  std::unique_ptr<execution::SimDriver> robot_;  // the cell's stones (the twin)
  std::unique_ptr<robot::ur::UrDriver> ur_;      // --robot ur://: the arm
  std::unique_ptr<robot::SimArmDriver> arm_;     // --robot sim --cell: the cell's arm, simulated
  execution::RobotDriver* driver_ = nullptr;     // what the executor drives
  std::unique_ptr<render::TowerRenderer> renderer_;
  std::string render_problem_;
  std::string operator_;
  std::unique_ptr<OperatorConsole> console_;
};

void ExecuteSession::CheckArgs() const {
  if (args_.robot.rfind("ur://", 0) == 0) {
    if (args_.approve == "all") {
      throw InputError("--approve all: simulation only; a real robot (" + args_.robot +
                       ") needs --approve each");
    }
    robot::ur::ParseUrAddress(args_.robot);
    if (args_.cell.empty()) {
      throw InputError("--robot " + args_.robot +
                       ": needs --cell FILE (the robot cell, e.g. assets/cells/ur10_table.json)");
    }
    if (!(args_.speed > 0.0 && args_.speed <= 1.0)) {
      throw InputError("--speed " + std::to_string(args_.speed) +
                       ": a fraction of the arm's limits in (0, 1]");
    }
  } else if (args_.dry_run) {
    throw InputError("--dry-run: only for --robot ur://HOST (the sim robot sends nothing anyway)");
  }
  if (args_.robot != "sim" && args_.robot.rfind("ur://", 0) != 0) {
    throw InputError("--robot '" + args_.robot + "': must be sim or ur://HOST");
  }
  if (args_.approve != "each" && args_.approve != "all") {
    throw InputError("--approve '" + args_.approve + "': must be each or all");
  }
  if (args_.measure != "detect" && args_.measure != "truth") {
    throw InputError("--measure '" + args_.measure + "': must be detect or truth");
  }
  if (!args_.inject.empty()) {
    if (args_.robot != "sim") {
      throw InputError(
          "--inject: for the sim robot only; the UR emulator injects its own faults "
          "(cairn robot emulate --inject)");
    }
    if (args_.resume) {
      throw InputError("--inject: a resumed execution's fault has passed; inject into a new one");
    }
    for (const std::string& text : args_.inject) {
      const execution::FaultInjection fault = execution::ParseFaultInjection(text, args_.seed);
      if (!execution::IsSensorFault(fault.kind) && !args_.cell.empty()) {
        throw InputError("--inject '" + text +
                         "': robot faults are injected by the sim robot without an arm (no "
                         "--cell); sensor faults work with both");
      }
    }
  }
}

void ExecuteSession::OpenJournal(const execution::JournalHeader& header) {
  const fs::path path = args_.journal;
  if (!args_.resume) {
    journal_.emplace(execution::JournalWriter::Create(path, header));
    return;
  }
  if (!fs::exists(path)) throw InputError(args_.journal + ": no journal to resume");
  replay_ = execution::ReadJournal(path);
  if (!replay_->warning.empty())
    std::cerr << "cairn execute: warning: " << replay_->warning << "\n";
  const execution::JournalHeader& was = replay_->header;
  auto canonical = [](const std::string& p) {
    std::error_code error;
    const fs::path c = fs::weakly_canonical(p, error);
    return error ? p : c.string();
  };
  if (canonical(was.plan_file) != canonical(header.plan_file)) {
    throw InputError(args_.journal + ": written for plan " + was.plan_file + ", not " +
                     header.plan_file);
  }
  if (was.plan_hash != header.plan_hash) {
    throw InputError(header.plan_file + ": changed since it was approved (journal " +
                     args_.journal + " has fingerprint " + was.plan_hash + ", the file now " +
                     header.plan_hash + ")");
  }
  if (was.library_hash != header.library_hash) {
    throw InputError(args_.journal + ": written for another library (" + was.library + "), not " +
                     header.library);
  }
  if (was.robot != header.robot) {
    throw InputError(args_.journal + ": written for robot " + was.robot + ", not " + header.robot);
  }
  journal_.emplace(execution::JournalWriter::Continue(path));
}

void ExecuteSession::Preview(const execution::ApprovalRequest& request) {
  const std::string row =
      "step " + std::to_string(request.step) + "  " + request.stone_id + "  cost " +
      Fixed(request.cost.total, 3) + " (" + WeightedTermsText(request.cost, plan_.parameters) +
      ")  margin " + std::to_string(request.robust_passed) + "/" +
      std::to_string(request.robust_trials) + (request.verified ? "  verified" : "  UNVERIFIED") +
      (request.followed_plan ? "  from the plan" : "  planned again") + "  target (" +
      Fixed(request.target.translation().x() * 1e3, 1) + ", " +
      Fixed(request.target.translation().y() * 1e3, 1) + ", " +
      Fixed(request.target.translation().z() * 1e3, 1) + ") mm  on " +
      std::to_string(request.measured_stack.size()) + " measured stones  state " +
      request.state_hash.substr(0, 8);
  std::cout << row << "\n";
  if (args_.no_render || !render_problem_.empty()) return;
  render::CellPicture picture;
  picture.stones = stones_;
  const execution::RealityWorld& reality = robot_->reality();
  for (int i = 0; i < reality.stone_count(); ++i) picture.poses.push_back(reality.TrueMeshPose(i));
  for (const auto& [id, pose] : request.measured_stack) {
    for (size_t i = 0; i < stones_.size(); ++i) {
      if (stones_[i]->id == id) picture.framed.push_back(static_cast<int>(i));
    }
  }
  picture.ghosts.push_back({request.stone_index, request.target, {0.2f, 0.75f, 0.35f}});
  picture.label = "step " + std::to_string(request.step) + ": " + request.stone_id + " - cost " +
                  Fixed(request.cost.total, 2) + ", margin " +
                  std::to_string(request.robust_passed) + "/" +
                  std::to_string(request.robust_trials);
  const fs::path path = output_ / ("preview-step-" + std::to_string(request.step) + ".png");
  try {
    if (!renderer_) renderer_ = std::make_unique<render::TowerRenderer>();
    renderer_->RenderCell(picture, path.string());
    std::cout << "  preview " << path.string() << "\n";
  } catch (const EnvironmentError& error) {
    render_problem_ = error.what();
    std::cerr << "cairn execute: no previews: " << error.what() << "\n";
  }
}

// Asks about the pending placement. Returns false when the operator stopped.
bool ExecuteSession::Decide(execution::Executor& executor) {
  const execution::ApprovalRequest request = *executor.pending();
  Preview(request);
  if (console_->approve_all()) {
    executor.Approve(execution::ApprovalOf(request, operator_));
    return true;
  }
  while (true) {
    const std::string answer = console_->Ask("[a]pprove / [r]eject / [s]top: ");
    if (answer == "a" || answer == "approve") {
      executor.Approve(execution::ApprovalOf(request, operator_));
      return true;
    }
    if (answer == "s" || answer == "stop" || answer.empty()) {
      if (answer.empty()) std::cout << "standard input ended: stopping\n";
      executor.Reject(request.step, execution::RejectChoice::kStop, operator_);
      return false;
    }
    if (answer == "r" || answer == "reject") {
      const std::string choice =
          console_->Ask("rejected: [k] skip this stone / [p] re-plan without it / [s]top: ");
      if (choice == "k" || choice == "skip") {
        executor.Reject(request.step, execution::RejectChoice::kSkip, operator_);
        return true;
      }
      if (choice == "p" || choice == "replan") {
        executor.Reject(request.step, execution::RejectChoice::kReplanWithout, operator_);
        return true;
      }
      executor.Reject(request.step, execution::RejectChoice::kStop, operator_);
      return false;
    }
    std::cout << "answer a, r or s\n";
  }
}

void ExecuteSession::WriteReport(const execution::Executor& executor) {
  const execution::RunRecord& record = executor.record();
  json steps = json::array();
  for (const execution::StepRecord& s : record.steps) {
    steps.push_back(json{{"step", s.step},
                         {"stone", s.stone_id},
                         {"state", execution::ToString(s.state)},
                         {"success", s.success},
                         {"failure", s.failure},
                         {"approved_by", s.approved_by},
                         {"reconciled", s.reconciled},
                         {"followed_plan", s.followed_plan},
                         {"replanned", s.replanned},
                         {"cost", s.cost.total},
                         {"target", planning::PoseToJson(s.target)},
                         {"measured_pose", planning::PoseToJson(s.measured_pose)},
                         {"placed_displacement_m", s.placed_displacement},
                         {"robot_time_s", s.robot_time},
                         {"times_s",
                          {{"pose_search", s.times.pose_search},
                           {"manipulation", s.times.manipulation},
                           {"detection", s.times.detection},
                           {"other", s.times.other}}}});
  }
  const std::vector<int>& picks = robot_->pick_counts();
  json stack = json::array();
  for (int index : executor.StackIndices())
    stack.push_back(stones_[static_cast<size_t>(index)]->id);
  json pick_counts = json::object();
  for (size_t i = 0; i < stones_.size(); ++i) pick_counts[stones_[i]->id] = picks[i];
  const json report{{"schema", "cairn.execution-report/1"},
                    {"plan", args_.input},
                    {"robot", args_.robot},
                    {"measurement", args_.measure},
                    {"operator", operator_},
                    {"journal", args_.journal},
                    {"outcome", record.outcome},
                    {"placed", record.stacked},
                    {"requested", record.requested},
                    {"stack", stack},
                    {"pick_counts", pick_counts},
                    {"steps", steps}};
  WriteFileAtomically(output_ / "report.json", report.dump(2) + "\n");
  if (args_.no_render || !render_problem_.empty()) return;
  // As built (where the stones really are) beside the plan (ghosts, 0.35 m
  // along +x).
  render::CellPicture picture;
  picture.stones = stones_;
  const execution::RealityWorld& reality = robot_->reality();
  for (int i = 0; i < reality.stone_count(); ++i) picture.poses.push_back(reality.TrueMeshPose(i));
  picture.framed = executor.StackIndices();
  Eigen::Isometry3d beside = Eigen::Isometry3d::Identity();
  beside.translation().x() = 0.35;
  for (const planning::Placement& p : plan_.placements) {
    for (size_t i = 0; i < stones_.size(); ++i) {
      if (stones_[i]->id == p.stone_id) {
        picture.ghosts.push_back(
            {static_cast<int>(i), beside * p.settled_pose, {0.3f, 0.5f, 0.9f}});
      }
    }
  }
  picture.label = "as built (" + std::to_string(record.stacked) + " of " +
                  std::to_string(record.requested) + ") beside the plan (blue) - " + record.outcome;
  try {
    if (!renderer_) renderer_ = std::make_unique<render::TowerRenderer>();
    renderer_->RenderCell(picture, (output_ / "as-built.png").string());
  } catch (const EnvironmentError& error) {
    std::cerr << "cairn execute: no as-built render: " << error.what() << "\n";
  }
}

int ExecuteSession::Run() {
  CheckArgs();
  const bool ur = args_.robot.rfind("ur://", 0) == 0;
  std::optional<robot::Cell> cell;
  if (!args_.cell.empty()) cell = robot::ReadCell(args_.cell);
  operator_ = args_.operator_name.empty() ? DefaultOperator() : args_.operator_name;
  plan_ = execution::ReadPlanOrProject(args_.input);
  if (plan_.placements.empty()) throw InputError(args_.input + ": the plan has no placements");
  const std::string plan_hash = execution::FileFingerprint(args_.input);
  const stones::StoneLibrary library = stones::StoneLibrary::Open(args_.library, args_.unit);
  execution::ExecutionSettings settings;
  if (cell) robot::LayStonesInTray(*cell, settings.reality);
  stones_ = execution::CellStonesForPlan(plan_, library, args_.input, args_.library,
                                         execution::TableSlots(settings.reality));

  output_ = args_.output.empty() ? fs::path(args_.input).parent_path() / "execution"
                                 : fs::path(args_.output);
  if (output_.empty()) output_ = "execution";
  fs::create_directories(output_);

  settings.planner = plan_.parameters;
  settings.count = static_cast<int>(plan_.placements.size());
  settings.threads = args_.threads;
  settings.follow_plan = true;
  if (!args_.noise.empty()) settings.SetRobotError(execution::ParsePoseNoise(args_.noise));
  settings.reality.seed =
      execution::StreamSeed(args_.seed, 0, execution::ExecutionStream::kReality);
  try {
    settings.reality.engine = physics::ParseEngine(args_.reality);
  } catch (const InputError& error) {
    throw InputError("--reality: " + std::string(error.what()));
  }

  execution::JournalHeader header;
  header.plan_file = args_.input;
  header.plan_hash = plan_hash;
  header.library = args_.library;
  header.library_hash = execution::CellFingerprint(stones_);
  // The sim robot with the cell's arm is another robot than the one without:
  // a journal of one does not resume with the other.
  header.robot = cell && !ur ? "sim+arm" : args_.robot;
  header.measurement = args_.measure;
  header.seed = args_.seed;
  header.approval_mode = args_.approve;
  OpenJournal(header);

  // The sim cell lives beside the journal, so that it outlives this process.
  const fs::path cell_file = fs::path(args_.journal).string() + ".cell.json";
  if (!args_.resume) fs::remove(cell_file);
  // The sim arm's links are bodies of the cell, saved with it.
  robot_ = std::make_unique<execution::SimDriver>(
      stones_, settings.planner, settings.reality, settings.placement, cell_file,
      cell && !ur ? robot::ArmParts(*cell) : std::vector<execution::RobotPart>{});
  console_ = std::make_unique<OperatorConsole>(args_.approve == "all");
  driver_ = robot_.get();
  if (cell && !ur) {
    robot::SimArmOptions options;
    options.cell = *cell;
    options.state_file = fs::path(args_.journal).string() + ".arm.json";
    if (!args_.resume) fs::remove(options.state_file);
    arm_ = std::make_unique<robot::SimArmDriver>(options, *robot_, stones_);
    driver_ = arm_.get();
  }
  if (ur) {
    robot::ur::UrDriverOptions options;
    options.url = args_.robot;
    options.cell = *cell;
    options.speed = args_.speed;
    options.dry_run = args_.dry_run;
    options.state_file = fs::path(args_.journal).string() + ".ur.json";
    if (!args_.resume) fs::remove(options.state_file);
    options.confirm_unlock = [this](const std::string& question) {
      const std::string answer = console_->Ask(question + " [y/n]: ");
      return answer == "y" || answer == "yes";
    };
    ur_ = std::make_unique<robot::ur::UrDriver>(options, *robot_, stones_);
    driver_ = ur_.get();
  }
  if (const execution::DriverResult connected = driver_->Connect(); !connected.ok()) {
    throw InputError("--robot " + args_.robot + ": " + connected.reason);
  }
  if (ur_ && !args_.dry_run) {
    std::cout << "connected to " << args_.robot << " (controller " << ur_->controller_version()
              << "), speed " << args_.speed << " of the arm's limits\n";
  }
  if (cell && !(plan_.parameters.max_tray_tilt > 0.0)) {
    std::cerr << "cairn execute: warning: " << args_.input
              << " was planned for any orientation (max_tray_tilt 0): a gripper from above cannot "
                 "turn a stone over, so such placements will be refused; plan with --set "
                 "max_tray_tilt="
              << robot::kArmTrayTilt << " for the arm\n";
  }
  std::unique_ptr<execution::SceneMeasurement> sensor;
  if (args_.measure == "truth") {
    sensor = std::make_unique<execution::TruthMeasurement>(
        execution::ParsePoseNoise(args_.measure_noise));
  } else {
    execution::DetectorMeasurementOptions camera;
    if (arm_) {  // the sim arm moves the wrist camera to each view
      robot::SimArmDriver* arm = arm_.get();
      camera.place_camera = [arm](const Eigen::Isometry3d& wanted,
                                  const std::vector<Eigen::Isometry3d>& priors) {
        return arm->LookFrom(wanted, priors);
      };
    } else if (cell) {
      // With ur:// the images are the sim mirror's, from views the arm
      // reaches: no camera on the real arm is read, so it is not moved there.
      camera.place_camera = robot::WristCamera(*cell, stones_);
    }
    camera.model_cache = perception::DefaultModelCache(library);
    auto detector = std::make_unique<execution::DetectorMeasurement>(stones_, camera);
    for (const std::string& warning : detector->preparation().warnings)
      std::fprintf(stderr, "cairn: warning: %s\n", warning.c_str());
    sensor = std::move(detector);
  }
  if (!args_.inject.empty()) {
    std::vector<execution::FaultInjection> faults;
    for (const std::string& text : args_.inject)
      faults.push_back(execution::ParseFaultInjection(text, args_.seed));
    robot_->InjectFaults(faults);
    sensor = std::make_unique<execution::FaultySensor>(std::move(sensor), faults);
  }
  execution::MeasuredJudge judge(stones_, settings.tolerance);
  execution::ExecutorObservers observers;
  observers.transition = [](const execution::StepRecord& s) {
    if (s.state == execution::PlacementState::kPlaced ||
        s.state == execution::PlacementState::kFailed ||
        (s.state == execution::PlacementState::kStopped && !s.failure.empty())) {
      std::cout << "  step " << s.step << " " << s.stone_id << ": " << execution::ToString(s.state)
                << (s.failure.empty() ? "" : " (" + s.failure + ")")
                << (s.reconciled ? " (found done when measured afresh)" : "") << "\n";
    }
  };
  const execution::MeasureCell measure = [&](const std::vector<Eigen::Isometry3d>& priors,
                                             std::uint64_t seed) {
    return sensor->Measure(robot_->reality(), priors, seed);
  };
  execution::Executor executor(stones_, settings, *driver_, measure, judge, args_.seed, 0,
                               &*journal_, observers);
  if (replay_) {
    executor.Replay(*replay_, args_.journal);
    std::cout << "resuming " << args_.journal << ": " << executor.record().stacked << " of "
              << settings.count << " placed before\n";
  }
  // The approved plan, unless the journal carries the plan it was following
  // (re-planned on the way); a journal cut before its first plan entry
  // follows the approved one too, never a plan of its own.
  if (executor.followed_plan().placements.empty()) executor.Follow(plan_);
  std::cout << "executing " << args_.input << " (" << settings.count << " placements) with robot "
            << args_.robot << ", measuring by " << args_.measure << ", approvals: " << args_.approve
            << " by " << operator_ << "\n";
  ExecutorStatus status = executor.Advance();
  while (status == ExecutorStatus::kAwaitingApproval) {
    if (!Decide(executor)) break;
    status = executor.Advance();
  }
  status = executor.status();
  WriteReport(executor);
  const execution::RunRecord& record = executor.record();
  std::cout << (status == ExecutorStatus::kStopped ? "stopped" : record.outcome) << ": "
            << record.stacked << " of " << settings.count << " placed; report "
            << (output_ / "report.json").string() << ", journal " << args_.journal << "\n";
  if (status == ExecutorStatus::kStopped) {
    std::cout << "resume with: cairn execute " << args_.input << " --library " << args_.library
              << " --journal " << args_.journal << " --resume";
    if (ur_) std::cout << " --robot '" << args_.robot << "'";
    if (cell) std::cout << " --cell " << args_.cell;
    std::cout << "\n";
    return 3;
  }
  return record.stacked == settings.count && record.outcome == "complete" ? 0 : 2;
}

const CommandRegistration kExecuteCommand(55, [](CLI::App& root) {
  auto args = std::make_shared<ExecuteArgs>();
  CLI::App* cmd = root.add_subcommand(
      "execute", "Build an approved plan with a robot, the operator approving each placement");
  cmd->add_option("plan", args->input, "plan (cairn.plan/1) or project (cairn.project/1) file")
      ->required();
  cmd->add_option("--library", args->library, "stone library folder the plan was made from")
      ->required();
  cmd->add_option("--unit", args->unit, "unit of bare mesh files: mm, cm or m")
      ->capture_default_str();
  cmd->add_option("--robot", args->robot,
                  "sim (the digital twin's cell) or a UR controller: ur://HOST or "
                  "ur://HOST?rtde=P&script=P&dashboard=P")
      ->capture_default_str();
  cmd->add_option("--journal", args->journal,
                  "execution journal (JSON Lines; default: beside the plan, PLAN.journal.jsonl)");
  cmd->add_flag("--resume", args->resume,
                "continue the journal's execution: measure afresh and reconcile");
  cmd->add_option("--approve", args->approve,
                  "each (ask before every placement) or all (simulation only)")
      ->capture_default_str();
  cmd->add_option("--operator", args->operator_name, "who approves (default: the user name)");
  cmd->add_option("--measure", args->measure,
                  "detect (camera + detector) or truth (true pose + noise)")
      ->capture_default_str();
  cmd->add_option("--measure-noise", args->measure_noise, "error of --measure truth")
      ->capture_default_str();
  cmd->add_option("--noise", args->noise,
                  "the sim robot's placement error, e.g. pos=2mm,rot=1deg (default: the plan's "
                  "model of the robot, its robust_position_sigma and robust_rotation_sigma)");
  cmd->add_option("--reality", args->reality,
                  "engine the sim cell runs in: bullet (the planner's) or mujoco")
      ->capture_default_str();
  cmd->add_option("--seed", args->seed, "seed of the sim cell, its robot and sensor")
      ->capture_default_str();
  cmd->add_option("--threads", args->threads, "planner threads when re-planning (0: all cores)")
      ->capture_default_str();
  cmd->add_option("-o,--output", args->output,
                  "report folder: report.json, previews, as-built.png (default: beside the plan, "
                  "execution/)");
  cmd->add_flag("--no-render", args->no_render, "no preview or as-built renders (no OpenGL)");
  cmd->add_option("--cell", args->cell,
                  "the robot cell (arm, tool, table, tray, workspace), e.g. "
                  "assets/cells/ur10_table.json: required by --robot ur://; with --robot sim "
                  "the sim robot moves that arm, every motion checked against the true cell");
  cmd->add_option("--speed", args->speed,
                  "--robot ur://: fraction of the arm's speed and acceleration limits")
      ->capture_default_str();
  cmd->add_flag("--dry-run", args->dry_run,
                "--robot ur://: send nothing; print the URScript each placement would send");
  cmd->add_option("--inject", args->inject,
                  "--robot sim: inject a fault, KIND@PLACEMENT[xMEASUREMENTS] (repeatable): "
                  "slip, grasp-fails, protective-stop, connection-drop, no-frame, hole, "
                  "detector-empty, measurement-far (docs/reliability.md)");
  cmd->callback([args] {
    if (args->journal.empty()) {
      fs::path journal = args->input;
      journal.replace_extension(".journal.jsonl");
      args->journal = journal.string();
    }
    ExecuteSession session(*args);
    const int code = session.Run();
    if (code != 0) throw CommandExit{code, ""};
  });
});

}  // namespace
}  // namespace cairn::cli
