// `cairn verify`: judge a plan's tower again from its settled poses, by
// judges other than the planner's search: rigid-block equilibrium with its
// lateral load factor (engine/analysis), Bullet in a fresh world and MuJoCo,
// an engine the planner never searched in (docs/stability.md).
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
#include "app/cli/verify.h"
#include "engine/analysis/verdict.h"
#include "engine/core/error.h"
#include "engine/core/text.h"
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

std::string Pad(const std::string& text, size_t width) {
  return text.size() >= width ? text + " " : text + std::string(width - text.size(), ' ');
}

double Degrees(double radians) {
  return radians * 180.0 / M_PI;
}

// One engine's motion columns for stone k.
void PrintEngineColumns(const planning::StabilityVerdict& verdict, size_t k) {
  if (!verdict.evaluated) return;
  const planning::StoneStability& s = verdict.stones[k];
  std::cout << Pad(Fixed(s.max_displacement * 1e3, 2), 9)
            << Pad(Fixed(Degrees(s.max_rotation), 2), 9) << Pad(s.stands ? "yes" : "NO", 7);
}

void PrintTable(const planning::Plan& plan, const VerifyOutcome& v) {
  std::cout << Pad("step", 5) << Pad("stone", 14);
  if (v.equilibrium) {
    std::cout << Pad("on", 14) << Pad("area cm2", 9) << Pad("CoM margin mm", 14)
              << Pad("level lambda", 13) << Pad("holds", 6);
  }
  for (const char* engine : {"bullet", "mujoco"}) {
    const planning::StabilityVerdict& verdict =
        std::string(engine) == "bullet" ? v.verdicts.bullet : v.verdicts.mujoco;
    if (!verdict.evaluated) continue;
    std::cout << Pad(std::string(engine) + " mm", 9) << Pad("deg", 9) << Pad("stands", 7);
  }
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
    PrintEngineColumns(v.verdicts.bullet, k);
    PrintEngineColumns(v.verdicts.mujoco, k);
    std::cout << "\n";
  }
}

void PrintEngineSummary(const char* name, const planning::StabilityVerdict& verdict,
                        double seconds) {
  if (!verdict.evaluated) return;
  double move = 0.0;
  double turn = 0.0;
  for (const auto& s : verdict.stones) {
    move = std::max(move, s.max_displacement);
    turn = std::max(turn, s.max_rotation);
  }
  std::cout << name << ": " << (verdict.stands ? "stands" : "FALLS") << " (fresh world, "
            << Fixed(verdict.duration, 1) << " s from the settled poses; max move "
            << Fixed(move * 1e3, 2) << " mm, turn " << Fixed(Degrees(turn), 2) << " deg; limits "
            << Fixed(verdict.max_displacement * 1e3, 1) << " mm, "
            << Fixed(Degrees(verdict.max_rotation), 1) << " deg; " << Fixed(seconds, 2) << " s)\n";
}

void PrintSummary(const VerifyOutcome& v) {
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
  PrintEngineSummary("Bullet", v.verdicts.bullet, v.verdicts.bullet_time_s);
  PrintEngineSummary("MuJoCo", v.verdicts.mujoco, v.verdicts.mujoco_time_s);
}

nlohmann::json EngineToJson(const planning::StabilityVerdict& verdict, double seconds) {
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
          {"time_s", seconds},
          {"stones", stones}};
}

}  // namespace

