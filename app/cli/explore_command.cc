// `cairn explore SPEC -o OUT`: a sweep of independent plan tasks, on this
// machine (--jobs J worker processes) or as a Slurm job array (--slurm),
// resumable, merged into results, a CSV and a gallery (docs/explore.md).
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "app/cli/child_process.h"
#include "app/cli/commands.h"
#include "app/cli/explore_support.h"
#include "app/cli/progress.h"
#include "engine/core/atomic_file.h"
#include "engine/core/error.h"
#include "engine/core/json_text.h"
#include "engine/core/text.h"
#include "engine/explore/results.h"
#include "engine/explore/slurm.h"
#include "engine/explore/sweep.h"
#include "engine/explore/task.h"
#include "ui/render/figures.h"
#include "ui/render/image.h"

namespace cairn::cli {
namespace {

namespace fs = std::filesystem;
using explore::ExploreTask;
using explore::SweepSpec;
using nlohmann::json;

struct ExploreArgs {
  std::string spec;
  std::string out;
  std::string shard;
  int jobs = 1;
  int threads = 0;
  bool no_thumbnails = false;
  bool quiet = false;
  bool slurm = false;
  bool print_sbatch = false;
  std::string partition;
  int max_parallel = 0;
  int shards = 0;
  std::string time_limit;
  int cpus_per_task = 1;
};

// ------------------------------------------------------------ the sweep ----

// OUT/spec.json: the spec that made OUT, its library made absolute, so that
// `cairn explore merge OUT` needs nothing else and a second spec cannot mix
// its tasks into another sweep's folder.
json SweepIdentity(const SweepSpec& spec) {
  json document = spec.document;
  document["library"] = fs::absolute(spec.library).lexically_normal().string();
  return document;
}

}  // namespace

void ClaimSweepFolder(const SweepSpec& spec, const fs::path& out) {
  fs::create_directories(out / "tasks");
  const fs::path identity = out / "spec.json";
  const json mine = SweepIdentity(spec);
  if (fs::exists(identity)) {
    json theirs;
    try {
      theirs = ParseJson(ReadFile(identity), identity.string());
    } catch (const InputError&) {
      theirs = nullptr;
    }
    if (theirs != mine)
      throw InputError(out.string() + ": holds another sweep (its spec.json differs from " +
                       spec.source.string() + "); give another -o, or remove the folder");
    return;
  }
  WriteFileAtomically(identity, DumpJson(mine, 2) + "\n");
}

namespace {

SweepSpec SpecOfOutput(const fs::path& out) {
  const fs::path identity = out / "spec.json";
  if (!fs::is_regular_file(identity))
    throw InputError(out.string() +
                     ": not a sweep's folder (no spec.json; run cairn explore SPEC -o " +
                     out.string() + " first)");
  return explore::SweepSpecFromJson(ParseJson(ReadFile(identity), identity.string()), identity);
}

// ------------------------------------------------------------ thumbnails ----

// Writes each task's thumb.png; when no OpenGL backend starts, every task
// says why instead of a picture (and the reason is printed once).
class Thumbnails {
 public:
  Thumbnails(int width, int height) : pictures_(width, height) {}

  // Writes folder/thumb.png; returns its name, or "" with `problem` set.
  std::string Render(const planning::Plan& plan, const stones::StoneLibrary& library,
                     const fs::path& folder, std::string& problem) {
    try {
      render::WritePng(pictures_.Render(plan, library), (folder / "thumb.png").string());
      return "thumb.png";
    } catch (const EnvironmentError& error) {
      problem = std::string("no thumbnail: ") + error.what();
      if (!told_) std::cerr << "cairn explore: " << problem << "\n";
      told_ = true;
      return "";
    }
  }

