#include "engine/planning/variants.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "engine/core/error.h"
#include "engine/planning/pose_search.h"
#include "engine/planning/random.h"

namespace cairn::planning {

namespace {

// A level's pose as the design sees it: relative to the stone below it; the
// base's orientation alone.
Eigen::Isometry3d DesignPose(const std::vector<Placement>& placements, size_t level) {
  const Eigen::Isometry3d& pose = placements[level].settled_pose;
  if (level == 0) {
    Eigen::Isometry3d orientation = Eigen::Isometry3d::Identity();
    orientation.linear() = pose.linear();
    return orientation;
  }
  return placements[level - 1].settled_pose.inverse() * pose;
}

double LevelDistance(const Plan& a, const Plan& b, size_t level, const PlanDistanceScales& scales) {
  if (level >= a.placements.size() || level >= b.placements.size()) return 1.0;
  if (a.placements[level].stone_id != b.placements[level].stone_id) return 1.0;
  const Eigen::Isometry3d pa = DesignPose(a.placements, level);
  const Eigen::Isometry3d pb = DesignPose(b.placements, level);
  const double shift = (pa.translation() - pb.translation()).norm();
  const double turn = Eigen::AngleAxisd(pa.linear().transpose() * pb.linear()).angle();
  return std::min(1.0, std::max(shift / scales.position_scale, turn / scales.angle_scale));
}

// Larger tilt margin first, then smaller summed cost, then the earlier
// attempt: a total order, so the ranking does not depend on the sort.
bool RanksBefore(const PlanVariant& a, const PlanVariant& b) {
  const double la = a.plan.equilibrium.evaluated ? a.plan.equilibrium.load_factor : 0.0;
  const double lb = b.plan.equilibrium.evaluated ? b.plan.equilibrium.load_factor : 0.0;
  if (la != lb) return la > lb;
  const double ca = SummedCost(a.plan);
  const double cb = SummedCost(b.plan);
  if (ca != cb) return ca < cb;
  return a.attempt < b.attempt;
}

void CheckOptions(const VariantOptions& options) {
  if (options.count < 1) {
    throw InputError("variants " + std::to_string(options.count) + ": must be at least 1");
  }
  if (options.max_attempts < 0) {
    throw InputError("variant attempts " + std::to_string(options.max_attempts) +
                     ": must be 0 (4 per variant) or more");
  }
  if (!(options.min_distance >= 0.0)) {
    throw InputError("variant distance " + std::to_string(options.min_distance) +
                     ": must be 0 or more");
  }
  if (!(options.scales.position_scale > 0.0) || !(options.scales.angle_scale > 0.0)) {
    throw InputError("variant distance scales: must be positive");
  }
}

}  // namespace

double SummedCost(const Plan& plan) {
  double total = 0.0;
  for (const Placement& p : plan.placements) total += p.cost.total;
  return total;
}

double PlanDistance(const Plan& a, const Plan& b, const PlanDistanceScales& scales) {
  const size_t levels = std::max(a.placements.size(), b.placements.size());
  double distance = 0.0;
  for (size_t level = 0; level < levels; ++level) {
    distance += LevelDistance(a, b, level, scales);
  }
  return distance;
}

unsigned long long VariantSeed(unsigned long long seed, int attempt) {
  // "variant" as a key keeps these streams apart from RoundSeed's.
  constexpr uint64_t kVariantKey = 0x76617269616e74ULL;
  return attempt == 0
             ? seed
             : CandidateRandom::FromKeys({seed, kVariantKey, static_cast<uint64_t>(attempt)})
                   .NextBits();
}

VariantSet PlanVariants(const std::vector<const stones::Stone*>& pool, const TowerRequest& request,
                        const VariantOptions& options,
                        const std::function<void(const VariantAttempt&, const Plan&)>& observer) {
  CheckOptions(options);
  CheckTowerCount(request.count, pool.size());
  PlanningContext context(pool, request.parameters);
  context.set_placeable(request.placeable);
  const int max_attempts = options.max_attempts > 0 ? options.max_attempts : 4 * options.count;

  VariantSet set;
  for (int attempt = 0;
       attempt < max_attempts && static_cast<int>(set.variants.size()) < options.count; ++attempt) {
    if (request.cancel && request.cancel->load()) {
      set.cancelled = true;
      break;
    }
    TowerRequest tower = request;
    tower.seed = VariantSeed(request.seed, attempt);
    tower.evaluate_stability = true;
    Plan plan = PlanTowerWith(context, pool, tower);
    ++set.attempts;
    VariantAttempt judged{attempt, VariantAttempt::Verdict::kKept,
                          std::numeric_limits<double>::infinity()};
    for (const PlanVariant& kept : set.variants) {
      judged.nearest = std::min(judged.nearest, PlanDistance(kept.plan, plan, options.scales));
    }
    if (plan.outcome != "complete") {
      if (plan.outcome == "cancelled") set.cancelled = true;
      judged.verdict = VariantAttempt::Verdict::kIncomplete;
      ++set.incomplete;
    } else if (!StandsByEveryJudge(plan)) {
      judged.verdict = VariantAttempt::Verdict::kFalls;
      ++set.falling;
    } else if (judged.nearest < options.min_distance) {
      judged.verdict = VariantAttempt::Verdict::kTooClose;
      ++set.too_close;
    }
    if (observer) observer(judged, plan);
    if (judged.verdict == VariantAttempt::Verdict::kKept) {
      set.variants.push_back(PlanVariant{std::move(plan), attempt});
    }
  }

  for (PlanVariant& v : set.variants) {
    v.nearest = std::numeric_limits<double>::infinity();
    for (const PlanVariant& other : set.variants) {
      if (&other != &v)
        v.nearest = std::min(v.nearest, PlanDistance(v.plan, other.plan, options.scales));
    }
  }
  std::sort(set.variants.begin(), set.variants.end(), RanksBefore);
  return set;
}

}  // namespace cairn::planning
