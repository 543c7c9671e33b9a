// `cairn plan`: build a vertical tower from a stone library with the pose
// search of Furrer et al. 2017 and write the plan (docs/plan-format.md).
#include <CLI/CLI.hpp>
#include <cmath>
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
#include "engine/planning/plan.h"
#include "engine/planning/tower_planner.h"
#include "engine/robot/cell.h"
#include "engine/robot/planner_reach.h"
#include "engine/stones/stone_library.h"

namespace cairn::cli {
namespace {

struct PlanArgs {
  std::string library;
  int count = 4;
  std::string pool;
  unsigned long long seed = 1;
  std::string preset = "default";
  std::string params_file;
  std::vector<std::string> sets;
  int threads = 0;
  std::string output = "plan.json";
  std::string unit = "cm";
  bool no_timing = false;
  bool quiet = false;
  std::string cell;  // --cell: only placements the cell's arm can make
};

std::string Pad(const std::string& text, size_t width) {
  return text.size() >= width ? text : text + std::string(width - text.size(), ' ');
}

void PrintHeader() {
  std::cout << Pad("step", 5) << Pad("stone", 14) << Pad("cost", 8) << Pad("area cm2", 10)
            << Pad("Ekin mJ", 9) << Pad("dCoM mm", 9) << Pad("tilt deg", 9) << Pad("top z cm", 10)
            << Pad("valid/tried", 12) << "time s\n";
}

void PrintPlacement(const planning::Placement& p, const planning::PlacementSearchResult& result,
                    double top) {
  if (p.stone_id.empty()) {
    std::cout << Pad(std::to_string(p.step), 5) << "no feasible pose (" << result.summary.valid
              << "/" << result.summary.tried << " valid)\n";
    return;
  }
  std::cout << Pad(std::to_string(p.step), 5) << Pad(p.stone_id, 14)
            << Pad(Fixed(p.cost.total, 3), 8) << Pad(Fixed(p.cost.support_area * 1e4, 1), 10)
            << Pad(Fixed(p.cost.kinetic_energy * 1e3, 3), 9)
            << Pad(Fixed(p.cost.com_distance * 1e3, 1), 9)
            << Pad(Fixed(p.cost.normal_tilt * 180.0 / M_PI, 1), 9) << Pad(Fixed(top * 100, 1), 10)
            << Pad(std::to_string(result.summary.valid) + "/" +
                       std::to_string(result.summary.tried),
                   12)
            << Fixed(result.time_s, 3) << "\n";
}

void RunPlan(const PlanArgs& args) {
  planning::PlannerParameters parameters = planning::PlannerParameters::Preset(args.preset);
  if (!args.params_file.empty()) {
    parameters = planning::ReadParametersFile(args.params_file, parameters);
  }
  for (const std::string& assignment : args.sets) {
    const auto equals = assignment.find('=');
    if (equals == std::string::npos || equals == 0) {
      throw InputError("--set '" + assignment + "': expected KEY=VALUE");
    }
    parameters.Set(assignment.substr(0, equals), assignment.substr(equals + 1));
  }
  parameters.Validate();

  const LoadedPool loaded = LoadPool(args.library, args.pool, args.unit);
  if (args.count > static_cast<int>(loaded.pool.size())) {
    throw InputError("--count " + std::to_string(args.count) + ": larger than the pool of " +
                     std::to_string(loaded.pool.size()) + " stones");
  }
  planning::TowerRequest request;
  request.library = args.library;
  request.count = args.count;
  request.seed = args.seed;
  request.threads = args.threads;
  request.parameters = parameters;
  request.record_timing = !args.no_timing;
  if (!args.cell.empty()) {
    const robot::Cell cell = robot::ReadCell(args.cell);
    if (!(request.parameters.max_tray_tilt > 0.0)) {
      request.parameters.max_tray_tilt = robot::kArmTrayTilt;
    }
    request.placeable = robot::PlannerReachQuery(cell, loaded.pool);
    if (!args.quiet) {
      std::cout << "--cell " << args.cell << ": only poses the " << cell.model.name
                << " arm can grasp and set down (within "
                << Fixed(request.parameters.max_tray_tilt * 180.0 / M_PI, 0)
                << " deg of how each stone lies in the tray)\n";
    }
  }

  if (!args.quiet) {
    std::cout << "Planning a tower of " << args.count << " from " << loaded.pool.size()
              << " stones in " << args.library << " (preset " << parameters.preset << ", seed "
              << args.seed << ")\n";
    PrintHeader();
  }
  std::vector<double> tops;  // top of the tower after each placed step
  int last_failed = -1;
  int attempt = 0;
  const planning::Plan plan = planning::PlanTower(
      loaded.pool, request,
      [&](const planning::Placement& p, const planning::PlacementSearchResult& result) {
        if (!args.quiet && result.tower_attempt != attempt) {
          std::cout << "     no tower within the bound: the whole search again with a fresh seed\n";
        } else if (!args.quiet && last_failed >= 0) {
          if (p.step < last_failed) {
            std::cout << "     back to step " << p.step << ": another stone there\n";
          } else {
            std::cout << "     step " << p.step << " again with fresh random draws\n";
          }
        }
        tops.resize(static_cast<size_t>(p.step));
        if (!p.stone_id.empty()) {
          tops.push_back(std::max(tops.empty() ? 0.0 : tops.back(), TopOfStone(loaded, p)));
        }
        last_failed = p.stone_id.empty() ? p.step : -1;
        attempt = result.tower_attempt;
        if (!args.quiet) PrintPlacement(p, result, tops.empty() ? 0.0 : tops.back());
      });
  const double top = plan.placements.empty() ? 0.0 : tops[plan.placements.size() - 1];
  planning::WritePlan(plan, args.output);

  if (!args.quiet) {
    const planning::StabilityVerdict& v = plan.stability;
    if (v.evaluated) {
      double displacement = 0.0;
      double rotation = 0.0;
      for (const auto& s : v.stones) {
        displacement = std::max(displacement, s.max_displacement);
        rotation = std::max(rotation, s.max_rotation);
      }
      std::cout << "Verdict: " << (v.stands ? "stands" : "FALLS") << " (" << plan.placements.size()
                << " stones, " << Fixed(top * 100, 1) << " cm tall; over " << Fixed(v.duration, 1)
                << " s max displacement " << Fixed(displacement * 1e3, 2) << " mm, rotation "
                << Fixed(rotation * 180.0 / M_PI, 2) << " deg; limits "
                << Fixed(v.max_displacement * 1e3, 1) << " mm, "
                << Fixed(v.max_rotation * 180.0 / M_PI, 1) << " deg)\n";
    }
    const planning::StabilityVerdict& m = plan.mujoco_stability;
    if (m.evaluated) {
      double displacement = 0.0;
      for (const auto& s : m.stones) displacement = std::max(displacement, s.max_displacement);
      std::cout << "MuJoCo (an engine the planner did not search in): "
                << (m.stands ? "stands" : "FALLS") << " (max displacement "
                << Fixed(displacement * 1e3, 2) << " mm)\n";
    }
    const planning::EquilibriumVerdict& e = plan.equilibrium;
    if (e.evaluated) {
      if (e.feasible) {
        std::cout << "Equilibrium: load factor " << Fixed(e.load_factor, 3) << " (tilt "
                  << Fixed(e.tilt_angle * 180.0 / M_PI, 1) << " deg; the planner asked at least "
                  << Fixed(plan.parameters.min_load_factor, 3) << ")";
        if (e.weakest_level >= 0) {
          const planning::LevelMargin& w = e.levels[static_cast<size_t>(e.weakest_level)];
          std::cout << "; weakest level " << e.weakest_level << " (" << w.stone_id
                    << "), centre of mass " << Fixed(w.min_com_margin * 1e3, 1)
                    << " mm inside its support";
        }
        std::cout << "\n";
      } else {
        std::cout << "Equilibrium: NOT in equilibrium: " << e.failure << "\n";
      }
    }
    std::cout << "Plan written to " << args.output << "\n";
  }
  if (plan.outcome != "complete") {
    throw CommandExit{2, plan.outcome + " (the plan so far is in " + args.output + ")"};
  }
}

const CommandRegistration kPlanCommand(30, [](CLI::App& root) {
  auto args = std::make_shared<PlanArgs>();
  CLI::App* plan = root.add_subcommand(
      "plan", "Plan a dry-stacked tower: next best stone and pose, step by step (Furrer 2017)");
  plan->add_option("--library", args->library,
                   "Stone library folder (manifest.json), or a folder of meshes to import")
      ->required();
  plan->add_option("--count", args->count, "Stones to stack")->check(CLI::PositiveNumber);
  plan->add_option("--pool", args->pool, "Comma-separated stone ids to choose from (default: all)");
  plan->add_option("--seed", args->seed, "Seed of every random choice");
  plan->add_option("--preset", args->preset, "Parameter preset: default or paper");
  plan->add_option("--params", args->params_file, "JSON file of planner parameters");
  plan->add_option("--set", args->sets,
                   "Override a parameter, KEY=VALUE (repeatable; e.g. w1=0.2)");
  plan->add_option("--threads", args->threads, "Threads (0: all cores)")
      ->check(CLI::NonNegativeNumber);
  plan->add_option("-o,--output", args->output, "Plan file to write");
  plan->add_option("--unit", args->unit, "Unit of mesh files when importing a bare folder");
  plan->add_option("--cell", args->cell,
                   "Robot cell file: propose only poses its arm can grasp from the tray and set "
                   "down (sets max_tray_tilt to 0.35 unless given)");
  plan->add_flag("--no-timing", args->no_timing,
                 "Leave wall times out of the plan (byte-identical for a seed)");
  plan->add_flag("-q,--quiet", args->quiet, "Print nothing but errors");
  plan->callback([args] { RunPlan(*args); });
});

}  // namespace
}  // namespace cairn::cli
