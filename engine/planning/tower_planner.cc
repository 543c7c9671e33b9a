#include "engine/planning/tower_planner.h"

#include <algorithm>
#include <map>

#include "engine/analysis/verdict.h"
#include "engine/core/error.h"
#include "engine/planning/parallel.h"
#include "engine/planning/random.h"
#include "engine/stones/stone.h"

namespace cairn::planning {

unsigned long long RoundSeed(unsigned long long seed, int round) {
  return round == 0 ? seed
                    : CandidateRandom::FromKeys({seed, static_cast<uint64_t>(round)}).NextBits();
}

Plan StartPlan(const PlanningContext& context, const std::vector<const stones::Stone*>& pool,
               const SearchRequest& request) {
  Plan plan;
  plan.library = request.library;
  plan.seed = request.seed;
  plan.parameters = context.parameters();
  plan.record_timing = request.record_timing;
  for (const stones::Stone* stone : pool) {
    plan.stones.push_back(PlanStone{stone->id, stone->mesh_file, stone->unit_scale,
                                    stone->mass.mass, context.parameters().friction});
  }
  return plan;
}

unsigned long long AttemptSeed(unsigned long long seed, int attempt) {
  return attempt == 0 ? seed
                      : CandidateRandom::FromKeys({seed, 0x70E4ULL, static_cast<uint64_t>(attempt)})
                            .NextBits();
}

CandidateOutcome Reanchored(const CandidateOutcome& planned, const Eigen::Isometry3d& planned_below,
                            const Eigen::Isometry3d& actual_below) {
  const Eigen::Isometry3d motion = actual_below * planned_below.inverse();
  CandidateOutcome moved = planned;
  moved.mesh_pose = motion * planned.mesh_pose;
  moved.center_of_mass = motion * planned.center_of_mass;
  moved.support = planned.support.Moved(motion);
  return moved;
}

CandidateOutcome CandidateFromPlacement(const PlanningContext& context, const Placement& placement,
                                        int stone_index) {
  CandidateOutcome candidate;
  candidate.stone_index = stone_index;
  candidate.valid = true;
  candidate.restart = placement.restart;
  candidate.mesh_pose = placement.pose;
  candidate.center_of_mass = placement.pose * context.stone(stone_index).mass.center_of_mass;
  candidate.support = placement.support;
  candidate.cost = placement.cost;
  candidate.contact_count = placement.contact_count;
  candidate.robust_trials = placement.robust_trials;
  candidate.robust_passed = placement.robust_passed;
  return candidate;
}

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
  placement.robust_trials = best.robust_trials;
  placement.robust_passed = best.robust_passed;
  placement.candidates = result.summary;
  placement.time_s = result.time_s;
  placement.simulation_steps = result.simulation_steps;
  return placement;
}

int TowerRollouts(const PlanningContext& context, const StackState& base,
                  const std::vector<Placement>& placements, const std::vector<int>& stones,
                  int rollouts, unsigned long long seed, int threads) {
  std::vector<char> survived(static_cast<size_t>(std::max(rollouts, 0)), 0);
  auto rollout = [&](int r) {
    StackState stack = base;
    bool ok = true;
    for (size_t k = 0; ok && k < placements.size(); ++k) {
      // Re-anchored on where the stone below really came to rest, as the
      // twin follows a plan.
      Eigen::Isometry3d motion = Eigen::Isometry3d::Identity();
      if (k > 0) motion = stack.stones.back().mesh_pose * placements[k - 1].settled_pose.inverse();
      CandidateRandom random = CandidateRandom::FromKeys(
          {seed, 0x4011ULL, static_cast<uint64_t>(r), static_cast<uint64_t>(k)});
      PlacementTrial trial = PlaceWithError(context, stack, stones[k], motion * placements[k].pose,
                                            placements[k].support, random);
      ok = trial.survived;
      stack = RemeasureSupports(context, trial.after);
    }
    survived[static_cast<size_t>(r)] = ok;
  };
  RunParallel(rollouts, threads, rollout);
  return static_cast<int>(std::count(survived.begin(), survived.end(), 1));
}

