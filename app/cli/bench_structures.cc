// `cairn bench structures`: how often the wall or cairn planner completes
// its structure from seeded random pools, whether each judge says it
// stands, and how long it takes.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "app/cli/commands.h"
#include "app/cli/plan_support.h"
#include "engine/core/error.h"
#include "engine/core/text.h"
#include "engine/execution/twin_loop.h"
#include "engine/planning/structure_planner.h"

namespace cairn::cli {
namespace {

struct BenchArgs {
  std::string structure = "wall";
  std::string library;
  std::string unit = "cm";
  int pools = 11;
  int pool_size = 30;
  double length = 0.6;
  double thickness = 0.16;
  int courses = 2;
  int base = 3;
  int count = 6;
  unsigned long long seed = 1;
  int threads = 0;
  std::string output_dir;  // when set: each pool's plan as pool-K.json there
};

const char* Says(const planning::StabilityVerdict& verdict) {
  return !verdict.evaluated ? "-" : verdict.stands ? "stands" : "FALLS";
}

void RunBench(const BenchArgs& args) {
  const std::string dir = args.library.empty() ? BenchLibrary() : args.library;
  const LoadedPool loaded = LoadPool(dir, "", args.unit);
  if (args.structure != "wall" && args.structure != "cairn")
    throw InputError("--structure '" + args.structure + "': expected wall or cairn");
  planning::WallRequest wall;
  planning::CairnRequest cairn;
  for (planning::SearchRequest* request : {static_cast<planning::SearchRequest*>(&wall),
                                           static_cast<planning::SearchRequest*>(&cairn)}) {
    request->library = dir;
    request->seed = args.seed;
    request->threads = args.threads;
    request->parameters = planning::PlannerParameters::Default();
  }
  wall.length = args.length;
  wall.thickness = args.thickness;
  wall.courses = args.courses;
  cairn.base = args.base;
  cairn.count = args.count;
  const bool is_wall = args.structure == "wall";
  std::cout << "cairn bench structures: ";
  if (is_wall) {
    planning::CheckWallRequest(wall);
    std::cout << "a wall " << Fixed(args.length * 100, 0) << " cm long, "
              << Fixed(args.thickness * 100, 0) << " cm thick, " << args.courses << " courses\n";
  } else {
    planning::CheckCairnRequest(cairn);
    std::cout << "a cairn of " << args.count << " on a base of " << args.base << "\n";
  }
  std::cout << "  from " << args.pools << " random pools of " << args.pool_size << " of the "
            << loaded.pool.size() << " stones in " << dir << " (pool seeds " << args.seed << ".."
            << args.seed + args.pools - 1 << "), preset " << wall.parameters.preset << "\n\n";
  std::printf("%-5s %-7s %-8s %-8s %-8s %-12s %-8s %s\n", "pool", "stones", "Bullet", "MuJoCo",
              "equil.", "load factor", "time s", "outcome");
  int complete = 0, bullet = 0, every = 0;
  std::vector<double> times, stones;
  for (int p = 0; p < args.pools; ++p) {
    const unsigned long long pool_seed = args.seed + static_cast<unsigned long long>(p);
    std::vector<const stones::Stone*> pool;
    for (int i :
         execution::DrawPool(static_cast<int>(loaded.pool.size()), args.pool_size, pool_seed))
      pool.push_back(loaded.pool[static_cast<size_t>(i)]);
    const auto started = std::chrono::steady_clock::now();
    const planning::Plan plan =
        is_wall ? planning::PlanWall(pool, wall) : planning::PlanCairn(pool, cairn);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    const bool done = plan.outcome == "complete";
    complete += done;
    bullet += done && plan.stability.stands;
    every += done && planning::StandsByEveryJudge(plan);
    times.push_back(seconds);
    stones.push_back(static_cast<double>(plan.placements.size()));
    if (!args.output_dir.empty()) {
      std::filesystem::create_directories(args.output_dir);
      planning::WritePlan(plan, std::filesystem::path(args.output_dir) /
                                    ("pool-" + std::to_string(pool_seed) + ".json"));
    }
    const planning::EquilibriumVerdict& e = plan.equilibrium;
    std::printf("%-5llu %-7zu %-8s %-8s %-8s %-12s %-8s %s\n", pool_seed, plan.placements.size(),
                Says(plan.stability), Says(plan.mujoco_stability),
                !e.evaluated ? "-"
                : e.feasible ? "holds"
                             : "FAILS",
                e.evaluated && e.feasible ? Fixed(e.load_factor, 3).c_str() : "-",
                Fixed(seconds, 1).c_str(), plan.outcome.c_str());
  }
  std::cout << "\nComplete: " << complete << " of " << args.pools << "; complete and standing in "
            << "Bullet: " << bullet << "; by every judge (Bullet, MuJoCo, equilibrium): " << every
            << "\nMedian " << Fixed(Median(stones), 0) << " stones, " << Fixed(Median(times), 1)
            << " s a structure\n";
}

const CommandRegistration kBenchStructures(91, [](CLI::App& root) {
  auto args = std::make_shared<BenchArgs>();
  CLI::App* bench = BenchGroup(root).add_subcommand(
      "structures",
      "Walls or cairns from seeded random pools: completed, standing by each judge, time");
  bench->add_option("--structure", args->structure, "wall or cairn")->capture_default_str();
  bench->add_option("--library", args->library,
                    "Stones (default: ../shared/stones/scanned/clean, else assets/stones/default)");
  bench->add_option("--unit", args->unit, "Unit of a bare folder's mesh files");
  bench->add_option("--pools", args->pools, "Seeded random pools")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  bench->add_option("--pool-size", args->pool_size, "Stones in each pool")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  bench->add_option("--length", args->length, "Wall: length, m")->capture_default_str();
  bench->add_option("--thickness", args->thickness, "Wall: envelope depth, m")
      ->capture_default_str();
  bench->add_option("--courses", args->courses, "Wall: courses")->capture_default_str();
  bench->add_option("--base", args->base, "Cairn: stones in its ring")->capture_default_str();
  bench->add_option("--count", args->count, "Cairn: stones in all")->capture_default_str();
  bench->add_option("--seed", args->seed, "First pool's seed (pool k: seed + k)")
      ->capture_default_str();
  bench->add_option("-o,--output-dir", args->output_dir,
                    "Folder to write each pool's plan to (pool-K.json), to look at or render");
  bench->add_option("--threads", args->threads, "Threads (0: all cores)")
      ->check(CLI::NonNegativeNumber);
  bench->callback([args] { RunBench(*args); });
});

}  // namespace
}  // namespace cairn::cli