VerifyOutcome VerifyPlan(const std::string& plan_path, const std::string& library,
                         const std::string& engine, const std::string& unit) {
  if (engine != "equilibrium" && engine != "bullet" && engine != "mujoco" && engine != "all") {
    throw InputError("--engine '" + engine +
                     "': unknown engine (equilibrium, bullet, mujoco or all)");
  }
  VerifyOutcome out;
  out.plan = planning::ReadPlan(plan_path);
  if (out.plan.placements.empty()) throw InputError(plan_path + ": no placements");
  std::string ids;
  for (const planning::Placement& p : out.plan.placements) {
    ids += (ids.empty() ? "" : ",") + p.stone_id;
  }
  const LoadedPool loaded = LoadPool(library, ids, unit);

  // Every engine starts from the settled poses, so they are checked first
  // whatever is asked: present, and not inside one another.
  out.structure = analysis::StructureFromPlan(out.plan, *loaded.library, plan_path);
  try {
    if (engine == "equilibrium" || engine == "all") {
      out.equilibrium = analysis::AnalyzeEquilibrium(out.structure);
    } else {
      analysis::FindContactInterfaces(out.structure);
    }
  } catch (const InputError& error) {
    throw InputError(plan_path + ": " + error.what());
  }
  analysis::JudgeSelection judges;
  judges.equilibrium = false;  // done above, from the plan's own records
  judges.bullet = engine == "bullet" || engine == "all";
  judges.mujoco = engine == "mujoco" || engine == "all";
  // The planner's own verdict (all mobile for verdict_duration), run again
  // in fresh worlds built from the plan's settled poses.
  const planning::PlanningContext context(loaded.pool, out.plan.parameters);
  out.verdicts =
      analysis::JudgeTower(context, planning::StackFromPlan(out.plan, loaded.pool), judges);
  if (out.equilibrium) {
    out.verdicts.equilibrium = analysis::EquilibriumVerdictOf(*out.equilibrium, out.structure);
    out.verdicts.equilibrium_time_s = out.equilibrium->solve_time_s;
  }
  return out;
}

namespace {

void RunVerify(const VerifyArgs& args) {
  const VerifyOutcome v = VerifyPlan(args.plan, args.library, args.engine, args.unit);
  const planning::Plan& plan = v.plan;
  if (args.json) {
    nlohmann::json out = {{"plan", args.plan}, {"library", args.library}};
    if (v.equilibrium)
      out["equilibrium"] = analysis::EquilibriumToJson(*v.equilibrium, v.structure);
    if (v.verdicts.bullet.evaluated)
      out["bullet"] = EngineToJson(v.verdicts.bullet, v.verdicts.bullet_time_s);
    if (v.verdicts.mujoco.evaluated)
      out["mujoco"] = EngineToJson(v.verdicts.mujoco, v.verdicts.mujoco_time_s);
    std::cout << out.dump(2) << "\n";
  } else {
    std::cout << "Verifying " << args.plan << " (" << plan.placements.size() << " stones, engine "
              << args.engine << ")\n";
    PrintTable(plan, v);
    PrintSummary(v);
  }
  if (!v.verdicts.StandsByAll()) {
    throw CommandExit{2, args.plan + ": the tower does not stand by every engine asked"};
  }
}

const CommandRegistration kVerifyCommand(35, [](CLI::App& root) {
  auto args = std::make_shared<VerifyArgs>();
  CLI::App* verify = root.add_subcommand(
      "verify",
      "Judge a plan again from its settled poses: rigid-block equilibrium and lateral load "
      "factor, Bullet in a fresh world, MuJoCo (an engine the planner did not search in)");
  verify->add_option("PLAN", args->plan, "Plan file (cairn.plan/1)")->required();
  verify
      ->add_option("--library", args->library,
                   "Stone library folder the plan was made from (manifest.json, or a folder "
                   "of meshes)")
      ->required();
  verify->add_option("--engine", args->engine, "equilibrium (default), bullet, mujoco or all");
  verify->add_option("--unit", args->unit, "Unit of mesh files when importing a bare folder");
  verify->add_flag("--json", args->json, "Print the verdicts as JSON instead of the table");
  verify->footer(
      "Exit status: 0 when every engine asked says the tower stands, 2 when one says it does "
      "not, 1 on bad input.");
  verify->callback([args] { RunVerify(*args); });
});

}  // namespace
}  // namespace cairn::cli