int LastStoneFits(const PlanningContext& context, const StackState& before,
                  const CandidateOutcome& penultimate, const CandidateOutcome& last,
                  const Eigen::Isometry3d& penultimate_under_last, const LastFitOptions& options) {
  const int step = options.step;
  const unsigned long long seed = options.seed;
  const int threads = options.threads;
  const std::atomic<bool>* cancel = options.cancel;
  const int to_beat = options.to_beat;
  const PlannerParameters& p = context.parameters();
  const int sturdy = std::min(p.robust_retry_below, p.robust_trials);
  int fits = 0;
  for (int t = 0; t < p.last_fit_trials; ++t) {
    if (cancel != nullptr && cancel->load()) break;
    if (fits + (p.last_fit_trials - t) <= to_beat) break;  // cannot beat it any more
    CandidateRandom random = CandidateRandom::FromKeys(
        {seed, 0x1A57F17ULL, static_cast<uint64_t>(step),
         static_cast<uint64_t>(penultimate.stone_index), static_cast<uint64_t>(penultimate.restart),
         static_cast<uint64_t>(t)});
    PlacementTrial trial = PlaceWithError(context, before, penultimate.stone_index,
                                          penultimate.mesh_pose, penultimate.support, random);
    if (!trial.survived) continue;  // the penultimate stone itself did not stay
    trial.after = RemeasureSupports(context, trial.after);
    const unsigned long long trial_seed = random.NextBits();
    // First the planned last pose, carried with the stone below as the twin
    // follows a plan; only when it fails there, a search of its own.
    if (last.valid) {
      const CandidateOutcome moved =
          Reanchored(last, penultimate_under_last, trial.after.stones.back().mesh_pose);
      if (VerifyPlacement(context, trial.after, moved, nullptr, nullptr) &&
          (p.robust_trials == 0 ||
           CountSurvivals(context, trial.after, moved, step + 1, trial_seed, threads) >= sturdy)) {
        ++fits;
        continue;
      }
    }
    StepSearchOptions as_last;
    as_last.step = step + 1;
    as_last.seed = trial_seed;
    as_last.threads = threads;
    as_last.final_stone = true;
    as_last.cancel = cancel;
    const PlacementSearchResult searched =
        SearchNextPlacement(context, trial.after, {last.stone_index}, as_last);
    if (searched.found && searched.best.robust_passed >= sturdy) ++fits;
  }
  return fits;
}

void CheckTowerCount(int count, size_t pool_size) {
  if (count < 1) {
    throw InputError("count " + std::to_string(count) + ": must be at least 1");
  }
  if (count > static_cast<int>(pool_size)) {
    throw InputError("count " + std::to_string(count) + ": larger than the pool of " +
                     std::to_string(pool_size) + " stones");
  }
}

Plan PlanTower(const std::vector<const stones::Stone*>& pool, const TowerRequest& request,
               const StepObserver& observer) {
  CheckTowerCount(request.count, pool.size());
  PlanningContext context(pool, request.parameters);
  context.set_placeable(request.placeable);
  return PlanTowerWith(context, pool, request, observer);
}

Plan PlanTowerWith(const PlanningContext& context, const std::vector<const stones::Stone*>& pool,
                   const TowerRequest& request, const StepObserver& observer) {
  std::vector<int> all;
  for (int i = 0; i < static_cast<int>(pool.size()); ++i) all.push_back(i);
  Plan plan = PlanTowerOn(context, pool, request, StackState{}, all, observer);
  if (request.evaluate_stability && !plan.placements.empty()) {
    analysis::RecordVerdicts(analysis::JudgeTower(context, StackFromPlan(plan, pool)), plan);
  }
  return plan;
}

namespace {

// One level of the depth-first tower search: the stack it builds on, the
// stones given up there, and the choice made.
struct Level {
  StackState before;             // the stack this level builds on
  std::vector<int> excluded;     // stones given up at this level
  Placement placement;           // the chosen one
  PlacementSearchResult result;  // the search that chose it; .settled: the stack with it
  int stone = -1;
  int round = 0;  // fresh random draws tried on this stack
  // The most robust fragile choice of its rounds so far (robust_retry_below).
  PlacementSearchResult fragile;
  int last_fit_rounds = 0;  // searched again for the last stone's sake (last_fit_trials)
};

// PlanTowerOn's search. Depth-first over the steps: each level takes the
// best stone that stands; when a level finds no feasible pose, the level
// below it gives up its stone (the stone, not just the pose: its other
// poses rank lower for the same reasons) and searches again among the
// rest. The greedy paper loop is the first branch of this search;
// `max_searches_per_stone` bounds it. When a whole search (an attempt) ends
// without a tower, it starts over from the base with a fresh seed, up to
// `tower_restarts` times: which base poses lead to a tower is a lottery
// with a heavy tail, and a fresh start escapes a hopeless first choice
// sooner than backing up to it does. With tower_candidates > 1, complete
// towers are compared by open-loop rollouts with the robot's error
// (TowerRollouts), each comparison costing a fresh start of its own.
//
// The attempts share the deepest tower found and the comparison; one
// attempt has its levels, its searches and its best ending (last_fit_trials).
class TowerSearch {
 public:
  TowerSearch(const PlanningContext& context, const std::vector<const stones::Stone*>& pool,
              const TowerRequest& request, const StackState& base,
              const std::vector<int>& available, const StepObserver& observer, Plan& plan)
      : context_(context),
        pool_(pool),
        request_(request),
        base_(base),
        all_(available),
        observer_(observer),
        plan_(plan),
        parameters_(context.parameters()),
        first_step_(static_cast<int>(base.stones.size())),
        compare_(parameters_.tower_candidates > 1 && parameters_.tower_rollouts > 0) {}

