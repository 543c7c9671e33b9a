#pragma once

// Design exploration (`cairn explore`, docs/explore.md): a sweep
// specification expanded into a deterministic list of independent tasks,
// each one plan (and, on request, the twin's verdict on it) written into its
// own folder. Tasks share nothing but the library they read, so any subset
// of them can run anywhere, in any order, any number of times: on one
// machine, in local worker processes, or as the tasks of a Slurm job array;
// a task that died is simply run again. This header is the sweep's shape;
// explore/task_results.h collects what the tasks wrote.

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "engine/planning/parameters.h"
#include "engine/stones/stone_library.h"

namespace cairn::explore {

inline constexpr const char* kSweepSchema = "cairn.explore/1";

/// What a task builds. Cairn plans single-file towers only so far: other
/// kinds are refused when the spec is read, never approximated by a tower.
struct StructureChoice {
  std::string kind = "tower";
  int stones = 4;  ///< stones to stack
};

/// Which stones a task may choose from.
struct PoolChoice {
  /// "all" (every usable stone), "random" (`size` stones drawn with the
  /// task's seed, so each seed sees another pool), "stackable" (the `size`
  /// most stackable ones, planning::MostStackable), or "ids".
  std::string select = "all";
  int size = 0;  ///< for random and stackable
  std::vector<std::string> ids;
  /// "all", "random 6", "stackable 6" or "ids a,b,c": a column of the results.
  std::string Describe() const;
};

/// Whether each plan is also built in the digital twin (RunTwin following
/// the plan, kinematic carry, measured by the pose sensor with noise).
struct TwinCheck {
  bool enabled = false;
  int runs = 1;                                      ///< twin runs per plan, seeds run 0..runs-1
  std::string noise = "pos=2mm,rot=1deg";            ///< the robot's placement error
  std::string measure_noise = "pos=1mm,rot=0.5deg";  ///< the sensor's error
};

/// A sweep specification (schema cairn.explore/1), every axis a list; the
/// tasks are their cartesian product.
struct SweepSpec {
  std::filesystem::path source;   ///< the spec file, as given
  std::filesystem::path library;  ///< resolved: absolute, or relative to the spec's folder
  std::string unit = "cm";        ///< of a bare folder of meshes
  std::vector<StructureChoice> structures;
  std::vector<PoolChoice> pools;
  std::vector<std::string> presets;
  /// Planner parameters swept, in the spec's order: each key with its
  /// values as `PlannerParameters::Set` reads them.
  std::vector<std::pair<std::string, std::vector<std::string>>> parameters;
  std::vector<unsigned long long> seeds;
  int variants = 1;
  TwinCheck twin;
  int thumbnail_width = 320, thumbnail_height = 240;
  nlohmann::json document;  ///< the spec as read (results.json carries it)
};

/// Reads and checks a spec: every key known, every axis non-empty, every
/// planner parameter known and valid with each preset. Relative paths are
/// read from the spec file's folder. The library is not opened here
/// (OpenSweepLibrary; a merge needs only the task folders).
/// @throws InputError, one line starting with the spec's path, naming the
///   key and the problem ("sweep.json: parameters.restartz: unknown planner
///   parameter"), before any task runs.
SweepSpec ReadSweepSpec(const std::filesystem::path& path);

/// ReadSweepSpec of a document already parsed; `source` names it in errors
/// and anchors its relative paths.
SweepSpec SweepSpecFromJson(const nlohmann::json& document, const std::filesystem::path& source);

/// Opens the spec's library, once for a process's tasks, and checks it
/// against the spec: present, with enough usable stones for every pool and
/// structure, every named stone known and usable (a sweep that would fail in
/// every task fails here, once).
/// @throws InputError "<spec>: library: …" or "<spec>: pools[i]…: …".
stones::StoneLibrary OpenSweepLibrary(const SweepSpec& spec);

/// One task: one point of the sweep's product.
struct ExploreTask {
  int index = 0;
  std::string id;  ///< the index, 4 digits or more ("0007"): its folder's name
  StructureChoice structure;
  PoolChoice pool;
  std::string preset;
  std::vector<std::pair<std::string, std::string>> sets;  ///< swept parameters
  unsigned long long seed = 1;

  /// Everything that determines the task's result (its task.json): a task
  /// folder whose task.json differs was made by another spec and is redone.
  nlohmann::json ToJson() const;
  /// The planner's parameters: the preset with the swept values set.
  planning::PlannerParameters Parameters() const;
};

/// The tasks of `spec`, in a fixed order: structures, pools, presets, each
/// parameter in the spec's order, seeds (the last varies fastest).
std::vector<ExploreTask> ExpandTasks(const SweepSpec& spec);

/// A part of the task list: tasks whose index ≡ `index` (mod `count`), so
/// shards of a sweep get tasks from every corner of it.
struct Shard {
  int index = 0;  ///< 0 .. count-1, as Slurm numbers array tasks
  int count = 1;
  bool Contains(const ExploreTask& task) const { return task.index % count == index; }
};

/// "I/N" → {I, N}. @throws InputError "--shard 'TEXT': expected I/N with
///   0 <= I < N" otherwise.
Shard ParseShard(const std::string& text);

}  // namespace cairn::explore
