// `cairn bench verify`: how long `cairn verify --engine all` takes on a
// tower, each judge apart (issue 16: under 5 s for 8 stones on 2 cores).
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
#include "app/cli/verify.h"
#include "engine/core/error.h"
#include "engine/core/text.h"
#include "engine/planning/plan.h"
#include "engine/planning/tower_planner.h"

namespace cairn::cli {
namespace {

constexpr double kTargetSeconds = 5.0;  // issue 16: verify, all engines, 8 stones, 2 cores

struct BenchVerifyArgs {
  std::string plan;  ///< empty: plan a tower first
  std::string library;
  std::string unit = "cm";
  int count = 8;
  int repeats = 5;
  unsigned long long seed = 1;
};

// A tower of `count` stones from `library`, planned once (not timed) and
// written beside the build so a later run can reuse it with PLAN.
std::string PlanBenchTower(const BenchVerifyArgs& args, const std::string& library) {
  const LoadedPool loaded = LoadPool(library, "", args.unit);
  planning::TowerRequest request;
  request.count = std::min<int>(args.count, static_cast<int>(loaded.pool.size()));
  request.seed = args.seed;
  request.library = library;
  request.parameters = planning::PlannerParameters::Default();
  request.record_timing = false;
  request.evaluate_stability = false;
  std::cout << "Planning a " << request.count << "-stone tower on " << library << " (seed "
            << args.seed << "; not timed) ...\n";
  const planning::Plan plan = planning::PlanTower(loaded.pool, request);
  const std::filesystem::path path = std::filesystem::temp_directory_path() /
                                     ("cairn-bench-verify-" + std::to_string(request.count) + "-" +
                                      std::to_string(args.seed) + ".json");
  planning::WritePlan(plan, path);
  std::cout << "  " << plan.placements.size() << " placements (" << plan.outcome << "), written to "
            << path.string() << "\n";
  return path.string();
}

void RunBenchVerify(const BenchVerifyArgs& args) {
  const std::string library = args.library.empty() ? BenchLibrary() : args.library;
  const std::string plan = args.plan.empty() ? PlanBenchTower(args, library) : args.plan;
  std::vector<double> total;
  std::vector<double> equilibrium;
  std::vector<double> bullet;
  std::vector<double> mujoco;
  size_t stones = 0;
  bool stands = false;
  for (int r = 0; r < args.repeats; ++r) {
    const auto started = std::chrono::steady_clock::now();
    const VerifyOutcome outcome = VerifyPlan(plan, library, "all", args.unit);
    total.push_back(
        std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count());
    equilibrium.push_back(outcome.equilibrium->solve_time_s);
    bullet.push_back(outcome.verdicts.bullet_time_s);
    mujoco.push_back(outcome.verdicts.mujoco_time_s);
    stones = outcome.plan.placements.size();
    stands = outcome.verdicts.StandsByAll();
  }
  std::cout << "cairn bench verify: `cairn verify --engine all` on " << plan << " (" << stones
            << " stones; " << (stands ? "stands by every judge" : "does NOT stand by every judge")
            << "), median of " << args.repeats << " runs\n"
            << "  equilibrium (contacts, LP, 16 directions, per-level load factors) "
            << Fixed(Median(equilibrium), 3) << " s\n"
            << "  Bullet, fresh world, verdict duration                          "
            << Fixed(Median(bullet), 3) << " s\n"
            << "  MuJoCo, fresh world, verdict duration                          "
            << Fixed(Median(mujoco), 3) << " s\n"
            << "  whole verify (reading the plan and the stones included)        "
            << Fixed(Median(total), 3) << " s (target < " << Fixed(kTargetSeconds, 0)
            << " s for 8 stones on 2 cores)\n";
}

const CommandRegistration kBenchVerify(92, [](CLI::App& root) {
  auto args = std::make_shared<BenchVerifyArgs>();
  CLI::App* bench = BenchGroup(root).add_subcommand(
      "verify", "Median time of `cairn verify --engine all` on a tower, each judge apart");
  bench->add_option("PLAN", args->plan,
                    "Plan to verify (default: plan a --count tower on the library first)");
  bench->add_option("--library", args->library,
                    "Stones (default: ../shared/stones/scanned/clean, else assets/stones/default)");
  bench->add_option("--unit", args->unit, "Unit of a bare folder's mesh files");
  bench->add_option("--count", args->count, "Stones of the tower planned without PLAN")
      ->check(CLI::PositiveNumber);
  bench->add_option("--repeats", args->repeats, "Runs to take the median of")
      ->check(CLI::PositiveNumber);
  bench->add_option("--seed", args->seed, "Seed of the tower planned without PLAN");
  bench->callback([args] { RunBenchVerify(*args); });
});

}  // namespace
}  // namespace cairn::cli
