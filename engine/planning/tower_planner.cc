#include "engine/planning/tower_planner.h"

#include <algorithm>

#include "engine/core/error.h"
#include "engine/stones/stone.h"

namespace cairn::planning {

Placement PlacementFromSearch(const PlacementSearchResult& result, const StackState& stack,
                              const std::vector<const stones::Stone*>& pool, int step) {
  const CandidateOutcome& best = result.best;
  Placement placement;
  placement.step = step;
  placement.stone_id = pool[static_cast<size_t>(best.stone_index)]->id;
  placement.pose = best.mesh_pose;
  placement.status = PlacementStatus::kProposed;
  placement.supported_by = stack.stones.empty()
                               ? "ground"
                               : pool[static_cast<size_t>(stack.stones.back().pool_index)]->id;
  placement.restart = best.restart;
  placement.cost = best.cost;
  placement.support = best.support;
  placement.center_of_mass = best.center_of_mass;
  placement.contact_count = best.contact_count;
  placement.candidates = result.summary;
  placement.time_s = result.time_s;
  placement.simulation_steps = result.simulation_steps;
  return placement;
}

Plan PlanTower(const std::vector<const stones::Stone*>& pool, const TowerRequest& request,
               const PlacementObserver& observer) {
  if (request.count < 1) {
    throw InputError("count " + std::to_string(request.count) + ": must be at least 1");
  }
  if (request.count > static_cast<int>(pool.size())) {
    throw InputError("count " + std::to_string(request.count) + ": larger than the pool of " +
                     std::to_string(pool.size()) + " stones");
  }
  const PlanningContext context(pool, request.parameters);
  Plan plan;
  plan.library = request.library;
  plan.seed = request.seed;
  plan.parameters = context.parameters();
  plan.requested_count = request.count;
  plan.record_timing = request.record_timing;
  for (const stones::Stone* stone : pool) {
    plan.stones.push_back(PlanStone{stone->id, stone->mesh_file, stone->unit_scale,
                                    stone->mass.mass, context.parameters().friction});
  }
  StackState stack;
  std::vector<int> available;
  for (int i = 0; i < static_cast<int>(pool.size()); ++i) available.push_back(i);

  for (int step = 0; step < request.count; ++step) {
    const PlacementSearchResult result =
        SearchNextPlacement(context, stack, available, step, request.seed, request.threads);
    if (!result.found) {
      plan.outcome = "no feasible pose at step " + std::to_string(step);
      Placement failed;
      failed.step = step;
      failed.candidates = result.summary;
      if (observer) observer(failed, result);
      break;
    }
    const CandidateOutcome& best = result.best;
    Placement placement = PlacementFromSearch(result, stack, pool, step);
    stack = result.settled;
    placement.settled_pose = stack.stones.back().mesh_pose;
    // Earlier stones may have shifted while settling: keep their records current.
    for (size_t i = 0; i < plan.placements.size(); ++i) {
      plan.placements[i].settled_pose = stack.stones[i].mesh_pose;
    }
    plan.placements.push_back(placement);
    available.erase(std::find(available.begin(), available.end(), best.stone_index));
    if (observer) observer(placement, result);
  }
  if (request.evaluate_stability && !stack.stones.empty()) {
    plan.stability = EvaluateStability(context, stack);
  }
  return plan;
}

StackState StackFromPlan(const Plan& plan, const std::vector<const stones::Stone*>& pool) {
  StackState stack;
  for (const Placement& p : plan.placements) {
    int index = -1;
    for (size_t i = 0; i < pool.size(); ++i) {
      if (pool[i]->id == p.stone_id) index = static_cast<int>(i);
    }
    if (index < 0) throw InputError("plan: stone '" + p.stone_id + "' is not in the pool");
    stack.stones.push_back(StackStone{index, p.settled_pose, p.support});
  }
  return stack;
}

}  // namespace cairn::planning
