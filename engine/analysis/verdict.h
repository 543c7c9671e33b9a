// Every judge of "it stands" on one tower (issue 16): the planner's own
// engine (Bullet, in a fresh world), an engine it did not search in
// (MuJoCo), and rigid-block equilibrium with its margins. What a plan's
// stability block records, what `cairn verify` prints and what the studio's
// drop test shows all come from JudgeTower.
#pragma once

#include "engine/analysis/equilibrium.h"
#include "engine/planning/plan.h"
#include "engine/planning/pose_search.h"

namespace cairn::analysis {

/// Which judges run.
struct JudgeSelection {
  bool bullet = true;       ///< the planner's engine, a fresh world
  bool mujoco = true;       ///< the independent engine
  bool equilibrium = true;  ///< rigid-block equilibrium and lateral load factor
};

/// The verdicts of one tower with the time each judge took.
struct TowerVerdicts {
  planning::StabilityVerdict bullet;  ///< evaluated = false when not asked
  planning::StabilityVerdict mujoco;  ///< evaluated = false when not asked
  planning::EquilibriumVerdict equilibrium;
  double bullet_time_s = 0.0;  ///< wall time of each judge
  double mujoco_time_s = 0.0;
  double equilibrium_time_s = 0.0;
  /// Every judge that ran says the tower stands (false when none ran).
  bool StandsByAll() const;
};

/// The structure `stack` forms on the ground: each stone at its mesh pose,
/// shaped by Bullet's hulls (RigidBlockFromStone), with the context's
/// friction for the stones and the ground.
/// @throws InputError naming a stone without a collision shape.
BlockStructure StructureFromStack(const planning::PlanningContext& context,
                                  const planning::StackState& stack);

/// `result` as a plan records it: stone ids from `structure`, the weakest
/// level the one with the smallest centre-of-mass margin.
planning::EquilibriumVerdict EquilibriumVerdictOf(const EquilibriumResult& result,
                                                  const BlockStructure& structure);

/// Runs the selected judges on `stack` (its stones at their settled poses):
/// each engine for the context's verdict_duration with the verdict's limits
/// (planning::EvaluateStability), the equilibrium with the default options.
/// Stones the equilibrium refuses (interpenetrating, naming both) give a
/// verdict that is not feasible, with the refusal as its failure and NaN
/// margins. @throws InputError when an engine is not built.
TowerVerdicts JudgeTower(const planning::PlanningContext& context,
                         const planning::StackState& stack, const JudgeSelection& judges = {});

/// Writes the verdicts that ran into `plan`'s stability block.
void RecordVerdicts(const TowerVerdicts& verdicts, planning::Plan& plan);

}  // namespace cairn::analysis
