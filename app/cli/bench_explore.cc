// `cairn bench explore`: the scaling figure of design exploration — tasks
// per minute of a real sweep with 1 and 2 local workers, the time a task
// takes on one core (what a Slurm array task with one CPU gets), the merge
// of 10 000 synthetic task folders, and from these the expected wall time
// of a 1 000-task sweep on N cluster cores (docs/explore.md).
#include <sys/wait.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "app/cli/child_process.h"
#include "app/cli/commands.h"
#include "app/cli/explore_support.h"
#include "app/cli/plan_support.h"
#include "engine/core/atomic_file.h"
#include "engine/core/error.h"
#include "engine/core/json_text.h"
#include "engine/core/text.h"
#include "engine/explore/task.h"

namespace cairn::cli {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using nlohmann::json;

struct BenchExploreArgs {
  std::string library;
  int tasks = 8;
  int repeats = 3;
  int synthetic = 10000;
  int stones = 4;
  int pool = 6;
};

double Seconds(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

json SweepOf(const std::string& library, int stones, int pool, int seeds) {
  return json{{"schema", explore::kSweepSchema},
              {"library", fs::absolute(library).lexically_normal().string()},
              {"structures", json::array({json{{"kind", "tower"}, {"stones", stones}}})},
              {"pools", json::array({json{{"select", "random"}, {"size", pool}}})},
              {"presets", json::array({"default"})},
              {"seeds", json{{"from", 1}, {"count", seeds}}}};
}

// One whole `cairn explore` in a child process, as a user runs it; its wall time.
double TimeSweep(const fs::path& spec, const fs::path& out, int jobs) {
  fs::remove_all(out);
  const auto start = Clock::now();
  const Child child = Spawn(
      SelfExecutable(),
      {"explore", spec.string(), "-o", out.string(), "--jobs", std::to_string(jobs), "--quiet"},
      out.string() + ".log");
  int status = 0;
  waitpid(child.pid, &status, 0);
  const double wall = Seconds(start);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw EnvironmentError("bench explore: the sweep with --jobs " + std::to_string(jobs) +
                           " failed; its log: " + child.log.string());
  return wall;
}

// `count` task folders with plausible results, as a finished sweep leaves them.
void WriteSyntheticSweep(const explore::SweepSpec& spec, const fs::path& out) {
  ClaimSweepFolder(spec, out);
  for (const explore::ExploreTask& task : explore::ExpandTasks(spec)) {
    explore::TaskOutcome o;
    o.id = task.id;
    o.task = task.ToJson();
    o.requested = task.structure.stones;
    const int k = task.index;
    o.placed = k % 7 == 0 ? o.requested - 1 : o.requested;
    o.complete = o.placed == o.requested;
    o.outcome = o.complete ? "complete" : "no feasible pose at step " + std::to_string(o.requested);
    o.stands = o.bullet_stands = o.mujoco_stands = o.equilibrium_holds = k % 5 != 0;
    o.load_factor = 0.05 + 0.01 * (k % 23);
    o.height = 0.15 + 0.001 * (k % 97);
    o.total_cost = 0.3 + 0.002 * (k % 131);
    o.pool = {"a", "b", "c", "d", "e", "f"};
    o.timings.plan_s = o.timings.total_s = 3.0;
    const fs::path folder = explore::TaskFolder(out, task);
    explore::WriteTaskJson(folder, task);
    explore::WriteOutcome(folder, o);
  }
}

void RunBenchExplore(const BenchExploreArgs& args) {
  if (args.tasks < 2 || args.repeats < 1 || args.synthetic < 1)
    throw InputError("bench explore: --tasks >= 2, --repeats >= 1 and --synthetic >= 1");
  const std::string library = args.library.empty() ? BenchLibrary() : args.library;
  const fs::path folder =
      fs::temp_directory_path() / ("cairn-bench-explore-" + std::to_string(::getpid()));
  fs::remove_all(folder);
  fs::create_directories(folder);
  const fs::path spec = folder / "sweep.json";
  WriteFileAtomically(spec, SweepOf(library, args.stones, args.pool, args.tasks).dump(2));
  std::cout << "cairn bench explore: towers of " << args.stones << " from random pools of "
            << args.pool << " stones of " << library << ", preset default, " << args.tasks
            << " tasks a sweep, median of " << args.repeats << " sweeps each\n";

  // ---- real sweeps, 1 and 2 workers ----
  std::cout << "workers  wall s   tasks/min\n";
  double per_task_one_core = 0.0;
  for (int jobs : {1, 2}) {
    std::vector<double> walls;
    for (int r = 0; r < args.repeats; ++r)
      walls.push_back(TimeSweep(spec, folder / ("jobs-" + std::to_string(jobs)), jobs));
    const double wall = Median(walls);
    char line[80];
    std::snprintf(line, sizeof line, "%7d  %7.1f  %9.1f\n", jobs, wall, args.tasks * 60.0 / wall);
    std::cout << line << std::flush;
    if (jobs == 2) {  // each worker plans with one thread: a task's time on one core
      std::vector<double> task_times;
      const json results = ParseJson(ReadFile(folder / "jobs-2" / "results.json"), "results.json");
      for (const json& entry : results["results"])
        task_times.push_back(entry["timings"]["total_s"].get<double>());
      per_task_one_core = Median(task_times);
    }
  }
  std::cout << "one task on one core: median " << Fixed(per_task_one_core, 2) << " s\n";

  // ---- the merge of many task folders ----
  const fs::path synthetic = folder / "synthetic";
  const explore::SweepSpec synthetic_spec = explore::SweepSpecFromJson(
      SweepOf(library, args.stones, args.pool, args.synthetic), folder / "synthetic.json");
  const auto writing = Clock::now();
  WriteSyntheticSweep(synthetic_spec, synthetic);
  const double write_s = Seconds(writing);
  std::vector<double> merges;
  for (int r = 0; r < args.repeats; ++r) {
    const auto start = Clock::now();
    const explore::SweepResults results = MergeSweep(synthetic, false);
    merges.push_back(Seconds(start));
    if (static_cast<int>(results.ranked.size()) != args.synthetic)
      throw EnvironmentError("bench explore: the merge found " +
                             std::to_string(results.ranked.size()) + " of " +
                             std::to_string(args.synthetic) + " synthetic tasks");
  }
  std::cout << "merge of " << args.synthetic << " synthetic task folders: median "
            << Fixed(Median(merges), 2) << " s (writing them took " << Fixed(write_s, 1) << " s)\n";

  // ---- a 1 000-task sweep on a cluster, from the measured task ----
  std::cout << "expected wall time of a 1000-task sweep at " << Fixed(per_task_one_core, 2)
            << " s a task, one core each (scheduling and start-up not counted):\n";
  for (int cores : {2, 16, 64, 256, 1000}) {
    const double wall = std::ceil(1000.0 / cores) * per_task_one_core;
    std::cout << "  " << cores << " cores: " << Fixed(wall / 60.0, 1) << " min\n";
  }
  fs::remove_all(folder);
}

const CommandRegistration kRegistration(92, [](CLI::App& root) {
  auto args = std::make_shared<BenchExploreArgs>();
  CLI::App* bench = BenchGroup(root).add_subcommand(
      "explore", "Sweep throughput with 1 and 2 workers, merge time, cluster wall-time estimate");
  bench->add_option("--library", args->library, "Stones (default: the bench library)");
  bench->add_option("--tasks", args->tasks, "Tasks in each measured sweep");
  bench->add_option("--repeats", args->repeats, "Sweeps (and merges) per figure; medians");
  bench->add_option("--synthetic", args->synthetic, "Synthetic task folders to merge");
  bench->add_option("--stones", args->stones, "Stones per tower");
  bench->add_option("--pool", args->pool, "Random pool size per task");
  bench->callback([args] { RunBenchExplore(*args); });
});

}  // namespace
}  // namespace cairn::cli
