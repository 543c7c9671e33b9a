#include "web/server/session_host.h"

#include <chrono>

#include "engine/core/error.h"
#include "engine/core/json_text.h"
#include "engine/execution/execution_record.h"
#include "engine/stones/stone_library.h"

namespace cairn::web {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

json Vector(const Eigen::Vector3d& v) {
  return json::array({v.x(), v.y(), v.z()});
}

const char* StatusName(execution::ExecutorStatus status) {
  switch (status) {
    case execution::ExecutorStatus::kRunning:
      return "running";
    case execution::ExecutorStatus::kAwaitingApproval:
      return "awaiting_approval";
    case execution::ExecutorStatus::kStopped:
      return "stopped";
    case execution::ExecutorStatus::kFinished:
      return "finished";
  }
  return "running";
}

const char* LevelName(session::LogEntry::Level level) {
  switch (level) {
    case session::LogEntry::Level::kError:
      return "error";
    case session::LogEntry::Level::kWarning:
      return "warning";
    case session::LogEntry::Level::kInfo:
      return "info";
  }
  return "info";
}

json VerdictJson(const planning::StabilityVerdict& verdict) {
  json stones = json::array();
  for (const planning::StoneStability& s : verdict.stones) {
    stones.push_back({{"stone_id", s.stone_id},
                      {"stands", s.stands},
                      {"max_displacement", s.max_displacement},
                      {"max_rotation", s.max_rotation}});
  }
  return {{"evaluated", verdict.evaluated}, {"stands", verdict.stands}, {"stones", stones}};
}

}  // namespace

// ---------------------------------------------------------------- JSON views

json StoneJson(const stones::Stone& stone) {
  const Eigen::AlignedBox3d bounds = stone.mesh.Bounds();
  return {{"id", stone.id},
          {"status", stones::ToString(stone.status)},
          {"refusal", stone.refusal},
          {"warnings", stone.warnings},
          {"mass", stone.mass.mass},
          {"volume", stone.mass.volume},
          {"density", stone.mass.density},
          {"friction", stone.friction},
          {"center_of_mass", Vector(stone.mass.center_of_mass)},
          {"size", bounds.isEmpty() ? json::array({0, 0, 0}) : Vector(bounds.sizes())},
          {"faces", stone.mesh.faces.size()},
          {"simulation_faces", stone.simulation_mesh.faces.size()},
          {"color", json::array({stone.color.x(), stone.color.y(), stone.color.z()})},
          {"mesh", "/api/stones/" + stone.id + "/mesh.glb"},
          {"thumbnail", "/api/stones/" + stone.id + "/thumbnail.png"}};
}

json LibraryJson(const session::Session& session) {
  json stones = json::array();
  for (const stones::Stone& stone : session.stones()) stones.push_back(StoneJson(stone));
  return {{"folder", session.project().library}, {"stones", stones}};
}

json PlanStateJson(const session::Session& session) {
  const project::Project& project = session.project();
  json plan = planning::PlanToJson(project.plan);
  // Each placement also with its weighted terms (what adds up to its total)
  // and where the design shows it now.
  json& placements = plan["placements"];
  for (size_t i = 0; i < project.plan.placements.size() && i < placements.size(); ++i) {
    json terms = json::array();
    for (const planning::WeightedTerm& term :
         planning::WeightedTerms(project.plan.placements[i].cost, project.plan.parameters)) {
      terms.push_back({{"name", term.name},
                       {"term", term.term},
                       {"weight", term.weight},
                       {"weighted", term.weighted}});
    }
    placements[i]["index"] = i;
    placements[i]["weighted_terms"] = terms;
  }
  json drop_test = nullptr;
  if (const auto& result = session.drop_test()) {
    drop_test = {{"revision", result->revision},
                 {"current", result->revision == session.revision()},
                 {"stands", result->stands()},
                 {"bullet", VerdictJson(result->verdict)},
                 {"mujoco", VerdictJson(result->mujoco)},
                 {"equilibrium",
                  {{"evaluated", result->equilibrium.evaluated},
                   {"feasible", result->equilibrium.feasible},
                   {"load_factor", result->equilibrium.load_factor},
                   {"failure", result->equilibrium.failure}}}};
  }
  return {{"revision", session.revision()},
          {"path", session.project_path().string()},
          {"dirty", session.dirty()},
          {"library", project.library},
          {"tower_count", project.tower_count},
          {"undo", session.UndoLabel()},
          {"redo", session.RedoLabel()},
          {"selected", session.selected()},
          {"plan", plan},
          {"drop_test", drop_test}};
}

json JobStateJson(const session::Session& session, const std::string& job_id) {
  const session::BackgroundJob& job = session.job();
  if (!job.running()) return {{"running", false}, {"id", nullptr}};
  return {{"running", true},
          {"id", job_id},
          {"label", job.label()},
          {"progress", job.progress()},
          {"stage", job.stage()}};
}