 private:
  render::PlanThumbnailer pictures_;
  bool told_ = false;
};

// ----------------------------------------------------------- local runs ----

std::vector<const ExploreTask*> TasksToRun(const std::vector<ExploreTask>& tasks,
                                           const explore::Shard& shard, const fs::path& out) {
  std::vector<const ExploreTask*> todo;
  for (const ExploreTask& task : tasks)
    if (shard.Contains(task) && !explore::TaskDone(out, task)) todo.push_back(&task);
  return todo;
}

std::string OutcomeLine(const explore::TaskOutcome& o) {
  if (o.failed) return "task " + o.id + ": error: " + o.error;
  std::string line = "task " + o.id + ": " + std::to_string(o.placed) + "/" +
                     std::to_string(o.requested) + " placed, " +
                     (o.stands ? "stands" : "does not stand by every judge");
  if (o.twin_runs > 0)
    line += ", twin " + std::to_string(o.twin_complete) + "/" + std::to_string(o.twin_runs);
  return line + " (" + Fixed(o.timings.total_s, 1) + " s)";
}

// Runs the tasks of `shard` that are not done yet, in this process.
void RunShard(const SweepSpec& spec, const stones::StoneLibrary& library,
              const std::vector<ExploreTask>& tasks, const explore::Shard& shard,
              const fs::path& out, const ExploreArgs& args) {
  const std::vector<const ExploreTask*> todo = TasksToRun(tasks, shard, out);
  if (todo.empty()) return;
  Thumbnails thumbnails(spec.thumbnail_width, spec.thumbnail_height);
  ProgressBar progress("exploring", !args.quiet && isatty(2) != 0);
  int done = 0;
  for (const ExploreTask* task : todo) {
    const fs::path folder = explore::TaskFolder(out, *task);
    explore::WriteTaskJson(folder, *task);
    planning::Plan plan;
    explore::TaskOutcome outcome =
        explore::RunTask(spec, *task, library, folder, args.threads, &plan);
    if (!outcome.failed && !args.no_thumbnails && !plan.placements.empty()) {
      const auto start = std::chrono::steady_clock::now();
      outcome.thumbnail = thumbnails.Render(plan, library, folder, outcome.thumbnail_problem);
      outcome.timings.render_s =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      outcome.timings.total_s += outcome.timings.render_s;
    }
    explore::WriteOutcome(folder, outcome);  // last: the task is done
    progress.Update(++done, static_cast<int>(todo.size()), "task " + task->id);
    if (!args.quiet && isatty(2) == 0) std::cout << OutcomeLine(outcome) << "\n" << std::flush;
  }
}

// How many tasks have a result file: the progress of workers, cheap enough
// to count twice a second (TaskDone reads each file; this only looks).
int ResultFiles(const std::vector<ExploreTask>& tasks, const fs::path& out) {
  int count = 0;
  std::error_code error;
  for (const ExploreTask& task : tasks)
    count += fs::exists(explore::TaskFolder(out, task) / "result.json", error);
  return count;
}

// --jobs J: J worker processes, each one shard of J, this process drawing
// the progress of them all from the task folders.
void RunWorkers(const SweepSpec& spec, const std::vector<ExploreTask>& tasks, const fs::path& out,
                const ExploreArgs& args) {
  const int todo = static_cast<int>(TasksToRun(tasks, explore::Shard{}, out).size());
  if (todo == 0) return;
  const int done_before = ResultFiles(tasks, out);
  const int cores = std::max(1u, std::thread::hardware_concurrency());
  const int threads = args.threads > 0 ? args.threads : std::max(1, cores / args.jobs);
  fs::create_directories(out / "logs");
  std::vector<Child> workers;
  for (int w = 0; w < args.jobs; ++w) {
    workers.push_back(Spawn(SelfExecutable(),
                            {"explore", spec.source.string(), "-o", out.string(), "--shard",
                             std::to_string(w) + "/" + std::to_string(args.jobs), "--threads",
                             std::to_string(threads), "--quiet"},
                            out / "logs" / ("worker-" + std::to_string(w) + ".log")));
  }
  ProgressBar progress("exploring (" + std::to_string(args.jobs) + " workers)",
                       !args.quiet && isatty(2) != 0);
  std::vector<std::string> failures;
  size_t running = workers.size();
  while (running > 0) {
    for (Child& worker : workers) {
      if (worker.pid < 0) continue;
      int status = 0;
      if (waitpid(worker.pid, &status, WNOHANG) == worker.pid) {
        if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) failures.push_back(worker.log.string());
        worker.pid = -1;
        --running;
      }
    }
    progress.Update(std::min(todo, ResultFiles(tasks, out) - done_before), todo);
    if (running > 0) std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
  progress.Finish();
  if (!failures.empty()) {
    std::string list;
    for (const std::string& log : failures) list += (list.empty() ? "" : ", ") + log;
    throw EnvironmentError(std::to_string(failures.size()) + " of " + std::to_string(args.jobs) +
                           " workers failed; their logs: " + list);
  }
}

// ----------------------------------------------------------------- merge ----

// The shard and log of a task that did not finish under Slurm.
std::string SlurmLogOf(const fs::path& out, const std::string& id) {
  const fs::path submitted = out / "slurm" / "submitted.json";
  if (!fs::is_regular_file(submitted)) return "";
  try {
    const json document = ParseJson(ReadFile(submitted), submitted.string());
    const int shards = WholeNumber(document.at("shards"));
    const int index = std::stoi(id);
    return (out / "slurm" / ("shard-" + std::to_string(index % shards) + ".out")).string();
  } catch (const std::exception&) {
    return "";
  }
}

// "4/4 placed, stands, twin 3/3, 21.4 cm": a tile's second line.
std::string SheetCaption(const explore::TaskOutcome& o) {
  std::string caption = std::to_string(o.placed) + "/" + std::to_string(o.requested) + " placed, " +
                        (o.stands ? "stands" : "falls");
  if (o.twin_runs > 0)
    caption += ", twin " + std::to_string(o.twin_complete) + "/" + std::to_string(o.twin_runs);
  return caption + ", " + Fixed(o.height * 100.0, 1) + " cm";
}

}  // namespace

explore::SweepResults MergeSweep(const fs::path& out, bool print) {
  const auto start = std::chrono::steady_clock::now();
  const SweepSpec spec = SpecOfOutput(out);
  const std::vector<ExploreTask> tasks = explore::ExpandTasks(spec);
  const explore::SweepResults results = explore::CollectResults(tasks, out);
  WriteFileAtomically(out / "results.json",
                      DumpJson(explore::ResultsToJson(spec, results), 2) + "\n");
  WriteFileAtomically(out / "results.csv", explore::ResultsCsv(results));

  // The contact sheet: the best tasks, at most kSheetTiles of them.
  constexpr size_t kSheetTiles = 120;
  std::vector<render::SheetTile> tiles;
  for (size_t i = 0; i < results.ranked.size() && i < kSheetTiles; ++i) {
    const explore::TaskOutcome& o = results.ranked[i];
    render::SheetTile tile;
    if (!o.thumbnail.empty()) {
      try {
        tile.picture = render::ReadPng((out / "tasks" / o.id / o.thumbnail).string());
      } catch (const InputError&) {
        // shown as "no picture"
      }
    }
    tile.title = "#" + std::to_string(i + 1) + "  " + o.id + "  " +
                 o.task["preset"].get<std::string>() + ", seed " +
                 std::to_string(o.task["seed"].get<unsigned long long>());
    tile.caption = o.failed ? "error: " + o.error : SheetCaption(o);
    tile.good = o.Standing();
    tiles.push_back(std::move(tile));
  }
  // The sweep is named by its folder ("Sweep explore-default").
  const std::string name = fs::absolute(out).lexically_normal().filename().string();
  const std::string title = "Sweep " + (name.empty() ? out.string() : name);
  std::string sheet;
  if (!tiles.empty()) {
    try {
      const std::string caption =
          title + ": " + std::to_string(results.ranked.size()) + " of " +
          std::to_string(results.total) + " tasks" +
          (results.ranked.size() > kSheetTiles ? ", the best " + std::to_string(kSheetTiles) : "");
      render::WritePng(render::DrawTileSheet(tiles, caption), (out / "gallery.png").string());
      sheet = "gallery.png";
    } catch (const EnvironmentError& error) {
      std::cerr << "cairn explore merge: no contact sheet: " << error.what() << "\n";
    }
  }
  WriteFileAtomically(out / "index.html", explore::GalleryHtml(spec, results, sheet, title));
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  if (print) {
    std::cout << "merged " << results.ranked.size() << " of " << results.total << " tasks ("
              << results.StandingCount() << " complete and standing by every judge) in "
              << Fixed(seconds, 2) << " s: " << (out / "results.json").string() << ", results.csv, "
              << (sheet.empty() ? "" : "gallery.png, ") << "index.html\n";
    if (!results.ranked.empty())
      std::cout << "best: " << OutcomeLine(results.ranked.front()) << "\n";
    for (const std::string& problem : results.unreadable)
      std::cerr << "cairn explore merge: " << problem << "\n";
    if (!results.missing.empty()) {
      std::cout << results.missing.size() << " tasks not done:";
      for (const std::string& id : results.missing) {
        const std::string log = SlurmLogOf(out, id);
        std::cout << " " << id << (log.empty() ? "" : " (log " + log + ")");
      }
      std::cout << "\nrun cairn explore again to do them (--slurm resubmits only their shards)\n";
    }
  }
  return results;
}

namespace {

// ----------------------------------------------------------------- Slurm ----

std::string RunForOutput(const std::string& command, int& status) {
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) throw EnvironmentError("cannot run: " + command);
  std::string output;
  char buffer[512];
  while (size_t n = fread(buffer, 1, sizeof buffer, pipe)) output.append(buffer, n);
  status = pclose(pipe);
  while (!output.empty() && (output.back() == '\n' || output.back() == '\r')) output.pop_back();
  return output;
}

void Slurm(const SweepSpec& spec, const std::vector<ExploreTask>& tasks, const fs::path& out,
           const ExploreArgs& args) {
  if (out.string().find_first_of(" \t\n%") != std::string::npos)
    throw InputError("-o " + out.string() + ": Slurm's log paths cannot hold spaces or '%'");
  explore::SlurmOptions options;
  options.cairn = SelfExecutable().string();
  options.spec = fs::absolute(spec.source).lexically_normal().string();
  options.out = fs::absolute(out).lexically_normal().string();
  options.shards = args.shards > 0 ? std::min<int>(args.shards, static_cast<int>(tasks.size()))
                                   : std::min<int>(static_cast<int>(tasks.size()), 1000);
  options.max_parallel = args.max_parallel;
  options.cpus_per_task = args.cpus_per_task;
  options.partition = args.partition;
  options.time_limit = args.time_limit;
  // A resubmission runs only the shards that still have tasks to do.
  std::set<int> open_shards;
  for (const ExploreTask& task : tasks)
    if (!explore::TaskDone(out, task)) open_shards.insert(task.index % options.shards);
  if (open_shards.empty() && !args.print_sbatch) {
    std::cout << "every task is done; merging\n";
    MergeSweep(out, true);
    return;
  }
  if (static_cast<int>(open_shards.size()) < options.shards)
    options.only.assign(open_shards.begin(), open_shards.end());
  fs::create_directories(out / "slurm");
  const fs::path array_script = out / "slurm" / "array.sbatch";
  const fs::path merge_script = out / "slurm" / "merge.sbatch";
  WriteFileAtomically(array_script, explore::ArrayScript(options));
  WriteFileAtomically(merge_script, explore::MergeScript(options));
  if (args.print_sbatch) {
    std::cout << "# " << array_script.string() << "\n"
              << explore::ArrayScript(options) << "\n# " << merge_script.string() << "\n"
              << explore::MergeScript(options) << "\n# submit with:\n"
              << "#   id=$(sbatch --parsable " << array_script.string() << ")\n"
              << "#   sbatch --dependency=afterok:${id%%;*} " << merge_script.string() << "\n";
    return;
  }
  int status = 0;
  RunForOutput("command -v sbatch", status);
  if (status != 0)
    throw EnvironmentError(
        "--slurm: sbatch is not on PATH (run this on the cluster's login node, or write the "
        "scripts with --print-sbatch)");
  std::string array_job = RunForOutput(
      "sbatch --parsable " + explore::ShellQuote(array_script.string()) + " 2>&1", status);
  if (status != 0) throw EnvironmentError("sbatch refused the array job: " + array_job);
  array_job = array_job.substr(0, array_job.find(';'));  // "ID;cluster" on federated clusters
  std::string merge_job = RunForOutput("sbatch --parsable --dependency=afterok:" + array_job + " " +
                                           explore::ShellQuote(merge_script.string()) + " 2>&1",
                                       status);
  if (status != 0) throw EnvironmentError("sbatch refused the merge job: " + merge_job);
  merge_job = merge_job.substr(0, merge_job.find(';'));
  WriteFileAtomically(out / "slurm" / "submitted.json",
                      DumpJson(json{{"array_job", array_job},
                                    {"merge_job", merge_job},
                                    {"shards", options.shards},
                                    {"array", explore::ArrayRange(options)}},
                               2) +
                          "\n");
  std::cout << "submitted array job " << array_job << " (" << explore::ArrayRange(options) << ": "
            << (options.only.empty() ? options.shards : static_cast<int>(options.only.size()))
            << " shards of " << tasks.size() << " tasks) and merge job " << merge_job
            << " after it; results in " << (out / "results.json").string() << "\n";
}

// ------------------------------------------------------------- commands ----

void RunExplore(const ExploreArgs& args) {
  if (args.spec.empty()) throw InputError("give a sweep spec: cairn explore SPEC.json -o OUT");
  if (args.out.empty()) throw InputError("-o OUT is required");
  if (args.jobs < 1 || args.jobs > 256)
    throw InputError("--jobs " + std::to_string(args.jobs) + ": must be in 1..256");
  if (args.threads < 0)
    throw InputError("--threads " + std::to_string(args.threads) + ": must be >= 0");
  if (!args.shard.empty() && args.jobs > 1)
    throw InputError("--shard with --jobs: a shard runs in one process; give one or the other");
  if ((args.slurm || args.print_sbatch) && (!args.shard.empty() || args.jobs > 1))
    throw InputError("--slurm: Slurm runs the shards; drop --shard and --jobs");
  const explore::Shard shard =
      args.shard.empty() ? explore::Shard{} : explore::ParseShard(args.shard);
  const SweepSpec spec = explore::ReadSweepSpec(args.spec);
  const stones::StoneLibrary library =
      explore::OpenSweepLibrary(spec);  // a bad one: refused before any task
  const std::vector<ExploreTask> tasks = explore::ExpandTasks(spec);
  const fs::path out = args.out;
  ClaimSweepFolder(spec, out);
  if (args.slurm || args.print_sbatch) {
    Slurm(spec, tasks, out, args);
    return;
  }
  if (!args.quiet)
    std::cout << spec.source.string() << ": " << tasks.size() << " tasks"
              << (args.shard.empty() ? "" : ", shard " + args.shard) << "\n";
  if (args.jobs > 1) {
    RunWorkers(spec, tasks, out, args);
  } else {
    RunShard(spec, library, tasks, shard, out, args);
  }
  if (args.shard.empty()) {
    const explore::SweepResults results = MergeSweep(out, !args.quiet);
    if (!results.missing.empty()) throw CommandExit{2, ""};
  }
}

const CommandRegistration kRegistration(75, [](CLI::App& root) {
  auto args = std::make_shared<ExploreArgs>();
  CLI::App* cmd = root.add_subcommand(
      "explore",
      "Sweep plans over stones, presets, parameters and seeds; resumable, sharded, Slurm");
  cmd->add_option("spec", args->spec, "Sweep specification (cairn.explore/1 JSON)");
  cmd->add_option("-o,--output", args->out, "Output folder (OUT/tasks/<id>/, results, gallery)");
  cmd->add_option("--shard", args->shard, "Run only shard I of N (I/N, 0 <= I < N), no merge");
  cmd->add_option("--jobs", args->jobs, "Tasks in parallel: worker processes on this machine");
  cmd->add_option("--threads", args->threads, "Planner threads per task (0: cores / jobs)");
  cmd->add_flag("--no-thumbnails", args->no_thumbnails, "Do not render a picture of each plan");
  cmd->add_flag("--quiet", args->quiet, "No progress and no per-task lines");
  cmd->add_flag("--slurm", args->slurm, "Submit a job array and a dependent merge job (sbatch)");
  cmd->add_flag("--print-sbatch", args->print_sbatch,
                "Write and print the batch scripts, submit nothing");
  cmd->add_option("--partition", args->partition, "Slurm partition");
  cmd->add_option("--max-parallel", args->max_parallel, "Array tasks running at once (%K)");
  cmd->add_option("--shards", args->shards, "Array tasks (default: one per task, at most 1000)");
  cmd->add_option("--time", args->time_limit, "Slurm time limit per array task (e.g. 01:00:00)");
  cmd->add_option("--cpus-per-task", args->cpus_per_task, "Cores of each array task");
  auto merge_out = std::make_shared<std::string>();
  CLI::App* merge = cmd->add_subcommand(
      "merge", "Collect OUT/tasks into results.json, results.csv, gallery.png and index.html");
  merge->add_option("out", *merge_out, "The sweep's output folder")->required();
  merge->callback([merge_out] {
    const explore::SweepResults results = MergeSweep(*merge_out, true);
    if (!results.missing.empty()) throw CommandExit{2, ""};
  });
  cmd->callback([cmd, merge, args] {
    if (merge->parsed()) return;
    RunExplore(*args);
  });
});

}  // namespace
}  // namespace cairn::cli
