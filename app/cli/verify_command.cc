// `cairn verify`: judge a plan's tower again from its settled poses, by an
// engine other than the planner's search: rigid-block equilibrium with its
// lateral load factor (engine/analysis), or Bullet in a fresh world
// (docs/stability.md). MuJoCo, issue 16's second physics engine, is not
// built yet and is refused rather than imitated.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "app/cli/commands.h"
#include "app/cli/plan_support.h"
#include "engine/analysis/equilibrium.h"
#include "engine/core/error.h"
#include "engine/planning/plan.h"
#include "engine/planning/pose_search.h"
#include "engine/planning/tower_planner.h"

namespace cairn::cli {
namespace {

struct VerifyArgs {
  std::string plan;
  std::string library;
  std::string engine = "equilibrium";
  std::string unit = "cm";
  bool json = false;
};

constexpr const char* kMujocoNotBuilt =
    "MuJoCo is not built yet (issue 16's second engine); use --engine equilibrium or bullet";

std::string Fixed(double value, int decimals) {
  if (std::isnan(value)) return "-";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", decimals, value);
  return buffer;
}

std::string Pad(const std::string& text, size_t width) {
  return text.size() >= width ? text + " " : text + std::string(width - text.size(), ' ');
}

double Degrees(double radians) {
  return radians * 180.0 / M_PI;
}

struct Verdicts {
  std::optional<analysis::EquilibriumResult> equilibrium;
  analysis::BlockStructure structure;
  std::optional<planning::StabilityVerdict> bullet;
};

void PrintTable(const planning::Plan& plan, const Verdicts& v) {
  std::cout << Pad("step", 5) << Pad("stone", 14);
  if (v.equilibrium) {
    std::cout << Pad("on", 14) << Pad("area cm2", 9) << Pad("CoM margin mm", 14)
              << Pad("level lambda", 13) << Pad("holds", 6);
  }
  if (v.bullet) std::cout << Pad("bullet move mm", 15) << Pad("turn deg", 9) << "stands";
  std::cout << "\n";
  for (size_t k = 0; k < plan.placements.size(); ++k) {
    std::cout << Pad(std::to_string(k), 5) << Pad(plan.placements[k].stone_id, 14);
    if (v.equilibrium) {
      const analysis::BlockEquilibrium& block = v.equilibrium->blocks[k];
      std::string below;
      double area = 0.0;
      for (int i : block.supports) {
        const analysis::ContactInterface& c = v.equilibrium->interfaces[static_cast<size_t>(i)];
        if (!below.empty()) below += ",";
        below += c.lower == analysis::kGroundBlock
                     ? "ground"
                     : v.structure.blocks[static_cast<size_t>(c.lower)].name;
        area += c.area;
      }
      std::cout << Pad(below.empty() ? "(nothing)" : below, 14) << Pad(Fixed(area * 1e4, 2), 9)
                << Pad(Fixed(block.min_com_margin * 1e3, 1), 14)
                << Pad(Fixed(block.level_load_factor, 3), 13) << Pad(block.holds ? "yes" : "NO", 6);
    }
    if (v.bullet) {
      const planning::StoneStability& s = v.bullet->stones[k];
      std::cout << Pad(Fixed(s.max_displacement * 1e3, 2), 15)
                << Pad(Fixed(Degrees(s.max_rotation), 2), 9) << (s.stands ? "yes" : "NO");
    }
    std::cout << "\n";
  }
}

void PrintSummary(const Verdicts& v, bool mujoco_listed) {
  if (v.equilibrium) {
    const analysis::EquilibriumResult& r = *v.equilibrium;
    if (r.feasible) {
      std::cout << "Equilibrium: in equilibrium; load factor min " << Fixed(r.min_load_factor, 3)
                << " towards " << Fixed(Degrees(r.min_load_azimuth), 1) << " deg (tilt "
                << Fixed(Degrees(r.tilt_angle), 1) << " deg), median "
                << Fixed(r.median_load_factor, 3) << " over " << r.load_factors.size()
                << " directions";
    } else {
      std::cout << "Equilibrium: NOT in equilibrium: " << r.failure;
    }
    std::cout << " (" << r.interfaces.size() << " interfaces, LP " << r.lp_rows << "x"
              << r.lp_columns << ", " << Fixed(r.solve_time_s, 3) << " s)\n";
  }
  if (v.bullet) {
    double move = 0.0;
    double turn = 0.0;
    for (const auto& s : v.bullet->stones) {
      move = std::max(move, s.max_displacement);
      turn = std::max(turn, s.max_rotation);
    }
    std::cout << "Bullet: " << (v.bullet->stands ? "stands" : "FALLS") << " (fresh world, "
              << Fixed(v.bullet->duration, 1) << " s from the settled poses; max move "
              << Fixed(move * 1e3, 2) << " mm, turn " << Fixed(Degrees(turn), 2) << " deg; limits "
              << Fixed(v.bullet->max_displacement * 1e3, 1) << " mm, "
              << Fixed(Degrees(v.bullet->max_rotation), 1) << " deg)\n";
  }
  if (mujoco_listed) std::cout << "MuJoCo: " << kMujocoNotBuilt << "\n";
}

nlohmann::json BulletToJson(const planning::StabilityVerdict& verdict) {
  nlohmann::json stones = nlohmann::json::array();
  for (const auto& s : verdict.stones) {
    stones.push_back({{"stone", s.stone_id},
                      {"max_displacement", s.max_displacement},
                      {"max_rotation", s.max_rotation},
                      {"stands", s.stands}});
  }
  return {{"stands", verdict.stands},
          {"duration", verdict.duration},
          {"max_displacement", verdict.max_displacement},
          {"max_rotation", verdict.max_rotation},
          {"stones", stones}};
}

void RunVerify(const VerifyArgs& args) {
  const std::string& engine = args.engine;
  if (engine != "equilibrium" && engine != "bullet" && engine != "mujoco" && engine != "all") {
    throw InputError("--engine '" + engine +
                     "': unknown engine (equilibrium, bullet, mujoco or all)");
  }
  if (engine == "mujoco") throw InputError(std::string("--engine mujoco: ") + kMujocoNotBuilt);

  const planning::Plan plan = planning::ReadPlan(args.plan);
  if (plan.placements.empty()) throw InputError(args.plan + ": no placements");
  std::string ids;
  for (const planning::Placement& p : plan.placements) ids += (ids.empty() ? "" : ",") + p.stone_id;
  const LoadedPool loaded = LoadPool(args.library, ids, args.unit);

  Verdicts v;
  if (engine == "equilibrium" || engine == "all") {
    v.structure = analysis::StructureFromPlan(plan, *loaded.library, args.plan);
    try {
      v.equilibrium = analysis::AnalyzeEquilibrium(v.structure);
    } catch (const InputError& error) {
      throw InputError(args.plan + ": " + error.what());
    }
  }
  if (engine == "bullet" || engine == "all") {
    // The planner's own verdict (all mobile for verdict_duration), run again
    // in a fresh world built from the plan's settled poses.
    const planning::PlanningContext context(loaded.pool, plan.parameters);
    v.bullet = planning::EvaluateStability(context, planning::StackFromPlan(plan, loaded.pool));
  }

  if (args.json) {
    nlohmann::json out = {{"plan", args.plan}, {"library", args.library}};
    if (v.equilibrium)
      out["equilibrium"] = analysis::EquilibriumToJson(*v.equilibrium, v.structure);
    if (v.bullet) out["bullet"] = BulletToJson(*v.bullet);
    if (engine == "all") out["mujoco"] = {{"error", kMujocoNotBuilt}};
    std::cout << out.dump(2) << "\n";
  } else {
    std::cout << "Verifying " << args.plan << " (" << plan.placements.size() << " stones, engine "
              << engine << ")\n";
    PrintTable(plan, v);
    PrintSummary(v, engine == "all");
  }
  const bool stands =
      (!v.equilibrium || v.equilibrium->feasible) && (!v.bullet || v.bullet->stands);
  if (!stands) throw CommandExit{2, args.plan + ": the tower does not stand by every engine asked"};
}

const CommandRegistration kVerifyCommand(35, [](CLI::App& root) {
  auto args = std::make_shared<VerifyArgs>();
  CLI::App* verify = root.add_subcommand(
      "verify",
      "Judge a plan again from its settled poses: rigid-block equilibrium and lateral load "
      "factor, or Bullet in a fresh world");
  verify->add_option("PLAN", args->plan, "Plan file (cairn.plan/1)")->required();
  verify
      ->add_option("--library", args->library,
                   "Stone library folder the plan was made from (manifest.json, or a folder "
                   "of meshes)")
      ->required();
  verify->add_option("--engine", args->engine,
                     "equilibrium (default), bullet, mujoco (not built yet) or all");
  verify->add_option("--unit", args->unit, "Unit of mesh files when importing a bare folder");
  verify->add_flag("--json", args->json, "Print the verdicts as JSON instead of the table");
  verify->footer(
      "Exit status: 0 when every engine asked says the tower stands, 2 when one says it does "
      "not, 1 on bad input.");
  verify->callback([args] { RunVerify(*args); });
});

}  // namespace
}  // namespace cairn::cli
