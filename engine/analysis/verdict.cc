#include "engine/analysis/verdict.h"

#include <chrono>
#include <cmath>
#include <limits>

#include "engine/core/error.h"
#include "engine/stones/stone.h"

namespace cairn::analysis {

namespace {

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

bool TowerVerdicts::StandsByAll() const {
  if (!bullet.evaluated && !mujoco.evaluated && !equilibrium.evaluated) return false;
  return (!bullet.evaluated || bullet.stands) && (!mujoco.evaluated || mujoco.stands) &&
         (!equilibrium.evaluated || equilibrium.feasible);
}

BlockStructure StructureFromStack(const planning::PlanningContext& context,
                                  const planning::StackState& stack) {
  BlockStructure structure;
  structure.ground = true;
  structure.ground_friction = context.material().friction;
  for (const planning::StackStone& s : stack.stones) {
    const stones::Stone& stone = context.stone(s.pool_index);
    try {
      structure.blocks.push_back(RigidBlockFromStone(
          stone, s.mesh_pose, context.material().friction, context.parameters().collision_margin));
    } catch (const InputError& error) {
      throw InputError("stone '" + stone.id + "': " + error.what());
    }
  }
  return structure;
}

planning::EquilibriumVerdict EquilibriumVerdictOf(const EquilibriumResult& result,
                                                  const BlockStructure& structure) {
  planning::EquilibriumVerdict verdict;
  verdict.evaluated = true;
  verdict.feasible = result.feasible;
  verdict.load_factor = result.min_load_factor;
  verdict.load_azimuth = result.min_load_azimuth;
  verdict.tilt_angle = result.tilt_angle;
  verdict.median_load_factor = result.median_load_factor;
  verdict.failure = result.failure;
  const auto name = [&](int block) {
    return block == kGroundBlock ? std::string("ground")
                                 : structure.blocks.at(static_cast<size_t>(block)).name;
  };
  for (const ContactInterface& c : result.interfaces) {
    verdict.interfaces.push_back({name(c.lower), name(c.upper), c.area, c.com_margin});
  }
  double weakest = std::numeric_limits<double>::infinity();
  for (const BlockEquilibrium& b : result.blocks) {
    verdict.levels.push_back({name(b.block), b.min_com_margin, b.level_load_factor, b.holds});
    if (std::isfinite(b.min_com_margin) && b.min_com_margin < weakest) {
      weakest = b.min_com_margin;
      verdict.weakest_level = b.block;
    }
  }
  return verdict;
}

TowerVerdicts JudgeTower(const planning::PlanningContext& context,
                         const planning::StackState& stack, const JudgeSelection& judges) {
  TowerVerdicts verdicts;
  if (judges.equilibrium && !stack.stones.empty()) {
    const auto start = std::chrono::steady_clock::now();
    try {
      const BlockStructure structure = StructureFromStack(context, stack);
      verdicts.equilibrium = EquilibriumVerdictOf(AnalyzeEquilibrium(structure), structure);
    } catch (const InputError& error) {
      // Stones sunk into one another (a designer's edit, a bad measurement):
      // not judged, and the refusal is the verdict.
      verdicts.equilibrium = planning::EquilibriumVerdict{};
      verdicts.equilibrium.evaluated = true;
      verdicts.equilibrium.failure = error.what();
      for (const planning::StackStone& s : stack.stones) {
        planning::LevelMargin level;
        level.stone_id = context.stone(s.pool_index).id;
        level.min_com_margin = level.level_load_factor = std::nan("");
        verdicts.equilibrium.levels.push_back(level);
      }
    }
    verdicts.equilibrium_time_s = SecondsSince(start);
  }
  if (judges.bullet) {
    const auto start = std::chrono::steady_clock::now();
    verdicts.bullet = planning::EvaluateStability(context, stack, physics::Engine::kBullet);
    verdicts.bullet_time_s = SecondsSince(start);
  }
  if (judges.mujoco) {
    const auto start = std::chrono::steady_clock::now();
    verdicts.mujoco = planning::EvaluateStability(context, stack, physics::Engine::kMujoco);
    verdicts.mujoco_time_s = SecondsSince(start);
  }
  return verdicts;
}

void RecordVerdicts(const TowerVerdicts& verdicts, planning::Plan& plan) {
  if (verdicts.bullet.evaluated) plan.stability = verdicts.bullet;
  if (verdicts.mujoco.evaluated) plan.mujoco_stability = verdicts.mujoco;
  if (verdicts.equilibrium.evaluated) plan.equilibrium = verdicts.equilibrium;
}

}  // namespace cairn::analysis