  void Run() {
    const int attempts =
        1 + parameters_.tower_restarts + (compare_ ? parameters_.tower_candidates - 1 : 0);
    for (int attempt = 0; attempt < attempts && !cancelled_; ++attempt) {
      if (RunAttempt(attempt)) break;
      if (!cancelled_ && attempt + 1 < attempts) ++plan_.tower_restarts;
    }
  }

  // The tower to report: the complete one chosen, else the deepest path.
  const std::vector<Level>& deepest() const { return deepest_; }
  int failed_step() const { return failed_step_; }
  bool cancelled() const { return cancelled_; }

 private:
  enum class Flow { kContinue, kStop, kComplete };

  // One depth-first search from the base; true when it ends with the tower.
  bool RunAttempt(int attempt) {
    attempt_ = attempt;
    attempt_seed_ = AttemptSeed(request_.seed, attempt);
    levels_.assign(1, Level{});
    levels_.back().before = base_;
    searches_ = 0;
    best_ending_.clear();
    best_ending_fits_ = -1;
    Flow flow = Flow::kContinue;
    while (flow == Flow::kContinue) flow = Step();
    return flow == Flow::kComplete;
  }

  // One search of the top level and what follows from it.
  Flow Step() {
    const int level_index = static_cast<int>(levels_.size()) - 1;
    const int step = first_step_ + level_index;
    Level& level = levels_.back();
    const std::vector<int> available = AvailableAt(level);
    PlacementSearchResult result = Search(level, available, step, level_index);
    if (SearchAgainForRobustness(level, result)) return Flow::kContinue;
    if (result.cancelled) {
      if (best_survived_ < 0 && levels_.size() - 1 > deepest_.size())
        deepest_.assign(levels_.begin(), levels_.end() - 1);
      cancelled_ = true;
      return Flow::kStop;
    }
    // A search after a complete tower (the penultimate step again, for the
    // last stone's sake) found nothing: the best complete tower stands.
    const bool finish = !result.found && !best_ending_.empty();
    if (finish) levels_ = best_ending_;  // `level` is not used below
    if (!result.found && !finish) return AfterNoPose(level, available, step, level_index, result);
    if (!finish) {
      Accept(level, result, step);
      if (level_index + 1 == request_.count && level_index >= 1 &&
          parameters_.last_fit_trials > 0 && SearchPenultimateAgain(level_index, step))
        return Flow::kContinue;
    }
    if (finish || level_index + 1 == request_.count)
      return FinishTower() ? Flow::kComplete : Flow::kStop;
    levels_.push_back(Level{});
    levels_.back().before = levels_[levels_.size() - 2].result.settled;
    return Flow::kContinue;
  }

  // The stones `level` may take: not below it, not given up at it.
  std::vector<int> AvailableAt(const Level& level) const {
    std::vector<int> available;
    for (int i : all_) {
      bool used =
          std::find(level.excluded.begin(), level.excluded.end(), i) != level.excluded.end();
      for (size_t k = 0; k + 1 < levels_.size(); ++k) used = used || levels_[k].stone == i;
      if (!used) available.push_back(i);
    }
    return available;
  }

  PlacementSearchResult Search(const Level& level, const std::vector<int>& available, int step,
                               int level_index) {
    PlacementSearchResult result;
    if (!available.empty()) {
      // Round 0 draws from the attempt's seed; a retry on the same stack
      // from a seed mixed with its round number (new initial poses).
      const unsigned long long seed = RoundSeed(attempt_seed_, level.round);
      StepSearchOptions options;
      options.step = step;
      options.seed = seed;
      options.threads = request_.threads;
      options.final_stone = level_index + 1 == request_.count;
      options.cancel = request_.cancel;
      result = SearchNextPlacement(context_, level.before, available, options);
      ++searches_;
    }
    result.tower_attempt = attempt_;
    return result;
  }

