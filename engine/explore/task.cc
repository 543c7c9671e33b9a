#include "engine/explore/task.h"

#include <chrono>
#include <cmath>

#include "engine/core/atomic_file.h"
#include "engine/core/error.h"
#include "engine/core/json_text.h"
#include "engine/execution/measurement.h"
#include "engine/execution/plan_cell.h"
#include "engine/execution/pose_noise.h"
#include "engine/execution/reality_world.h"
#include "engine/execution/twin_loop.h"
#include "engine/planning/pose_search.h"
#include "engine/planning/stackability.h"
#include "engine/planning/tower_planner.h"

namespace cairn::explore {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// The twin builds the plan as `cairn simulate --plan` does: the plan's
// cell, its model, the robot's and the sensor's error from the spec.
void RunTwinCheck(const SweepSpec& spec, const ExploreTask& task, const planning::Plan& plan,
                  const stones::StoneLibrary& library, const fs::path& plan_path, int threads,
                  TaskOutcome& outcome) {
  execution::TwinSettings settings;
  settings.planner = plan.parameters;
  settings.count = static_cast<int>(plan.placements.size());
  settings.threads = threads;
  settings.SetRobotError(execution::ParsePoseNoise(spec.twin.noise));
  const std::vector<const stones::Stone*> stones =
      execution::CellStonesForPlan(plan, library, plan_path.string(), spec.library.string(),
                                   execution::TableSlots(settings.reality));
  execution::TruthMeasurement sensor(execution::ParsePoseNoise(spec.twin.measure_noise));
  std::vector<execution::RunRecord> runs;
  for (int run = 0; run < spec.twin.runs; ++run)
    runs.push_back(execution::RunTwin(stones, settings, sensor, run, task.seed, {}, &plan));
  const execution::TwinSummary summary = execution::Summarize(runs, settings.count);
  outcome.twin_runs = summary.runs;
  outcome.twin_complete = summary.complete;
  outcome.twin_mean_stacked = summary.mean_stacked;
}

}  // namespace

bool TaskOutcome::RanksBefore(const TaskOutcome& other) const {
  if (Standing() != other.Standing()) return Standing();
  const double rate = twin_runs > 0 ? static_cast<double>(twin_complete) / twin_runs : 0.0;
  const double other_rate =
      other.twin_runs > 0 ? static_cast<double>(other.twin_complete) / other.twin_runs : 0.0;
  if (rate != other_rate) return rate > other_rate;
  if (placed != other.placed) return placed > other.placed;
  if (load_factor != other.load_factor) return load_factor > other.load_factor;
  if (total_cost != other.total_cost) return total_cost < other.total_cost;
  return id < other.id;
}

json OutcomeToJson(const TaskOutcome& o) {
  json document{{"schema", kTaskResultSchema},
                {"id", o.id},
                {"task", o.task},
                {"failed", o.failed},
                {"error", o.error},
                {"pool", o.pool},
                {"outcome", o.outcome},
                {"requested", o.requested},
                {"placed", o.placed},
                {"complete", o.complete},
                {"stands", o.stands},
                {"bullet_stands", o.bullet_stands},
                {"mujoco_stands", o.mujoco_stands},
                {"equilibrium_holds", o.equilibrium_holds},
                {"load_factor", o.load_factor},
                {"height_m", o.height},
                {"total_cost", o.total_cost},
                {"backtracks", o.backtracks},
                {"tower_restarts", o.tower_restarts},
                {"twin", json{{"runs", o.twin_runs},
                              {"complete", o.twin_complete},
                              {"mean_stacked", o.twin_mean_stacked}}},
                {"thumbnail", o.thumbnail},
                {"thumbnail_problem", o.thumbnail_problem}};
  document["timings"] = json{{"plan_s", o.timings.plan_s},
                             {"twin_s", o.timings.twin_s},
                             {"render_s", o.timings.render_s},
                             {"total_s", o.timings.total_s}};
  return document;
}

TaskOutcome OutcomeFromJson(const json& document, const std::string& source) {
  if (!document.is_object() || document.value("schema", "") != kTaskResultSchema)
    throw InputError(source + ": not a task result (schema " + kTaskResultSchema + ")");
  TaskOutcome o;
  try {
    o.id = document.at("id").get<std::string>();
    o.task = document.at("task");
    o.failed = document.at("failed").get<bool>();
    o.error = document.at("error").get<std::string>();
    o.pool = document.at("pool").get<std::vector<std::string>>();
    o.outcome = document.at("outcome").get<std::string>();
    o.requested = WholeNumber(document.at("requested"));
    o.placed = WholeNumber(document.at("placed"));
    o.complete = document.at("complete").get<bool>();
    o.stands = document.at("stands").get<bool>();
    o.bullet_stands = document.at("bullet_stands").get<bool>();
    o.mujoco_stands = document.at("mujoco_stands").get<bool>();
    o.equilibrium_holds = document.at("equilibrium_holds").get<bool>();
    o.load_factor = document.at("load_factor").get<double>();
    o.height = document.at("height_m").get<double>();
    o.total_cost = document.at("total_cost").get<double>();
    o.backtracks = WholeNumber(document.at("backtracks"));
    o.tower_restarts = WholeNumber(document.at("tower_restarts"));
    const json& twin = document.at("twin");
    o.twin_runs = WholeNumber(twin.at("runs"));
    o.twin_complete = WholeNumber(twin.at("complete"));
    o.twin_mean_stacked = twin.at("mean_stacked").get<double>();
    o.thumbnail = document.at("thumbnail").get<std::string>();
    o.thumbnail_problem = document.at("thumbnail_problem").get<std::string>();
    const json& timings = document.at("timings");
    o.timings.plan_s = timings.at("plan_s").get<double>();
    o.timings.twin_s = timings.at("twin_s").get<double>();
    o.timings.render_s = timings.at("render_s").get<double>();
    o.timings.total_s = timings.at("total_s").get<double>();
  } catch (const json::exception& error) {
    throw InputError(source + ": malformed task result (" + error.what() + ")");
  }
  return o;
}

