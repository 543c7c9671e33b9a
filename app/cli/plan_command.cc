// `cairn plan`: build a vertical tower (or a wall, --structure) from a stone
// library with the pose search of Furrer et al. 2017 and write the plan
// (docs/plan-format.md).
#include <CLI/CLI.hpp>
#include <algorithm>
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
#include "engine/planning/structure_planner.h"
#include "engine/planning/tower_planner.h"
#include "engine/planning/variants.h"
#include "engine/robot/cell.h"
#include "engine/robot/planner_reach.h"
#include "engine/stones/stone_library.h"
#include "ui/render/figures.h"
#include "ui/render/image.h"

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
  int variants = 0;  // --variants K: K different standing towers, ranked
  double variant_distance = 1.0;
  int variant_attempts = 0;
  std::string structure = "tower";  // --structure tower|wall|cairn
  double length = 0.6;              // wall: m
  double thickness = 0.16;          // wall: m
  int courses = 2;                  // wall
  int base = 3;                     // cairn: stones on the ground (--count: in all)
};

std::string Pad(const std::string& text, size_t width) {
  return text.size() >= width ? text : text + std::string(width - text.size(), ' ');
}

void PrintHeader() {
  std::cout << Pad("step", 5) << Pad("stone", 14) << Pad("cost", 8) << Pad("area cm2", 10)
            << Pad("Ekin mJ", 9) << Pad("dCoM mm", 9) << Pad("tilt deg", 9) << Pad("top z cm", 10)
            << Pad("valid/tried", 12) << "time s\n";
}

void PrintStep(const planning::StepEvent& event, double top) {
  const planning::PlacementSearchResult& search = event.search;
  const std::string tried =
      std::to_string(search.summary.valid) + "/" + std::to_string(search.summary.tried);
  if (event.kind == planning::StepEvent::Kind::kNoPose) {
    // What rejected the candidates, most first: why this step found nothing.
    std::vector<std::pair<int, std::string>> reasons;
    for (const auto& [reason, count] : search.summary.rejections)
      reasons.push_back({-count, reason});
    std::sort(reasons.begin(), reasons.end());
    std::string why;
    for (size_t k = 0; k < reasons.size() && k < 3; ++k)
      why += "; " + reasons[k].second + " " + std::to_string(-reasons[k].first);
    std::cout << Pad(std::to_string(event.step), 5) << "no feasible pose (" << tried << " valid"
              << why << ")\n";
    return;
  }
  const planning::Placement& p = *event.placement;
  std::cout << Pad(std::to_string(p.step), 5) << Pad(p.stone_id, 14)
            << Pad(Fixed(p.cost.total, 3), 8) << Pad(Fixed(p.cost.support_area * 1e4, 1), 10)
            << Pad(Fixed(p.cost.kinetic_energy * 1e3, 3), 9)
            << Pad(Fixed(p.cost.com_distance * 1e3, 1), 9)
            << Pad(Fixed(p.cost.normal_tilt * 180.0 / M_PI, 1), 9) << Pad(Fixed(top * 100, 1), 10)
            << Pad(tried, 12) << Fixed(search.time_s, 3) << "\n";
}

planning::PlannerParameters BuildParameters(const PlanArgs& args) {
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
  return parameters;
}

// What every structure's request takes from the command line.
void FillSearch(const PlanArgs& args, const planning::PlannerParameters& parameters,
                planning::SearchRequest& request) {
  request.library = args.library;
  request.seed = args.seed;
  request.threads = args.threads;
  request.parameters = parameters;
  request.record_timing = !args.no_timing;
}

planning::TowerRequest BuildRequest(const PlanArgs& args,
                                    const planning::PlannerParameters& parameters,
                                    const LoadedPool& loaded) {
  if (args.count > static_cast<int>(loaded.pool.size())) {
    throw InputError("--count " + std::to_string(args.count) + ": larger than the pool of " +
                     std::to_string(loaded.pool.size()) + " stones");
  }
  planning::TowerRequest request;
  FillSearch(args, parameters, request);
  request.count = args.count;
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
  return request;
}