  // A choice that survives fewer than robust_retry_below of its placements
  // with the robot's error is searched again with fresh draws (up to
  // retry_rounds); the most robust of the rounds is taken (into `result`).
  // True: search again.
  bool SearchAgainForRobustness(Level& level, PlacementSearchResult& result) {
    if (parameters_.robust_trials <= 0 || result.cancelled) return false;
    const bool fragile = result.found && result.best.robust_passed < parameters_.robust_retry_below;
    if (fragile &&
        (!level.fragile.found || result.best.robust_passed > level.fragile.best.robust_passed)) {
      level.fragile = result;
    }
    if (!fragile && !(!result.found && level.fragile.found)) return false;
    if (level.round < parameters_.retry_rounds) {
      // These retries look for a sturdier pose, not for any pose: they do
      // not use up the bound that backing up needs.
      ++level.round;
      --searches_;
      return true;
    }
    result = level.fragile;
    return false;
  }

  // No feasible pose at `step`: the same stack with new draws, or back up
  // one level (its stone given up), or stop at the bound or the base.
  Flow AfterNoPose(Level& level, const std::vector<int>& available, int step, int level_index,
                   const PlacementSearchResult& result) {
    if (best_survived_ < 0 && (levels_.size() - 1 > deepest_.size() ||
                               (levels_.size() - 1 == deepest_.size() && failed_step_ < 0))) {
      deepest_.assign(levels_.begin(), levels_.end() - 1);
      failed_step_ = step;
    }
    if (observer_) observer_(StepEvent{StepEvent::Kind::kNoPose, step, nullptr, result});
    if (searches_ >= parameters_.max_searches_per_stone * request_.count) return Flow::kStop;
    if (!available.empty() && level.round < parameters_.retry_rounds) {
      ++level.round;  // the same stack once more, new draws
      return Flow::kContinue;
    }
    if (level_index == 0) return Flow::kStop;
    levels_.pop_back();
    ++plan_.backtracks;
    levels_.back().excluded.push_back(levels_.back().stone);
    levels_.back().fragile = PlacementSearchResult{};  // its stone is given up
    return Flow::kContinue;
  }

  void Accept(Level& level, const PlacementSearchResult& result, int step) {
    Placement placement = PlacementFromSearch(result, level.before, pool_, step);
    level.stone = result.best.stone_index;
    level.result = result;
    placement.settled_pose = result.settled.stones.back().mesh_pose;
    level.placement = placement;
    if (observer_) observer_(StepEvent{StepEvent::Kind::kPlaced, step, &placement, result});
  }

  // last_fit_trials: does the last stone still fit where the robot really
  // leaves the penultimate one? Keeps the complete tower whose last stone
  // fitted most often; true when the penultimate step is to be searched
  // again with fresh draws (up to last_fit_rounds).
  bool SearchPenultimateAgain(int level_index, int step) {
    Level& level = levels_.back();
    Level& penultimate = levels_[static_cast<size_t>(level_index - 1)];
    LastFitOptions options;
    options.step = step - 1;
    options.seed = attempt_seed_;
    options.threads = request_.threads;
    options.cancel = request_.cancel;
    options.to_beat = best_ending_fits_;
    const int fits =
        LastStoneFits(context_, penultimate.before, penultimate.result.best, level.result.best,
                      level.before.stones.back().mesh_pose, options);
    penultimate.placement.last_fit_trials = parameters_.last_fit_trials;
    penultimate.placement.last_fit_passed = fits;
    const bool best_so_far = fits > best_ending_fits_;
    if (best_so_far) {
      best_ending_ = levels_;
      best_ending_fits_ = fits;
    }
    if (fits < parameters_.last_fit_trials &&
        penultimate.last_fit_rounds < parameters_.last_fit_rounds &&
        !(request_.cancel != nullptr && request_.cancel->load())) {
      // These rounds look for a sturdier ending, not for any tower, so
      // they do not use up the backtracking bound.
      ++penultimate.last_fit_rounds;
      ++penultimate.round;
      penultimate.fragile = PlacementSearchResult{};
      searches_ -= 2;
      levels_.pop_back();
      return true;
    }
    if (!best_so_far) levels_ = best_ending_;
    return false;
  }

  // A complete tower: the tower, or (comparing) the one of the towers so
  // far that survives the most rollouts. True: no more attempts needed.
  bool FinishTower() {
    if (!compare_) {
      deepest_ = levels_;
      failed_step_ = -1;
      return true;
    }
    std::vector<Placement> placements;
    std::vector<int> stones;
    for (const Level& l : levels_) {
      placements.push_back(l.placement);
      stones.push_back(l.stone);
    }
    const int survived = TowerRollouts(context_, base_, placements, stones,
                                       parameters_.tower_rollouts, attempt_seed_, request_.threads);
    ++towers_;
    if (survived > best_survived_) {
      best_survived_ = survived;
      deepest_ = levels_;
      failed_step_ = -1;
      plan_.rollouts = parameters_.tower_rollouts;
      plan_.rollouts_survived = survived;
    }
    return survived == parameters_.tower_rollouts || towers_ >= parameters_.tower_candidates;
  }

