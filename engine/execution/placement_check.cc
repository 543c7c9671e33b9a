#include "engine/execution/placement_check.h"

#include <algorithm>
#include <numeric>

#include "engine/execution/pose_noise.h"
#include "engine/stones/stone.h"

namespace cairn::execution {

VerifiedChoice ChooseVerifiedPlacement(const planning::PlanningContext& context,
                                       const planning::StackState& stack,
                                       const planning::PlacementSearchResult& search,
                                       const VerificationTolerance& tolerance,
                                       const PlaceableCheck& placeable) {
  VerifiedChoice choice;
  if (!search.found) return choice;
  choice.found = true;
  choice.chosen = search.best;
  std::vector<size_t> order;
  for (size_t i = 0; i < search.candidates.size(); ++i) {
    if (search.candidates[i].valid) order.push_back(i);
  }
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return search.candidates[a].cost.total < search.candidates[b].cost.total;
  });
  // The planner's own choice first (with robust_trials it need not be the
  // cheapest, and a tower plan continues from it), then the others by cost.
  std::stable_partition(order.begin(), order.end(), [&](size_t i) {
    return search.candidates[i].stone_index == search.best.stone_index &&
           search.candidates[i].restart == search.best.restart;
  });
  for (size_t i : order) {
    if (choice.checked >= tolerance.max_candidates) break;
    const planning::CandidateOutcome& candidate = search.candidates[i];
    ++choice.checked;
    const planning::StackState settled = planning::SettleStack(
        context, stack, candidate.stone_index, candidate.mesh_pose, candidate.support);
    const stones::Stone& stone = context.stone(candidate.stone_index);
    const Eigen::Isometry3d& after = settled.stones.back().mesh_pose;
    bool stable =
        (after * stone.mass.center_of_mass - candidate.mesh_pose * stone.mass.center_of_mass)
                .norm() < tolerance.displacement &&
        RotationDifference(after, candidate.mesh_pose) < tolerance.rotation;
    for (size_t k = 0; stable && k < stack.stones.size(); ++k) {
      const stones::Stone& below = context.stone(stack.stones[k].pool_index);
      stable = (settled.stones[k].mesh_pose * below.mass.center_of_mass -
                stack.stones[k].mesh_pose * below.mass.center_of_mass)
                   .norm() < tolerance.stack_displacement;
    }
    if (stable) stable = planning::EvaluateStability(context, settled).stands;
    if (stable && placeable) {
      const std::string why = placeable(candidate);
      if (!why.empty()) {
        ++choice.unplaceable;
        if (choice.unplaceable_reason.empty()) choice.unplaceable_reason = why;
        continue;
      }
    }
    if (stable) {
      choice.verified = true;
      choice.chosen = candidate;
      return choice;
    }
    ++choice.rejected;
  }
  return choice;
}

}  // namespace cairn::execution