json SimulationStateJson(const session::Session& session) {
  const session::SimulationPreview& simulation = session.simulation();
  return {{"playing", simulation.playing},
          {"time", simulation.time},
          {"speed", simulation.speed},
          {"active", session.SimulationActive()}};
}

json ExecutionStateJson(const session::Session& session) {
  const session::ExecutionView& view = session.execution().view();
  json rows = json::array();
  for (const session::ExecutionRow& row : view.rows) {
    rows.push_back({{"step", row.step},
                    {"stone_id", row.stone_id},
                    {"state", execution::ToString(row.state)},
                    {"approved_by", row.approved_by},
                    {"failure", row.failure}});
  }
  json pending = nullptr;
  if (view.pending) {
    const execution::ApprovalRequest& p = *view.pending;
    pending = {{"step", p.step},
               {"stone_id", p.stone_id},
               {"target", planning::PoseToJson(p.target)},
               {"cost", planning::CostToJson(p.cost)},
               {"margin", {{"trials", p.robust_trials}, {"passed", p.robust_passed}}},
               {"verified", p.verified},
               {"followed_plan", p.followed_plan},
               {"plan_revision", p.plan_revision},
               {"state_hash", p.state_hash}};
  }
  json cell = json::array();
  for (size_t i = 0; i < view.cell_ids.size() && i < view.cell_poses.size(); ++i) {
    cell.push_back(
        {{"stone_id", view.cell_ids[i]}, {"pose", planning::PoseToJson(view.cell_poses[i])}});
  }
  return {{"active", view.active},
          {"busy", session.execution().busy()},
          {"status", StatusName(view.status)},
          {"pending", pending},
          {"rows", rows},
          {"stack", view.stack},
          {"cell", cell},
          {"placed", view.placed},
          {"requested", view.requested},
          {"outcome", view.outcome}};
}

// ---------------------------------------------------------------- SessionHost

SessionHost::SessionHost(SessionHostOptions options) : options_(std::move(options)) {
  session_ = std::make_unique<session::Session>(options_.state_folder);
  if (options_.planner_threads > 0) session_->planner_threads = options_.planner_threads;
  // Open on this thread before the loop exists: a session that cannot be
  // opened stops the server from starting, with the file's message.
  auto last_error = [this] {
    return session_->log().empty() ? std::string("unknown error") : session_->log().back().text;
  };
  if (!options_.project.empty() && fs::exists(options_.project)) {
    if (!session_->Open(options_.project)) throw InputError(last_error());
  }
  if (!options_.library.empty()) {
    if (!session_->LoadLibrary(options_.library, options_.library_unit)) {
      throw InputError(last_error());
    }
  }
  if (!options_.cell.empty() && !session_->LoadCell(options_.cell.string())) {
    throw InputError(last_error());
  }
  if (options_.robot) {
    if (options_.cell.empty())
      throw InputError(options_.robot_name + ": needs the robot cell (--cell)");
    session_->SetRobot(options_.robot, options_.robot_name);
  }
  if (!options_.project.empty() && !fs::exists(options_.project)) {
    if (!session_->Save(options_.project)) throw InputError(last_error());
  }
  Publish();
  loop_ = std::thread([this] { Loop(); });
}

SessionHost::~SessionHost() {
  {
    std::lock_guard<std::mutex> lock(queue_mutex_);
    stopping_.store(true);
  }
  wake_.notify_all();
  if (loop_.joinable()) loop_.join();
  session_->StopExecution();
  session_->CancelJob();
  SaveIfChanged();
}

void SessionHost::Post(Task task) {
  {
    std::lock_guard<std::mutex> lock(queue_mutex_);
    if (stopping_.load()) throw EnvironmentError("the session is shutting down");
    queue_.push_back(std::move(task));
  }
  wake_.notify_one();
}

std::shared_ptr<const std::string> SessionHost::StateText() const {
  std::lock_guard<std::mutex> lock(state_mutex_);
  return state_text_;
}

std::string SessionHost::RunningJob() const {
  std::lock_guard<std::mutex> lock(state_mutex_);
  return running_job_;
}

void SessionHost::SetPublisher(std::function<void(const std::string&)> publisher) {
  std::lock_guard<std::mutex> lock(state_mutex_);
  publisher_ = std::move(publisher);
}

std::string SessionHost::BeginJob(const std::string& kind) {
  job_id_ = kind + "-" + std::to_string(++job_counter_);
  std::lock_guard<std::mutex> lock(state_mutex_);
  running_job_ = job_id_;
  return job_id_;
}

