#pragma once

#include <vector>

#include "engine/planning/plan.h"
#include "engine/planning/tower_planner.h"

namespace cairn::stones {
struct Stone;
}

namespace cairn::planning {

/// How different two towers are, level by level from the ground (the stated
/// distance of `cairn plan --variants`, docs/planner.md):
/// - a level only one of them has, or where they use different stones,
///   counts 1;
/// - a level with the same stone counts min(1, max(d / position_scale,
///   θ / angle_scale)), where d and θ are how far the stone's settled pose
///   relative to the stone below it (the base: its orientation alone, since
///   where on the ground a tower stands does not change its design) moved
///   and turned between the two.
/// The distance is the sum over the levels. Same stones stacked the same way
/// give 0; a tower with one stone swapped for another, at least 1.
struct PlanDistanceScales {
  double position_scale = 0.02;            ///< m: 2 cm relative shift counts a whole level
  double angle_scale = 10.0 * M_PI / 180;  ///< rad: 10° relative turn counts a whole level
};
double PlanDistance(const Plan& a, const Plan& b, const PlanDistanceScales& scales = {});

/// What `cairn plan --variants K` asks for besides the tower's own request.
struct VariantOptions {
  int count = 4;              ///< K: variants wanted
  double min_distance = 1.0;  ///< every pair at least this far apart (PlanDistance)
  /// Towers planned at most (each a whole PlanTower with its own seed); 0:
  /// 4 · count. The search stops as soon as `count` variants are found.
  int max_attempts = 0;
  PlanDistanceScales scales;
};

/// One accepted variant.
struct PlanVariant {
  Plan plan;             ///< complete, standing by every judge; plan.seed its attempt's seed
  int attempt = 0;       ///< which attempt found it (0: the request's own seed)
  double nearest = 0.0;  ///< distance to the nearest other variant (infinity when alone)
};

/// The variants found, best first, with what the attempts that were not
/// kept came to (Open3D-style: the result carries its own quality measures).
struct VariantSet {
  std::vector<PlanVariant> variants;
  int attempts = 0;    ///< towers planned
  int incomplete = 0;  ///< attempts that did not place every stone
  int falling = 0;     ///< complete, but some judge says it does not stand
  int too_close = 0;   ///< standing, but nearer than min_distance to a kept variant
  bool cancelled = false;
};

/// What PlanVariants made of one attempt, as its observer hears it.
struct VariantAttempt {
  enum class Verdict { kKept, kIncomplete, kFalls, kTooClose };
  int attempt = 0;
  Verdict verdict = Verdict::kKept;
  /// Distance to the nearest variant kept before it (infinity: none yet);
  /// for kTooClose, below min_distance.
  double nearest = 0.0;
};

/// Σ of the placements' costs (Eq. 3): the rank's second key.
double SummedCost(const Plan& plan);

/// The seed of variant attempt `attempt`: the request's seed for attempt 0
/// (so the first variant is the tower `cairn plan` makes without
/// --variants), then streams unrelated to the tower search's own rounds
/// (RoundSeed).
unsigned long long VariantSeed(unsigned long long seed, int attempt);

/// Plans towers from `pool` with seeds VariantSeed(request.seed, 0, 1, …)
/// until `options.count` of them are complete, stand by every judge
/// (StandsByEveryJudge; request.evaluate_stability is forced on) and are
/// each at least `options.min_distance` from every one kept before, or
/// `max_attempts` are spent. Ranked by the equilibrium's tilt margin (load
/// factor, larger first), then the summed cost (smaller first), then the
/// attempt. Deterministic in (pool, request, options) for any thread count.
/// `observer` hears each attempt's plan and what was made of it.
/// @throws InputError when options.count < 1, options.max_attempts < 0,
///   options.min_distance < 0 or a scale is not positive, and as PlanTower.
VariantSet PlanVariants(
    const std::vector<const stones::Stone*>& pool, const TowerRequest& request,
    const VariantOptions& options,
    const std::function<void(const VariantAttempt&, const Plan&)>& observer = {});

}  // namespace cairn::planning
