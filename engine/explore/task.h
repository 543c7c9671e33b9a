#pragma once

// One task of a sweep (explore/sweep.h): choose its pool, plan its tower,
// judge it, optionally build it in the twin, and record what came out in
// OUT/tasks/<id>/. result.json is written last and atomically: it is the
// mark of a finished task, so a task killed at any moment left no result
// and is run again on resume.

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "engine/explore/sweep.h"
#include "engine/planning/plan.h"
#include "engine/stones/stone_library.h"

namespace cairn::explore {

inline constexpr const char* kTaskResultSchema = "cairn.explore-task/1";

/// What one task found: the plan's quality measures, its verdicts and the
/// twin's, and where the time went. Everything but `timings` depends only
/// on the task (its inputs and seed), so a sweep merged from any mix of
/// shards, reruns and machines gives the same results.
struct TaskOutcome {
  std::string id;
  nlohmann::json task;  ///< ExploreTask::ToJson of the task that ran
  bool failed = false;  ///< the task could not plan at all (`error` says why)
  std::string error;
  std::vector<std::string> pool;  ///< the stones it could choose from
  std::string outcome;            ///< the plan's: "complete" or why it stopped
  int requested = 0, placed = 0;
  bool complete = false;
  /// Every judge the plan was given says it stands (planning::StandsByEveryJudge).
  bool stands = false;
  bool bullet_stands = false, mujoco_stands = false, equilibrium_holds = false;
  /// The rigid-block equilibrium's least lateral load factor (tilt margin,
  /// fraction of g); 0 when not feasible.
  double load_factor = 0.0;
  double height = 0.0;      ///< m, top of the tower
  double total_cost = 0.0;  ///< sum of the placements' costs (Eq. 3)
  int backtracks = 0, tower_restarts = 0;
  /// The twin (TwinCheck): runs, how many built the whole plan, mean stacked.
  int twin_runs = 0, twin_complete = 0;
  double twin_mean_stacked = 0.0;
  std::string thumbnail;          ///< file name in the task folder, empty: none
  std::string thumbnail_problem;  ///< why there is none, when rendering failed
  struct Timings {
    double plan_s = 0.0, twin_s = 0.0, render_s = 0.0, total_s = 0.0;
  } timings;

  /// A complete plan standing by every judge: what a designer can take.
  bool Standing() const { return !failed && complete && stands; }

  /// The ranking key: complete plans standing by every judge first, then
  /// the twin's success rate, more stones placed, the larger tilt margin
  /// (load_factor: a physical measure, comparable across presets, where
  /// the costs of two presets are not), the lower total cost, the id.
  bool RanksBefore(const TaskOutcome& other) const;
};

nlohmann::json OutcomeToJson(const TaskOutcome& outcome);
/// @throws InputError starting with `source` on a malformed document.
TaskOutcome OutcomeFromJson(const nlohmann::json& json, const std::string& source);

/// OUT/tasks/<id>.
std::filesystem::path TaskFolder(const std::filesystem::path& out, const ExploreTask& task);

/// Whether `task` finished in `out`: its result.json reads and was made by
/// this very task (a folder left by another spec does not count).
bool TaskDone(const std::filesystem::path& out, const ExploreTask& task);

/// The pool `task` chooses from, in `library`.
/// @throws InputError when the library cannot give it (too few stones).
std::vector<const stones::Stone*> TaskPool(const ExploreTask& task,
                                           const stones::StoneLibrary& library);

/// Plans `task` (PlanTower with its parameters and seed, timing off so the
/// plan is a function of the task), writes `folder`/plan.json, and, when
/// `spec.twin` asks, builds the plan in the twin. `threads`: the planner's
/// (0: all cores). The outcome has no thumbnail yet; a task the planner
/// refuses (InputError) is an outcome with `failed` set, not an exception,
/// so that a sweep goes on. `plan`, when given, receives the plan.
TaskOutcome RunTask(const SweepSpec& spec, const ExploreTask& task,
                    const stones::StoneLibrary& library, const std::filesystem::path& folder,
                    int threads, planning::Plan* plan = nullptr);

/// Writes `folder`/task.json (first) or result.json (last, the done mark).
void WriteTaskJson(const std::filesystem::path& folder, const ExploreTask& task);
void WriteOutcome(const std::filesystem::path& folder, const TaskOutcome& outcome);

}  // namespace cairn::explore
