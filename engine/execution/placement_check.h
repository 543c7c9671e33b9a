#pragma once

// Verified next-best placement: the planner's candidates, cheapest first,
// each checked in the planner's own model of the measured stack before the
// robot is sent — the stack with the candidate settled under gravity must
// keep the candidate where it was planned and stand (the planner's
// stability verdict). The paper executed the cheapest pose unchecked; its
// failures were poses whose cost looked fine but that did not stand.
//
// Built on planning's public API (SettleStack, EvaluateStability) and given
// the measured stack only, like the search itself.

#include <functional>
#include <string>
#include <vector>

#include "engine/planning/pose_search.h"

namespace cairn::execution {

/// How far the planner's own settling may move a candidate before it is
/// judged unstable (the model's version of the twin's success tolerance).
struct VerificationTolerance {
  double displacement = 0.005;            ///< m, CoM of the candidate after settling
  double rotation = 0.05235987755982988;  ///< rad (3°)
  double stack_displacement = 0.003;      ///< m, each stone below
  int max_candidates = 60;                ///< candidates checked before giving up (cheapest first)
};

/// The choice among a search's candidates.
struct VerifiedChoice {
  bool found = false;     ///< some valid candidate exists
  bool verified = false;  ///< the chosen one passed the check (else: the cheapest, unverified)
  planning::CandidateOutcome chosen;
  int checked = 0;                 ///< candidates checked
  int rejected = 0;                ///< of them, judged unstable
  int unplaceable = 0;             ///< of them, standing but refused by `placeable`
  std::string unplaceable_reason;  ///< the first refusal's reason
};

/// The robot's answer for a candidate: empty when it can place it, else why not.
using PlaceableCheck = std::function<std::string(const planning::CandidateOutcome&)>;

/// The first valid candidate of `search` that stands in the planner's model
/// on `stack`, trying the planner's choice (`search.best`) first and then the
/// others in cost order; when none of the first max_candidates does, the
/// planner's choice, unverified. Deterministic (ties by index). With
/// `placeable`, a candidate that stands must also be one the robot can
/// place (RobotDriver::CanPlace); a refused one counts as checked, not as
/// rejected.
VerifiedChoice ChooseVerifiedPlacement(const planning::PlanningContext& context,
                                       const planning::StackState& stack,
                                       const planning::PlacementSearchResult& search,
                                       const VerificationTolerance& tolerance,
                                       const PlaceableCheck& placeable = {});

}  // namespace cairn::execution