void SessionHost::Loop() {
  using Clock = std::chrono::steady_clock;
  const auto period = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(1.0 / options_.frames_per_second));
  Clock::time_point last = Clock::now();
  Clock::time_point next = last + period;
  while (!stopping_.load()) {
    {
      std::unique_lock<std::mutex> lock(queue_mutex_);
      wake_.wait_until(lock, next, [this] { return stopping_.load() || !queue_.empty(); });
    }
    RunCommands();
    const Clock::time_point now = Clock::now();
    if (now >= next) {
      session_->Sync(std::chrono::duration<double>(now - last).count());
      last = now;
      next = now + period;
    }
    SaveIfChanged();
    Publish();
    for (auto& deliver : deliveries_) deliver();
    deliveries_.clear();
  }
  // Commands that came in while stopping: answered, never left waiting.
  RunCommands();
  for (auto& deliver : deliveries_) deliver();
  deliveries_.clear();
}

void SessionHost::RunCommands() {
  std::deque<Task> commands;
  {
    std::lock_guard<std::mutex> lock(queue_mutex_);
    commands.swap(queue_);
  }
  for (Task& command : commands) deliveries_.push_back(command(*session_));
}

void SessionHost::SaveIfChanged() {
  if (!session_->dirty()) return;
  if (session_->project_path().empty()) {
    session_->Autosave();
  } else {
    session_->Save();
  }
}

void SessionHost::Publish() {
  std::vector<std::string> messages;
  // The plan (and the drop test, which belongs to a revision) when changed.
  const long long drop_revision = session_->drop_test() ? session_->drop_test()->revision : -1;
  if (session_->revision() != published_revision_ || drop_revision != published_drop_revision_ ||
      published_plan_.is_null() || session_->dirty() != published_plan_.value("dirty", false)) {
    published_plan_ = PlanStateJson(*session_);
    published_revision_ = session_->revision();
    published_drop_revision_ = drop_revision;
    messages.push_back(DumpJson(json{{"type", "plan"}, {"plan", published_plan_}}));
  }
  if (!session_->job().running() && !job_id_.empty()) {
    job_id_.clear();
    std::lock_guard<std::mutex> lock(state_mutex_);
    running_job_.clear();
  }
  json job = JobStateJson(*session_, job_id_);
  if (job != published_job_) {
    published_job_ = job;
    messages.push_back(DumpJson(json{{"type", "job"}, {"job", job}}));
  }
  json execution = ExecutionStateJson(*session_);
  if (execution != published_execution_) {
    published_execution_ = execution;
    messages.push_back(DumpJson(json{{"type", "execution"}, {"execution", execution}}));
  }
  json simulation = SimulationStateJson(*session_);
  if (simulation != published_simulation_) {
    published_simulation_ = simulation;
    // While the preview runs: the stones' poses, one frame per sync.
    if (session_->SimulationActive() && simulation["time"].get<double>() != last_frame_time_) {
      last_frame_time_ = simulation["time"].get<double>();
      json poses = json::array();
      for (int i = 0; i < static_cast<int>(session_->placements().size()); ++i) {
        poses.push_back(planning::PoseToJson(session_->DisplayPose(i)));
      }
      messages.push_back(
          DumpJson(json{{"type", "frame"}, {"simulation", simulation}, {"poses", poses}}));
    } else {
      messages.push_back(DumpJson(json{{"type", "simulation"}, {"simulation", simulation}}));
    }
  }
  const auto& log = session_->log();
  const std::string log_last = log.empty() ? "" : log.back().text;
  if (log.size() != published_log_ || log_last != published_log_last_) {
    json entries = json::array();
    // The log keeps 500 lines and drops 100 at a time: send what is new, or
    // the tail when it was trimmed.
    const size_t from =
        log.size() > published_log_ ? published_log_ : (log.size() > 20 ? log.size() - 20 : 0);
    for (size_t i = from; i < log.size(); ++i) {
      entries.push_back({{"level", LevelName(log[i].level)}, {"text", log[i].text}});
    }
    published_log_ = log.size();
    published_log_last_ = log_last;
    messages.push_back(DumpJson(json{{"type", "log"}, {"entries", entries}}));
  }
  if (messages.empty()) return;

  json tail = json::array();
  for (size_t i = log.size() > 20 ? log.size() - 20 : 0; i < log.size(); ++i) {
    tail.push_back({{"level", LevelName(log[i].level)}, {"text", log[i].text}});
  }
  auto state =
      std::make_shared<const std::string>(DumpJson(json{{"type", "state"},
                                                        {"plan", published_plan_},
                                                        {"job", published_job_},
                                                        {"execution", published_execution_},
                                                        {"simulation", published_simulation_},
                                                        {"log", tail}}));
  std::function<void(const std::string&)> publisher;
  {
    std::lock_guard<std::mutex> lock(state_mutex_);
    state_text_ = std::move(state);
    publisher = publisher_;
  }
  if (publisher) {
    for (const std::string& message : messages) publisher(message);
  }
}

}  // namespace cairn::web
