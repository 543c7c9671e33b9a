#pragma once

#include <atomic>
#include <functional>
#include <string>
#include <vector>

#include "engine/planning/parameters.h"
#include "engine/planning/plan.h"
#include "engine/planning/pose_search.h"

namespace cairn::stones {
struct Stone;
}

namespace cairn::planning {

/// What every planner (a tower, a wall) needs besides the stones and the
/// structure's own shape.
struct SearchRequest {
  std::string library;  ///< recorded in the plan as given
  unsigned long long seed = 1;
  int threads = 0;  ///< 0: all cores
  PlannerParameters parameters;
  bool record_timing = true;
  /// Judge the finished structure: Bullet's verdict in a fresh world,
  /// MuJoCo's and the rigid-block equilibrium with its margins
  /// (analysis::JudgeTower; the plan's stability block).
  bool evaluate_stability = true;
  /// When set and it turns true (from another thread), the search stops
  /// within one candidate evaluation per thread and returns what it has
  /// (a tower: the deepest found so far) with outcome "cancelled". Must
  /// outlive the call.
  const std::atomic<bool>* cancel = nullptr;
};

/// A plan with no placements yet: what every planner records first — the
/// request's library, seed and timing, the context's parameters, and the
/// pool (`pool`, the one `context` was built on) with each stone's mass and
/// friction.
Plan StartPlan(const PlanningContext& context, const std::vector<const stones::Stone*>& pool,
               const SearchRequest& request);

/// What PlanTower needs besides the stones.
struct TowerRequest : SearchRequest {
  int count = 4;  ///< stones to stack
  /// When set, every placement is one the robot can place
  /// (PlanningContext::set_placeable; cairn plan --cell).
  PlaceableQuery placeable;
};

/// One step of the tower search as its observer hears of it (for progress
/// tables): a stone placed, or a step where no stone left had a feasible
/// pose — the search then draws again, backs up a level or stops.
struct StepEvent {
  enum class Kind {
    kPlaced,  ///< `placement` is the stone placed at `step`
    kNoPose,  ///< no feasible pose at `step`; `search` says what was tried
  };
  Kind kind = Kind::kPlaced;
  int step = 0;
  /// kPlaced: the placement as the plan records it. kNoPose: null.
  const Placement* placement = nullptr;
  /// The step's search: candidates tried and why they were rejected, its
  /// time, and which fresh start of the tower search ran it (tower_attempt).
  const PlacementSearchResult& search;
};

/// Called after each step; may be empty.
using StepObserver = std::function<void(const StepEvent&)>;

/// Builds a vertical tower as the paper's loop does: each step searches every
/// remaining stone of `pool` × restarts (SearchNextPlacement), places the
/// best that stands at its pose, settles the stack (the "measured" result the
/// next step is planned on). When a step finds no feasible pose, the search
/// backs up one step and gives that step's stone up for the next best
/// (depth first, at most `max_searches_per_stone` × `count` searches; 1 is
/// the paper's greedy loop). A search that ends without a tower starts over
/// from the base with a fresh seed, up to `tower_restarts` times, each with
/// the full bound. Stops after `count` stones or, when no order works, with
/// the deepest tower found (`outcome` says at which step it failed; on a
/// cancel, "cancelled"). Then the stability verdict.
/// Deterministic in (pool, request) for any thread count.
/// @throws InputError when count < 1, count > pool size, or a stone or the
///   parameters are unusable.
Plan PlanTower(const std::vector<const stones::Stone*>& pool, const TowerRequest& request,
               const StepObserver& observer = {});

/// PlanTower's check of the request's count.
/// @throws InputError when count < 1 or count > pool_size.
void CheckTowerCount(int count, size_t pool_size);

/// PlanTower on a context already built on `pool` with request.parameters
/// (and request.placeable set on it): for callers that plan many towers from
/// one pool, as PlanVariants does, without preparing the stones again.
Plan PlanTowerWith(const PlanningContext& context, const std::vector<const stones::Stone*>& pool,
                   const TowerRequest& request, const StepObserver& observer = {});

/// PlanTower's search on an existing stack: `count` more stones on `base`
/// (steps numbered from its size), chosen among `available` (pool indices;
/// not those in `base`), with `context` built on `pool`. The plan holds only
/// the new placements and no stability verdict; `first_search`, when given
/// and the plan places a stone, receives the search that chose the first.
/// For a closed loop that looks ahead: plan the rest of the tower from what
/// was measured, execute its first placement.
Plan PlanTowerOn(const PlanningContext& context, const std::vector<const stones::Stone*>& pool,
                 const TowerRequest& request, const StackState& base,
                 const std::vector<int>& available, const StepObserver& observer = {},
                 PlacementSearchResult* first_search = nullptr);

/// The seed of a search's round: round 0 draws from `seed` itself, a
/// retry on the same stack from `seed` mixed with its round number (new
/// initial poses). One formula for the tower search and the executor.
unsigned long long RoundSeed(unsigned long long seed, int round);

/// The seed of a fresh start of a whole search (tower_restarts): attempt 0
/// is `seed` itself, later ones a stream unrelated to RoundSeed's. One
/// formula for the tower search and the structures'.
unsigned long long AttemptSeed(unsigned long long seed, int attempt);

/// `planned` carried rigidly with the stone below it, from where the plan
/// put that stone (`planned_below`) to where it really is (`actual_below`,
/// measured or settled): a plan followed on a stack that came to rest a few
/// millimetres off.
CandidateOutcome Reanchored(const CandidateOutcome& planned, const Eigen::Isometry3d& planned_below,
                            const Eigen::Isometry3d& actual_below);

/// A plan's placement as a valid candidate of stone `stone_index` of
/// `context` (its pose, support, cost and robustness), to re-anchor and
/// verify before it is executed.
CandidateOutcome CandidateFromPlacement(const PlanningContext& context, const Placement& placement,
                                        int stone_index);

/// Open-loop rollouts of `placements` (on `base`, stones[k] the pool index of
/// placement k) in the model with the robot's error (PlaceWithError): each
/// target re-anchored on where the stone below came to rest (its support
/// polygon measured again there), as the twin follows a plan. Returns how many of `rollouts` placed
/// every stone. Deterministic in `seed` for any thread count.
int TowerRollouts(const PlanningContext& context, const StackState& base,
                  const std::vector<Placement>& placements, const std::vector<int>& stones,
                  int rollouts, unsigned long long seed, int threads);
/// How LastStoneFits draws and when it may stop early.
struct LastFitOptions {
  int step = 0;  ///< the penultimate stone's level
  unsigned long long seed = 1;
  int threads = 0;  ///< 0: all cores
  /// Optional, read from other threads: once true, stop with fewer fits.
  const std::atomic<bool>* cancel = nullptr;
  /// An earlier ending's count (-1: none): stop once more fits than this
  /// can no longer be reached — the tower search needs only to know it lost.
  int to_beat = -1;
};

/// Whether the last stone of a tower still fits where the robot really
/// leaves the one before it: `penultimate` (a candidate found on `before`
/// at `options.step`) is placed last_fit_trials times with the robot's error
/// (PlaceWithError). On each stack where it stayed, the planned `last`
/// (found with the penultimate stone at `penultimate_under_last`) is carried
/// with it, as the twin follows a plan; when it does not stand there or
/// survives fewer than min(robust_retry_below, robust_trials) of its own
/// trials, stone `last.stone_index` is searched again (SearchNextPlacement,
/// as the last stone). Returns on how many of those stacks a sturdy pose was
/// found. `last.valid` false: the search alone. Deterministic in the seed
/// for any thread count; fewer fits when stopped early (`options`).
int LastStoneFits(const PlanningContext& context, const StackState& before,
                  const CandidateOutcome& penultimate, const CandidateOutcome& last,
                  const Eigen::Isometry3d& penultimate_under_last, const LastFitOptions& options);
/// The plan record of a search's chosen candidate on `stack` (the stack it
/// was searched on, before the new stone settles): step, stone id, target
/// pose, cost and terms, support polygon, candidates tried, time. The caller
/// fills `settled_pose` once it has settled the stack.
/// Precondition: `result.found`, and `pool` is the pool the search ran on.
Placement PlacementFromSearch(const PlacementSearchResult& result, const StackState& stack,
                              const std::vector<const stones::Stone*>& pool, int step);

/// The stack `placements` describe, bottom first (pool indices looked up by
/// stone id in `pool`), each at its settled pose. A placement whose stone is
/// not in `pool` is left out and its stone id appended to `missing`.
/// @throws InputError naming the stone when `missing` is null instead.
StackState StackOfPlacements(const std::vector<Placement>& placements,
                             const std::vector<const stones::Stone*>& pool,
                             std::vector<std::string>* missing = nullptr);
/// Highest point (m) of `placement`'s stone (looked up by id in `pool`) at
/// its settled pose: the top of its collision hull. 0 when the stone is not
/// in `pool`.
double TopOfPlacement(const std::vector<const stones::Stone*>& pool, const Placement& placement);

/// StackOfPlacements of the plan's placements.
/// @throws InputError for a placement whose stone is not in `pool`.
StackState StackFromPlan(const Plan& plan, const std::vector<const stones::Stone*>& pool);

}  // namespace cairn::planning