// The verdicts of the three judges, one line each.
void PrintVerdicts(const planning::Plan& plan, double top) {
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
      // A level's margin follows one chain of supports: a tower's measure.
      if (e.weakest_level >= 0 && plan.structure.kind == "tower") {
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
}

// Writes the plan, prints the judges' verdicts, and exits 2 with the outcome
// when the plan is incomplete (it is written all the same).
void WriteAndReport(const PlanArgs& args, const planning::Plan& plan, double top) {
  planning::WritePlan(plan, args.output);
  if (!args.quiet) {
    PrintVerdicts(plan, top);
    std::cout << "Plan written to " << args.output << "\n";
  }
  if (plan.outcome != "complete") {
    throw CommandExit{2, plan.outcome + " (the plan so far is in " + args.output + ")"};
  }
}

void RunOnePlan(const PlanArgs& args, const LoadedPool& loaded,
                const planning::TowerRequest& request) {
  if (!args.quiet) {
    std::cout << "Planning a tower of " << args.count << " from " << loaded.pool.size()
              << " stones in " << args.library << " (preset " << request.parameters.preset
              << ", seed " << args.seed << ")\n";
    PrintHeader();
  }
  std::vector<double> tops;  // top of the tower after each placed step
  int last_failed = -1;
  int attempt = 0;
  const planning::Plan plan =
      planning::PlanTower(loaded.pool, request, [&](const planning::StepEvent& event) {
        if (!args.quiet && event.search.tower_attempt != attempt) {
          std::cout << "     no tower within the bound: the whole search again with a fresh seed\n";
        } else if (!args.quiet && last_failed >= 0) {
          if (event.step < last_failed) {
            std::cout << "     back to step " << event.step << ": another stone there\n";
          } else {
            std::cout << "     step " << event.step << " again with fresh random draws\n";
          }
        }
        const bool placed = event.kind == planning::StepEvent::Kind::kPlaced;
        tops.resize(static_cast<size_t>(event.step));
        if (placed) {
          tops.push_back(
              std::max(tops.empty() ? 0.0 : tops.back(), TopOfStone(loaded, *event.placement)));
        }
        last_failed = placed ? -1 : event.step;
        attempt = event.search.tower_attempt;
        if (!args.quiet) PrintStep(event, tops.empty() ? 0.0 : tops.back());
      });
  WriteAndReport(args, plan, plan.placements.empty() ? 0.0 : tops[plan.placements.size() - 1]);
}

// Variant k's file: -o itself for the best, then STEM-k.EXT beside it.
std::filesystem::path VariantFile(const std::filesystem::path& output, int rank) {
  if (rank == 1) return output;
  return output.parent_path() /
         (output.stem().string() + "-" + std::to_string(rank) + output.extension().string());
}

std::string StoneSequence(const planning::Plan& plan) {
  std::string text;
  for (const planning::Placement& p : plan.placements) {
    text += (text.empty() ? "" : " > ") + p.stone_id;
  }
  return text;
}

// The variants side by side, best first, in STEM-variants.png beside -o;
// returns its path, or "" (with a warning) when no OpenGL backend starts.
std::string DrawVariantSheet(const planning::VariantSet& set, const LoadedPool& loaded,
                             const std::filesystem::path& output) {
  if (set.variants.empty()) return "";
  const std::filesystem::path path =
      output.parent_path() / (output.stem().string() + "-variants.png");
  try {
    render::PlanThumbnailer pictures(360, 270);
    std::vector<render::SheetTile> tiles;
    for (size_t i = 0; i < set.variants.size(); ++i) {
      const planning::PlanVariant& v = set.variants[i];
      render::SheetTile tile;
      tile.picture = pictures.Render(v.plan, *loaded.library);
      tile.title = "#" + std::to_string(i + 1) + "  " +
                   VariantFile(output, static_cast<int>(i) + 1).filename().string();
      tile.caption = "tilt margin " + Fixed(v.plan.equilibrium.load_factor, 3) + ", cost " +
                     Fixed(planning::SummedCost(v.plan), 2);
      tile.good = planning::StandsByEveryJudge(v.plan);
      tiles.push_back(std::move(tile));
    }
    render::WritePng(
        render::DrawTileSheet(tiles, std::to_string(set.variants.size()) + " variants, best first",
                              360, 270),
        path.string());
    return path.string();
  } catch (const EnvironmentError& error) {
    std::cerr << "cairn plan: no picture of the variants: " << error.what() << "\n";
    return "";
  }
}

void RunVariants(const PlanArgs& args, const LoadedPool& loaded,
                 const planning::TowerRequest& request) {
  planning::VariantOptions options;
  options.count = args.variants;
  options.min_distance = args.variant_distance;
  options.max_attempts = args.variant_attempts;
  const int max_attempts = options.max_attempts > 0 ? options.max_attempts : 4 * options.count;
  if (!args.quiet) {
    std::cout << "Planning " << options.count << " variants of a tower of " << args.count
              << " from " << loaded.pool.size() << " stones in " << args.library << " (preset "
              << request.parameters.preset << ", seed " << args.seed << "; each pair at least "
              << Fixed(options.min_distance, 2) << " apart, at most " << max_attempts
              << " towers)\n"
              << Pad("attempt", 9) << Pad("seed", 22) << "outcome\n";
  }
  using Verdict = planning::VariantAttempt::Verdict;
  const planning::VariantSet set = planning::PlanVariants(
      loaded.pool, request, options,
      [&](const planning::VariantAttempt& judged, const planning::Plan& plan) {
        if (args.quiet) return;
        std::cout << Pad(std::to_string(judged.attempt), 9) << Pad(std::to_string(plan.seed), 22);
        switch (judged.verdict) {
          case Verdict::kIncomplete:
            std::cout << plan.outcome << "\n";
            break;
          case Verdict::kFalls:
            std::cout << "complete, but a judge says it falls\n";
            break;
          case Verdict::kTooClose:
            std::cout << "stands, too close to a kept variant (distance "
                      << Fixed(judged.nearest, 2) << ")\n";
            break;
          case Verdict::kKept:
            std::cout << "kept: " << StoneSequence(plan) << "\n";
            break;
        }
      });

  for (size_t i = 0; i < set.variants.size(); ++i) {
    planning::WritePlan(set.variants[i].plan, VariantFile(args.output, static_cast<int>(i) + 1));
  }
  const std::string sheet = DrawVariantSheet(set, loaded, args.output);
  if (!args.quiet) {
    std::cout << Pad("rank", 6) << Pad("file", 22) << Pad("tilt margin", 13) << Pad("cost", 8)
              << Pad("nearest", 9) << "stones, bottom first\n";
    for (size_t i = 0; i < set.variants.size(); ++i) {
      const planning::PlanVariant& v = set.variants[i];
      const double cost = planning::SummedCost(v.plan);
      std::cout << Pad(std::to_string(i + 1), 6)
                << Pad(VariantFile(args.output, static_cast<int>(i) + 1).filename().string(), 22)
                << Pad(Fixed(v.plan.equilibrium.load_factor, 3), 13) << Pad(Fixed(cost, 3), 8)
                << Pad(std::isfinite(v.nearest) ? Fixed(v.nearest, 2) : "-", 9)
                << StoneSequence(v.plan) << "\n";
    }
  }
  if (!args.quiet && !sheet.empty()) std::cout << "Side by side: " << sheet << "\n";
  if (static_cast<int>(set.variants.size()) < options.count) {
    throw CommandExit{
        2, "found " + std::to_string(set.variants.size()) + " of " + std::to_string(options.count) +
               " variants in " + std::to_string(set.attempts) +
               (set.attempts == 1 ? " tower (" : " towers (") + std::to_string(set.incomplete) +
               " incomplete, " + std::to_string(set.falling) + " falling, " +
               std::to_string(set.too_close) + " too close to another)" +
               (set.cancelled ? "; cancelled" : "")};
  }
}

// --structure wall|cairn: course by course, each upper stone over a joint.
void RunStructure(const PlanArgs& args, const planning::PlannerParameters& parameters,
                  const LoadedPool& loaded) {
  if (args.variants > 0) throw InputError("--variants: only towers have variants so far");
  if (!args.cell.empty()) throw InputError("--cell: only towers are checked against a cell so far");
  planning::WallRequest wall;
  planning::CairnRequest cairn;
  const bool is_wall = args.structure == "wall";
  std::string what;
  if (is_wall) {
    FillSearch(args, parameters, wall);
    wall.length = args.length;
    wall.thickness = args.thickness;
    wall.courses = args.courses;
    planning::CheckWallRequest(wall);
    what = "a wall " + Fixed(args.length * 100, 0) + " cm long, " + Fixed(args.thickness * 100, 0) +
           " cm thick, " + std::to_string(args.courses) + " courses";
  } else {
    FillSearch(args, parameters, cairn);
    cairn.base = args.base;
    cairn.count = args.count;
    planning::CheckCairnRequest(cairn);
    what =
        "a cairn of " + std::to_string(args.count) + " on a base of " + std::to_string(args.base);
  }
  if (!args.quiet) {
    std::cout << "Planning " << what << ", from " << loaded.pool.size() << " stones in "
              << args.library << " (preset " << parameters.preset << ", seed " << args.seed
              << ")\n";
    PrintHeader();
  }
  double top = 0.0;
  int attempt = 0;
  const planning::StepObserver observer = [&](const planning::StepEvent& event) {
    if (event.search.tower_attempt != attempt) {
      attempt = event.search.tower_attempt;
      top = 0.0;
      if (!args.quiet)
        std::cout << "     incomplete or a judge says it falls: the whole search again with a "
                     "fresh seed\n";
    }
    if (event.kind == planning::StepEvent::Kind::kPlaced)
      top = std::max(top, TopOfStone(loaded, *event.placement));
    if (args.quiet) return;
    PrintStep(event, top);
    if (event.kind == planning::StepEvent::Kind::kPlaced) {
      std::cout << "     course " << event.placement->course << ", on "
                << event.placement->supported_by << "\n";
    }
  };
  const planning::Plan plan = is_wall ? planning::PlanWall(loaded.pool, wall, observer)
                                      : planning::PlanCairn(loaded.pool, cairn, observer);
  WriteAndReport(args, plan, top);
}

void RunPlan(const PlanArgs& args) {
  planning::CheckStructureKind(args.structure, "--structure");
  const planning::PlannerParameters parameters = BuildParameters(args);
  const LoadedPool loaded = LoadPool(args.library, args.pool, args.unit);
  if (args.structure != "tower") return RunStructure(args, parameters, loaded);
  const planning::TowerRequest request = BuildRequest(args, parameters, loaded);
  if (args.variants > 0) {
    RunVariants(args, loaded, request);
  } else {
    RunOnePlan(args, loaded, request);
  }
}

const CommandRegistration kPlanCommand(30, [](CLI::App& root) {
  auto args = std::make_shared<PlanArgs>();
  CLI::App* plan = root.add_subcommand(
      "plan",
      "Plan a dry-stacked tower, wall or cairn: next best stone and pose, step by step (Furrer "
      "2017)");
  plan->add_option("--library", args->library,
                   "Stone library folder (manifest.json), or a folder of meshes to import")
      ->required();
  plan->add_option("--count", args->count, "Stones to stack (a cairn: stones in all)")
      ->check(CLI::PositiveNumber);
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
  plan->add_option("--variants", args->variants,
                   "Plan K complete, standing, mutually different towers, ranked by tilt margin: "
                   "the best in -o, the others in STEM-2.json ... beside it")
      ->check(CLI::PositiveNumber);
  plan->add_option("--variant-distance", args->variant_distance,
                   "Least distance between two variants: per level 1 for another stone, else "
                   "its shift / 2 cm or turn / 10 deg relative to the stone below, capped at 1")
      ->check(CLI::NonNegativeNumber);
  plan->add_option("--variant-attempts", args->variant_attempts,
                   "Towers planned at most for --variants (0: 4 per variant)")
      ->check(CLI::NonNegativeNumber);
  plan->add_option("--structure", args->structure,
                   "What to build: tower (single file, --count stones), wall (--length, "
                   "--thickness, --courses) or cairn (--base stones in a ring, --count in all); "
                   "a wall's or cairn's upper stones each bridge a joint below")
      ->capture_default_str();
  plan->add_option("--length", args->length, "Wall: length along +x, m")->capture_default_str();
  plan->add_option("--thickness", args->thickness, "Wall: depth of its envelope, m")
      ->capture_default_str();
  plan->add_option("--courses", args->courses, "Wall: courses of stones")->capture_default_str();
  plan->add_option("--base", args->base, "Cairn: stones in its ring on the ground")
      ->capture_default_str();
  plan->add_flag("--no-timing", args->no_timing,
                 "Leave wall times out of the plan (byte-identical for a seed)");
  plan->add_flag("-q,--quiet", args->quiet, "Print nothing but errors");
  plan->callback([args] { RunPlan(*args); });
});

}  // namespace
}  // namespace cairn::cli
