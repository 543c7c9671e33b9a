// `cairn bench plan`: how long one placement step of the pose search takes.
#include <tbb/task_arena.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

#include "app/cli/commands.h"
#include "app/cli/plan_support.h"
#include "engine/core/error.h"
#include "engine/core/text.h"
#include "engine/planning/pose_search.h"

namespace cairn::cli {
namespace {

constexpr double kPaperSeconds = 66.2;  // Furrer et al. 2017, Table II, pose search per step

struct BenchArgs {
  std::string library;
  std::string unit = "cm";
  int repeats = 5;
  int threads = 0;
  std::vector<int> sizes{2, 4, 8, 16};
};

void RunBench(const BenchArgs& args) {
  const std::string dir = args.library.empty() ? BenchLibrary() : args.library;
  const int largest = *std::max_element(args.sizes.begin(), args.sizes.end());
  const int needed = std::max(4, largest) + 1;  // one base stone + candidates
  const std::vector<std::string> ids = FirstStoneIds(dir, needed);
  if (static_cast<int>(ids.size()) < 5) {
    throw InputError("library '" + dir + "': bench plan needs at least 5 stones");
  }
  std::string csv;
  for (const auto& id : ids) csv += (csv.empty() ? "" : ",") + id;
  const LoadedPool loaded = LoadPool(dir, csv, args.unit);
  const planning::PlannerParameters parameters = planning::PlannerParameters::Default();
  const planning::PlanningContext context(loaded.pool, parameters);
  const int all_threads = args.threads > 0 ? args.threads : tbb::this_task_arena::max_concurrency();

  // The stack: the first stone placed on the ground and settled.
  planning::StepSearchOptions on_ground;
  on_ground.threads = all_threads;
  const auto base = planning::SearchNextPlacement(context, {}, {0}, on_ground);
  if (!base.found) throw InputError("stone '" + ids[0] + "': found no pose on the ground");
  const planning::StackState stack =
      planning::SettleStack(context, {}, 0, base.best.mesh_pose, base.best.support);

  size_t faces = 0;
  for (const auto* s : loaded.pool) faces += s->simulation_mesh.faces.size();
  std::cout << "cairn bench plan: one placement step on a settled base stone\n"
            << "  library " << dir << " (" << loaded.pool.size() << " stones, mean "
            << faces / loaded.pool.size() << "-face simulation meshes), preset "
            << parameters.preset << ", " << parameters.restarts << " restarts per stone (at least "
            << parameters.min_candidates << " candidates a step), " << parameters.robust_trials
            << " robustness trials per compared candidate\n"
            << "  median of " << args.repeats << " seeds; " << all_threads
            << " threads available; the paper's pose search: " << Fixed(kPaperSeconds, 1)
            << " s per step\n\n";

  auto measure = [&](int candidates, int threads) {
    std::vector<int> available;
    for (int i = 1; i <= candidates && i < static_cast<int>(loaded.pool.size()); ++i) {
      available.push_back(i);
    }
    std::vector<double> times;
    long long steps = 0;
    int searched = 0;
    for (int r = 0; r < args.repeats; ++r) {
      const auto started = std::chrono::steady_clock::now();
      planning::StepSearchOptions second;
      second.step = 1;
      second.seed = static_cast<unsigned long long>(r + 1);
      second.threads = threads;
      const auto result = planning::SearchNextPlacement(context, stack, available, second);
      times.push_back(
          std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count());
      steps += result.simulation_steps;
      searched = result.summary.tried;  // min_candidates may raise it above stones × restarts
    }
    return std::make_tuple(Median(times), steps / args.repeats, searched);
  };

  std::printf("%-12s %-10s %-14s %-14s %-9s %-12s %s\n", "candidates", "searches", "1 thread s",
              (std::to_string(all_threads) + " threads s").c_str(), "speedup", "steps/step",
              "vs paper 66.2 s");
  std::vector<int> sizes = args.sizes;
  if (std::find(sizes.begin(), sizes.end(), 4) == sizes.end()) sizes.insert(sizes.begin(), 4);
  double headline = 0.0;
  for (int candidates : sizes) {
    if (candidates + 1 > static_cast<int>(loaded.pool.size())) continue;
    const auto [one, steps, searched] = measure(candidates, 1);
    const double many = std::get<0>(measure(candidates, all_threads));
    if (candidates == 4) headline = many;
    std::printf("%-12d %-10d %-14s %-14s %-9s %-12lld %sx faster\n", candidates, searched,
                Fixed(one, 3).c_str(), Fixed(many, 3).c_str(), Fixed(one / many, 2).c_str(), steps,
                Fixed(kPaperSeconds / many, 0).c_str());
  }
  std::cout << "\nMedian step, 4 stones x " << parameters.restarts << " restarts, " << all_threads
            << " threads: " << Fixed(headline, 3) << " s (target < 1 s; paper "
            << Fixed(kPaperSeconds, 1) << " s)\n";
}

const CommandRegistration kBenchPlan(90, [](CLI::App& root) {
  auto args = std::make_shared<BenchArgs>();
  CLI::App* bench = BenchGroup(root).add_subcommand(
      "plan", "Median time of one placement step (4 stones x 5 restarts, then 2..16 stones)");
  bench->add_option("--library", args->library,
                    "Stones (default: ../shared/stones/scanned/clean, else assets/stones/default)");
  bench->add_option("--unit", args->unit, "Unit of a bare folder's mesh files");
  bench->add_option("--repeats", args->repeats, "Seeds per measurement")
      ->check(CLI::PositiveNumber);
  bench->add_option("--threads", args->threads, "Threads for the parallel runs (0: all cores)")
      ->check(CLI::NonNegativeNumber);
  bench->add_option("--sizes", args->sizes, "Candidate stone counts to scale over (e.g. 2,4,8,16)")
      ->delimiter(',');
  bench->callback([args] { RunBench(*args); });
});

}  // namespace
}  // namespace cairn::cli