  const PlanningContext& context_;
  const std::vector<const stones::Stone*>& pool_;
  const TowerRequest& request_;
  const StackState& base_;
  const std::vector<int>& all_;
  const StepObserver& observer_;
  Plan& plan_;
  const PlannerParameters& parameters_;
  const int first_step_;
  const bool compare_;
  // Shared by the attempts.
  std::vector<Level> deepest_;  // the longest path found, reported if none completes
  int failed_step_ = -1;
  bool cancelled_ = false;
  int towers_ = 0;
  int best_survived_ = -1;
  // The attempt under way.
  int attempt_ = 0;
  unsigned long long attempt_seed_ = 0;
  std::vector<Level> levels_;
  int searches_ = 0;
  std::vector<Level>
      best_ending_;  // last_fit_trials: the complete tower whose last stone fitted most often
  int best_ending_fits_ = -1;
};

}  // namespace

Plan PlanTowerOn(const PlanningContext& context, const std::vector<const stones::Stone*>& pool,
                 const TowerRequest& request, const StackState& base,
                 const std::vector<int>& available_stones, const StepObserver& observer,
                 PlacementSearchResult* first_search) {
  Plan plan = StartPlan(context, pool, request);
  plan.requested_count = request.count;
  TowerSearch search(context, pool, request, base, available_stones, observer, plan);
  search.Run();

  const std::vector<Level>& tower = search.deepest();
  StackState stack = base;
  if (!tower.empty()) stack = tower.back().result.settled;
  for (size_t i = 0; i < tower.size(); ++i) {
    Placement placement = tower[i].placement;
    // Earlier stones may have shifted while later ones settled: keep their records current.
    placement.settled_pose = stack.stones[base.stones.size() + i].mesh_pose;
    plan.placements.push_back(placement);
  }
  if (search.failed_step() >= 0)
    plan.outcome = "no feasible pose at step " + std::to_string(search.failed_step());
  if (search.cancelled()) plan.outcome = "cancelled";
  if (first_search != nullptr && !tower.empty()) *first_search = tower.front().result;
  return plan;
}

StackState StackOfPlacements(const std::vector<Placement>& placements,
                             const std::vector<const stones::Stone*>& pool,
                             std::vector<std::string>* missing) {
  std::map<std::string, int> index_of;
  for (size_t i = 0; i < pool.size(); ++i) index_of.emplace(pool[i]->id, static_cast<int>(i));
  StackState stack;
  std::map<std::string, int> level_of;  // stone id -> its index in `stack`
  for (const Placement& p : placements) {
    const auto it = index_of.find(p.stone_id);
    if (it == index_of.end()) {
      if (missing == nullptr)
        throw InputError("plan: stone '" + p.stone_id + "' is not in the pool");
      missing->push_back(p.stone_id);
      continue;
    }
    // A structure's stone bears on what its rests_on names; one whose
    // support is not in the stack (left out above) bears on what remains.
    std::vector<int> rests_on;
    for (const std::string& id : p.rests_on) {
      if (id == "ground") {
        rests_on.push_back(physics::kGround);
      } else if (const auto below = level_of.find(id); below != level_of.end()) {
        rests_on.push_back(below->second);
      } else if (missing == nullptr) {
        throw InputError("plan: stone '" + p.stone_id + "' rests on '" + id +
                         "', which is not placed before it");
      }
    }
    std::sort(rests_on.begin(), rests_on.end());
    level_of[p.stone_id] = static_cast<int>(stack.stones.size());
    stack.stones.push_back(StackStone{it->second, p.settled_pose, p.support, rests_on});
  }
  return stack;
}

double TopOfPlacement(const std::vector<const stones::Stone*>& pool, const Placement& placement) {
  double top = 0.0;
  for (const stones::Stone* stone : pool) {
    if (stone->id != placement.stone_id) continue;
    for (const auto& part : stone->collision_parts)
      for (const auto& p : part.points) top = std::max(top, (placement.settled_pose * p).z());
  }
  return top;
}

StackState StackFromPlan(const Plan& plan, const std::vector<const stones::Stone*>& pool) {
  return StackOfPlacements(plan.placements, pool);
}

}  // namespace cairn::planning