fs::path TaskFolder(const fs::path& out, const ExploreTask& task) {
  return out / "tasks" / task.id;
}

bool TaskDone(const fs::path& out, const ExploreTask& task) {
  const fs::path file = TaskFolder(out, task) / "result.json";
  std::error_code error;
  if (!fs::is_regular_file(file, error)) return false;
  try {
    const TaskOutcome outcome =
        OutcomeFromJson(ParseJson(ReadFile(file), file.string()), file.string());
    return outcome.task == task.ToJson();
  } catch (const InputError&) {
    return false;  // half a file from another tool, or a foreign one: run it again
  }
}

std::vector<const stones::Stone*> TaskPool(const ExploreTask& task,
                                           const stones::StoneLibrary& library) {
  std::vector<const stones::Stone*> usable;
  for (const stones::Stone& stone : library.stones())
    if (stone.status != stones::StoneStatus::kRefused) usable.push_back(&stone);
  const PoolChoice& choice = task.pool;
  if (choice.select == "all") return usable;
  std::vector<const stones::Stone*> pool;
  if (choice.select == "ids") {
    for (const std::string& id : choice.ids) pool.push_back(&library.Get(id));
    return pool;
  }
  if (choice.size > static_cast<int>(usable.size()))
    throw InputError("pool " + choice.Describe() + ": the library has " +
                     std::to_string(usable.size()) + " usable stones");
  std::vector<int> order;
  if (choice.select == "random") {
    order = execution::DrawPool(static_cast<int>(usable.size()), choice.size, task.seed);
  } else {
    const planning::PlanningContext context(usable, planning::PlannerParameters::Default());
    order = planning::MostStackable(context, choice.size);
  }
  for (int index : order) pool.push_back(usable[static_cast<size_t>(index)]);
  return pool;
}

TaskOutcome RunTask(const SweepSpec& spec, const ExploreTask& task,
                    const stones::StoneLibrary& library, const fs::path& folder, int threads,
                    planning::Plan* plan_out) {
  const auto start = std::chrono::steady_clock::now();
  TaskOutcome outcome;
  outcome.id = task.id;
  outcome.task = task.ToJson();
  outcome.requested = task.structure.stones;
  fs::create_directories(folder);
  try {
    const std::vector<const stones::Stone*> pool = TaskPool(task, library);
    for (const stones::Stone* stone : pool) outcome.pool.push_back(stone->id);

    planning::TowerRequest request;
    request.library = spec.library.string();
    request.count = task.structure.stones;
    request.seed = task.seed;
    request.threads = threads;
    request.parameters = task.Parameters();
    request.record_timing = false;
    const planning::Plan plan = planning::PlanTower(pool, request);
    const fs::path plan_path = folder / "plan.json";
    planning::WritePlan(plan, plan_path);
    outcome.timings.plan_s = SecondsSince(start);

    outcome.outcome = plan.outcome;
    outcome.placed = static_cast<int>(plan.placements.size());
    outcome.complete = plan.outcome == "complete";
    outcome.stands = planning::StandsByEveryJudge(plan);
    outcome.bullet_stands = plan.stability.evaluated && plan.stability.stands;
    outcome.mujoco_stands = plan.mujoco_stability.evaluated && plan.mujoco_stability.stands;
    outcome.equilibrium_holds = plan.equilibrium.evaluated && plan.equilibrium.feasible;
    outcome.load_factor = outcome.equilibrium_holds && std::isfinite(plan.equilibrium.load_factor)
                              ? plan.equilibrium.load_factor
                              : 0.0;
    for (const planning::Placement& placement : plan.placements)
      outcome.height = std::max(outcome.height, planning::TopOfPlacement(pool, placement));
    for (const planning::Placement& placement : plan.placements)
      outcome.total_cost += placement.cost.total;
    outcome.backtracks = plan.backtracks;
    outcome.tower_restarts = plan.tower_restarts;

    if (spec.twin.enabled && !plan.placements.empty()) {
      const auto twin_start = std::chrono::steady_clock::now();
      RunTwinCheck(spec, task, plan, library, plan_path, threads, outcome);
      outcome.timings.twin_s = SecondsSince(twin_start);
    }
    if (plan_out != nullptr) *plan_out = plan;
  } catch (const InputError& error) {
    outcome.failed = true;
    outcome.error = error.what();
  }
  outcome.timings.total_s = SecondsSince(start);
  return outcome;
}

void WriteTaskJson(const fs::path& folder, const ExploreTask& task) {
  fs::create_directories(folder);
  WriteFileAtomically(folder / "task.json", task.ToJson().dump(2) + "\n");
}

void WriteOutcome(const fs::path& folder, const TaskOutcome& outcome) {
  WriteFileAtomically(folder / "result.json", DumpJson(OutcomeToJson(outcome), 2) + "\n");
}

}  // namespace cairn::explore
