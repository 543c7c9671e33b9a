#include "engine/execution/executor.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>

#include "engine/core/error.h"
#include "engine/core/json_text.h"
#include "engine/execution/pose_noise.h"
#include "engine/execution/reality_world.h"
#include "engine/planning/random.h"
#include "engine/planning/tower_planner.h"
#include "engine/stones/stone.h"

namespace cairn::execution {
namespace {

using Clock = std::chrono::steady_clock;
using nlohmann::json;

double Seconds(Clock::time_point from) {
  return std::chrono::duration<double>(Clock::now() - from).count();
}

constexpr const char* kStateNames[] = {"pending", "awaiting_approval", "approved",  "picking",
                                       "moving",  "placing",           "releasing", "measuring",
                                       "placed",  "rejected",          "failed",    "stopped"};

// Where a placement that was in flight when the process ended (or stopped)
// is taken up again.
struct Interrupted {
  int step = 0;
  int stone = -1;
  Eigen::Isometry3d target = Eigen::Isometry3d::Identity();
};

std::string PoseText(const Eigen::Isometry3d& pose) {
  const Eigen::Quaterniond q(pose.rotation());
  char text[160];
  std::snprintf(text, sizeof text, "%.6f %.6f %.6f %.6f %.6f %.6f %.6f;", pose.translation().x(),
                pose.translation().y(), pose.translation().z(), q.w(), q.x(), q.y(), q.z());
  return text;
}

}  // namespace

const char* ToString(PlacementState state) {
  return kStateNames[static_cast<int>(state)];
}

PlacementState PlacementStateFromString(const std::string& text, const std::string& source) {
  for (int i = 0; i < static_cast<int>(std::size(kStateNames)); ++i) {
    if (text == kStateNames[i]) return static_cast<PlacementState>(i);
  }
  throw InputError(source + ": unknown placement state '" + text + "'");
}

bool InFlight(PlacementState state) {
  return state >= PlacementState::kApproved && state <= PlacementState::kMeasuring;
}

std::uint64_t StreamSeed(unsigned long long seed, int run, ExecutionStream stream, int step) {
  return planning::CandidateRandom::FromKeys({seed, static_cast<std::uint64_t>(run),
                                              static_cast<std::uint64_t>(stream),
                                              static_cast<std::uint64_t>(step)})
      .NextBits();
}

Approval ApprovalOf(const ApprovalRequest& request, std::string operator_name, std::string face) {
  return Approval{request.step, request.plan_revision, request.state_hash, std::move(operator_name),
                  std::move(face)};
}

RejectChoice RejectChoiceFromString(const std::string& text) {
  if (text == "skip") return RejectChoice::kSkip;
  if (text == "replan") return RejectChoice::kReplanWithout;
  if (text == "stop") return RejectChoice::kStop;
  throw InputError("reject choice '" + text + "': must be skip, replan or stop");
}

// ---- judges ----

MeasuredJudge::MeasuredJudge(std::vector<const stones::Stone*> stones, SuccessTolerance tolerance)
    : stones_(std::move(stones)), tolerance_(tolerance) {}

void MeasuredJudge::BeforePlacement(int, const std::vector<int>& stack,
                                    const std::vector<Eigen::Isometry3d>& measured) {
  stack_before_.clear();
  for (int index : stack) stack_before_.push_back(measured.at(static_cast<size_t>(index)));
}

void MeasuredJudge::Judge(int stone, const std::vector<int>& stack, const MeasuredScene& after,
                          StepRecord& s) {
  const stones::Stone& placed = *stones_.at(static_cast<size_t>(stone));
  const MeasuredStone& seen = after.stones.at(static_cast<size_t>(stone));
  char why[160] = "";
  if (!seen.found) {
    s.failure = "the sensor did not find the stone after placing it";
    s.success = false;
    return;
  }
  const Eigen::Vector3d com = seen.mesh_pose * placed.mass.center_of_mass;
  s.placed_displacement = (com - s.target * placed.mass.center_of_mass).norm();
  s.placed_rotation = RotationDifference(seen.mesh_pose, s.target);
  for (size_t k = 0; k < stack.size() && k < stack_before_.size(); ++k) {
    const int index = stack[k];
    const MeasuredStone& below = after.stones.at(static_cast<size_t>(index));
    if (!below.found) continue;
    const Eigen::Vector3d c = stones_.at(static_cast<size_t>(index))->mass.center_of_mass;
    s.stack_displacement =
        std::max(s.stack_displacement, (below.mesh_pose * c - stack_before_[k] * c).norm());
    s.stack_rotation =
        std::max(s.stack_rotation, RotationDifference(below.mesh_pose, stack_before_[k]));
  }
  const SuccessTolerance& tol = tolerance_;
  if (s.stack_displacement > tol.stack_displacement || s.stack_rotation > tol.stack_rotation) {
    std::snprintf(why, sizeof why, "the measured stack moved %.1f mm / %.1f deg",
                  s.stack_displacement * 1e3, s.stack_rotation * 180.0 / M_PI);
  } else if (s.placed_displacement > tol.placed_displacement ||
             s.placed_rotation > tol.placed_rotation) {
    std::snprintf(why, sizeof why, "the stone was measured %.1f mm / %.1f deg from its target",
                  s.placed_displacement * 1e3, s.placed_rotation * 180.0 / M_PI);
  }
  s.failure = why;
  s.success = s.failure.empty();
}

TruthJudge::TruthJudge(const RealityWorld& reality, SuccessTolerance tolerance)
    : reality_(reality), tolerance_(tolerance) {}

void TruthJudge::BeforePlacement(int, const std::vector<int>& stack,
                                 const std::vector<Eigen::Isometry3d>&) {
  stack_ = stack;
  com_before_.clear();
  pose_before_.clear();
  for (int index : stack) {
    com_before_.push_back(reality_.TrueCenterOfMass(index));
    pose_before_.push_back(reality_.TrueMeshPose(index));
  }
}

void TruthJudge::AfterRelease(int stone) {
  com_settled_.clear();
  for (int index : stack_) com_settled_.push_back(reality_.TrueCenterOfMass(index));
  placed_settled_ = reality_.TrueCenterOfMass(stone);
}

void TruthJudge::Judge(int stone, const std::vector<int>& stack, const MeasuredScene&,
                       StepRecord& s) {
  const SuccessTolerance& tol = tolerance_;
  const stones::Stone& placed = reality_.stone(stone);
  // The target of the true mesh-file frame (the planner's frame of an
  // estimated stone is the estimate's).
  const Eigen::Isometry3d target = s.target * reality_.PlannerFrame(stone);
  const Eigen::Vector3d planned_com = target * placed.mass.center_of_mass;
  s.true_pose = reality_.TrueMeshPose(stone);
  s.placed_displacement = (reality_.TrueCenterOfMass(stone) - planned_com).norm();
  s.placed_rotation = RotationDifference(s.true_pose, target);
  s.creep = (reality_.TrueCenterOfMass(stone) - placed_settled_).norm();
  for (size_t k = 0; k < stack.size(); ++k) {
    const int index = stack[k];
    s.stack_displacement =
        std::max(s.stack_displacement, (reality_.TrueCenterOfMass(index) - com_before_[k]).norm());
    s.stack_rotation = std::max(s.stack_rotation,
                                RotationDifference(reality_.TrueMeshPose(index), pose_before_[k]));
    s.creep = std::max(s.creep, (reality_.TrueCenterOfMass(index) - com_settled_[k]).norm());
  }
  const std::vector<int> touching = reality_.Touching(stone);
  const bool on_table =
      std::find(touching.begin(), touching.end(), physics::kGround) != touching.end();
  bool touches_off_stack = false;
  for (int other : touching) {
    if (other < 0 || other == stone) continue;
    touches_off_stack =
        touches_off_stack || std::find(stack.begin(), stack.end(), other) == stack.end();
  }
  char why[160] = "";
  if (touches_off_stack) {
    std::snprintf(why, sizeof why, "the stone rests against a stone off the stack");
  } else if (s.step > 0 && on_table) {
    std::snprintf(why, sizeof why, "the stone fell to the table");
  } else if (s.stack_displacement > tol.stack_displacement ||
             s.stack_rotation > tol.stack_rotation) {
    std::snprintf(why, sizeof why, "the stack moved %.1f mm / %.1f deg", s.stack_displacement * 1e3,
                  s.stack_rotation * 180.0 / M_PI);
  } else if (s.placed_displacement > tol.placed_displacement ||
             s.placed_rotation > tol.placed_rotation) {
    std::snprintf(why, sizeof why, "the stone slid %.1f mm / turned %.1f deg from its target",
                  s.placed_displacement * 1e3, s.placed_rotation * 180.0 / M_PI);
  } else if (s.creep > tol.creep_displacement) {
    std::snprintf(why, sizeof why, "the tower still moves (%.1f mm in %.1f s)", s.creep * 1e3,
                  tol.hold_time);
  }
  s.failure = why;
  s.success = s.failure.empty();
  // At the centre of mass: a scanned mesh's origin can lie far outside
  // the stone, where a fraction of a degree is millimetres.
  const Eigen::Vector3d c = placed.mass.center_of_mass;
  s.measurement_position_error = (s.measured_pose * c - s.true_pose * c).norm();
  s.measurement_rotation_error = RotationDifference(s.measured_pose, s.true_pose);
}

// ---- the executor ----

struct Executor::Impl {
  enum class Phase { kMeasureTable, kChoose, kAwaiting, kApproved, kStopped, kFinished };

  Impl(std::vector<const stones::Stone*> stones_in, const ExecutionSettings& settings_in,
       RobotDriver& driver_in, MeasureCell measure_in, PlacementJudge& judge_in,
       unsigned long long seed_in, int run_in, JournalWriter* journal_in,
       ExecutorObservers observers_in)
      : stones(std::move(stones_in)),
        settings(settings_in),
        driver(driver_in),
        measure(std::move(measure_in)),
        judge(judge_in),
        seed(seed_in),
        run(run_in),
        journal(journal_in),
        observers(std::move(observers_in)),
        context(stones, settings.planner),
        planner_seed(StreamSeed(seed, run, ExecutionStream::kPlanner)),
        n(static_cast<int>(stones.size())),
        belief(static_cast<size_t>(n), Eigen::Isometry3d::Identity()),
        known(static_cast<size_t>(n), false),
        placed(static_cast<size_t>(n), false) {}

  std::vector<const stones::Stone*> stones;
  ExecutionSettings settings;
  RobotDriver& driver;
  MeasureCell measure;
  PlacementJudge& judge;
  unsigned long long seed;
  int run;
  JournalWriter* journal;
  ExecutorObservers observers;
  const planning::PlanningContext context;
  const unsigned long long planner_seed;
  const int n;

  // What the executor believes, built from measurements only. Before the
  // first one nothing is known: a stone the sensor misses on the table is
  // not available to the planner.
  std::vector<Eigen::Isometry3d> belief;
  std::vector<bool> known;
  std::vector<BelievedStackStone> stack;
  std::vector<bool> placed;
  // The tower plan being followed; its placement k is for step tower_base + k.
  planning::Plan tower;
  int tower_base = 0;
  std::string plan_revision = Fingerprint("no plan");

  RunRecord record;
  Phase phase = Phase::kMeasureTable;
  StepRecord current;  // the placement being decided on or executed
  planning::CandidateOutcome chosen;
  ApprovalRequest request;
  Clock::time_point step_started;
  std::set<int> skipped;                   // left out of this step by the operator
  std::set<int> excluded;                  // left out of the rest of the execution
  std::optional<Interrupted> interrupted;  // to reconcile at the next measurement
  int remeasures = 0;                      // measurements of the cell outside a placement
  bool journal_replayed = false;
  bool reconnect = false;  // resumed: reconnect a robot that lost its connection
  std::atomic<bool> stop_requested{false};

  int step() const { return record.stacked; }

  void Journal(json entry) {
    if (journal != nullptr) journal->Append(std::move(entry));
  }
  void Transition(PlacementState state, json extra = json::object()) {
    current.state = state;
    extra["event"] = "transition";
    extra["step"] = current.step;
    extra["stone"] = current.stone_id;
    extra["stone_index"] = chosen.stone_index;
    extra["state"] = ToString(state);
    Journal(std::move(extra));
    if (observers.transition) observers.transition(current);
  }
  void Report() {
    if (observers.progress) observers.progress(record);
  }

  void SetPlan(const planning::Plan& plan, int base) {
    tower = plan;
    tower_base = base;
    plan_revision = Fingerprint(planning::PlanToJson(tower).dump() + "@" + std::to_string(base));
    Journal(json{{"event", "plan"},
                 {"revision", plan_revision},
                 {"base_step", base},
                 {"plan", planning::PlanToJson(tower)}});
  }

  void Absorb(const MeasuredScene& scene) {
    for (const MeasuredStone& s : scene.stones) {
      if (!s.found) continue;
      belief[static_cast<size_t>(s.index)] = s.mesh_pose;
      known[static_cast<size_t>(s.index)] = true;
    }
    for (BelievedStackStone& b : stack)
      b.measured_mesh_pose = belief[static_cast<size_t>(b.pool_index)];
  }

  std::string StateHash() const {
    std::string text;
    for (int i = 0; i < n; ++i) {
      text += known[static_cast<size_t>(i)] ? PoseText(belief[static_cast<size_t>(i)]) : "?;";
    }
    for (const BelievedStackStone& b : stack) text += std::to_string(b.pool_index) + ",";
    return Fingerprint(text);
  }

  std::vector<int> StackIndices() const {
    std::vector<int> indices;
    for (const BelievedStackStone& b : stack) indices.push_back(b.pool_index);
    return indices;
  }

  void Finish(const std::string& outcome) {
    if (!outcome.empty()) record.outcome = outcome;
    phase = Phase::kFinished;
    Journal(json{{"event", "finished"}, {"outcome", record.outcome}, {"stacked", record.stacked}});
  }

  // Why `scene` cannot be used: it has no frame, or misses a stone of
  // `must_see`. Empty when it can.
  std::string Unusable(const MeasuredScene& scene, const std::vector<int>& must_see) const {
    if (!scene.failure.empty()) return scene.failure;
    std::string unseen;
    for (int index : must_see) {
      if (scene.stones.at(static_cast<size_t>(index)).found) continue;
      unseen += (unseen.empty() ? "" : ", ") + stones[static_cast<size_t>(index)]->id;
    }
    return unseen.empty() ? "" : unseen + " not seen";
  }
  struct UsableScene {
    MeasuredScene scene;  // the last measurement taken
    std::string refused;  // why it cannot be used; empty: it can
    double time_s = 0.0;  // all the attempts together
  };
  // Measures the cell until a measurement can be used, at most
  // 1 + measurement_retries times (attempt a with seed_of(a)); each refused
  // one is journalled.
  UsableScene MeasureUsable(const std::vector<int>& must_see,
                            const std::function<std::uint64_t(int)>& seed_of, int step_of) {
    UsableScene usable;
    const int attempts = 1 + std::max(0, settings.measurement_retries);
    for (int attempt = 0; attempt < attempts; ++attempt) {
      usable.scene = measure(belief, seed_of(attempt));
      usable.time_s += usable.scene.time_s;
      usable.refused = Unusable(usable.scene, must_see);
      if (usable.refused.empty()) break;
      Journal(json{{"event", "measurement_refused"},
                   {"step", step_of},
                   {"attempt", attempt + 1},
                   {"of", attempts},
                   {"reason", usable.refused}});
    }
    return usable;
  }
  // The sensor could not judge: the execution stops for the operator.
  std::string SensorStop(const UsableScene& usable) const {
    return "the sensor: " + usable.refused + " (" +
           std::to_string(1 + std::max(0, settings.measurement_retries)) +
           " measurements); check the camera and the cell, then resume";
  }

  bool Choose();
  void AskApproval();
  void Execute();
  bool MeasureAndJudge(int stone, const std::vector<int>& stack_before);
  void Reconcile(const MeasuredScene& scene);
};

// Chooses the next placement on the measured stack. Returns false when there
// is none (the execution ends).
bool Executor::Impl::Choose() {
  step_started = Clock::now();
  const int step = this->step();
  StepRecord s;
  s.step = step;
  std::vector<int> available;
  for (int i = 0; i < n; ++i) {
    if (!placed[static_cast<size_t>(i)] && known[static_cast<size_t>(i)] && !skipped.count(i) &&
        !excluded.count(i))
      available.push_back(i);
  }
  s.available = static_cast<int>(available.size());

  // Plan on the measured stack. The support polygons measured again at the
  // measured poses: carried rigidly from the plan, a polygon of a stone that
  // came to rest a few millimetres off on the one below marks where it does
  // not bear, and the next stone's load check rejects poses that stand.
  const planning::StackState planner_stack =
      planning::RemeasureSupports(context, BeliefStack(stack));
  if (observers.planner_input) observers.planner_input(step, planner_stack);
  planning::PlacementSearchResult search;
  planning::CandidateOutcome best;
  bool have_candidate = false;
  // The robot's own answer for a candidate, in the measured cell.
  PlaceableCheck placeable;
  std::string unreachable_reason;  // the robot's first refusal
  if (settings.check_reach) {
    placeable = [&](const planning::CandidateOutcome& candidate) {
      return driver.CanPlace(candidate.stone_index, candidate.mesh_pose, belief, placed);
    };
  }
  // Follow the plan: its next placement, moved with the stone below from
  // where the plan put it to where it was measured, if it stands there in
  // the model.
  const int k = step - tower_base;
  if (settings.follow_plan && k >= 0 && k < static_cast<int>(tower.placements.size())) {
    const planning::Placement& next = tower.placements[static_cast<size_t>(k)];
    int index = -1;
    for (int i : available) {
      if (stones[static_cast<size_t>(i)]->id == next.stone_id) index = i;
    }
    if (index >= 0) {
      planning::CandidateOutcome planned = planning::CandidateFromPlacement(context, next, index);
      if (k > 0 && !stack.empty()) {
        planned =
            planning::Reanchored(planned, tower.placements[static_cast<size_t>(k - 1)].settled_pose,
                                 stack.back().measured_mesh_pose);
      }
      planning::PlacementSearchResult from_plan;
      from_plan.found = true;
      from_plan.best = planned;
      from_plan.candidates = {planned};
      from_plan.summary = next.candidates;
      const VerifiedChoice choice = ChooseVerifiedPlacement(context, planner_stack, from_plan,
                                                            settings.verification, placeable);
      s.verification_checked += choice.checked;
      s.verification_rejected += choice.rejected;
      s.unreachable += choice.unplaceable;
      if (choice.verified) {
        search = from_plan;
        best = planned;
        have_candidate = true;
        s.verified = true;
        s.followed_plan = true;
      }
    }
  }
  // Look ahead (or plan again): the first placement of a whole plan of the
  // remaining tower (a greedy choice can leave a top nothing rests on). Its
  // search is the first round's; later rounds search its stone again.
  planning::PlacementSearchResult ahead_search;
  bool have_ahead = false;
  // Following a plan, its failure is planned again down to the last stone
  // (with the tower search's retries); looking ahead needs a choice of stones.
  if (!have_candidate && !available.empty() &&
      (settings.follow_plan ||
       (settings.lookahead && available.size() > 1 && step + 1 < settings.count))) {
    planning::TowerRequest rest;
    rest.count = std::min(settings.count - step, static_cast<int>(available.size()));
    rest.seed = planner_seed;
    rest.threads = settings.threads;
    rest.parameters = context.parameters();
    rest.record_timing = false;
    rest.evaluate_stability = false;
    const planning::Plan ahead =
        planning::PlanTowerOn(context, stones, rest, planner_stack, available, {}, &ahead_search);
    if (settings.follow_plan) {
      s.replanned = true;
      SetPlan(ahead, step);
    }
    if (!ahead.placements.empty()) {
      have_ahead = true;
      available = {ahead_search.best.stone_index};
    }
  }
  for (int round = 0; !have_candidate && !available.empty() && round <= settings.replan_rounds;
       ++round) {
    // The planner's draws depend on (seed, step, stone, restart): a new seed, new draws.
    planning::StepSearchOptions options;
    options.step = step;
    options.seed = planning::RoundSeed(planner_seed, round);
    options.threads = settings.threads;
    options.final_stone = step + 1 == settings.count;
    const planning::PlacementSearchResult attempt =
        round == 0 && have_ahead
            ? ahead_search
            : planning::SearchNextPlacement(context, planner_stack, available, options);
    ++s.search_rounds;
    if (!attempt.found) {
      if (!have_candidate) search = attempt;
      continue;
    }
    if (!settings.verify_placements) {
      search = attempt;
      best = attempt.best;
      have_candidate = true;
      break;
    }
    const VerifiedChoice choice =
        ChooseVerifiedPlacement(context, planner_stack, attempt, settings.verification, placeable);
    s.verification_checked += choice.checked;
    s.verification_rejected += choice.rejected;
    s.unreachable += choice.unplaceable;
    if (unreachable_reason.empty()) unreachable_reason = choice.unplaceable_reason;
    if (!choice.verified && placeable) {
      // Not even the fallback can the robot place: search again without
      // its stone (a stone lying where no grasp reaches it).
      const std::string why = placeable(choice.chosen);
      if (!why.empty()) {
        if (unreachable_reason.empty()) unreachable_reason = why;
        if (!have_candidate) search = attempt;
        available.erase(std::remove(available.begin(), available.end(), choice.chosen.stone_index),
                        available.end());
        continue;
      }
    }
    if (!have_candidate || choice.verified) {  // the first found is the fallback
      search = attempt;
      best = choice.chosen;
      have_candidate = true;
      s.verified = choice.verified;
    }
    if (choice.verified) break;
  }
  s.times.pose_search = Seconds(step_started);
  s.candidates = search.summary;
  if (!have_candidate) {
    if (!unreachable_reason.empty()) {
      s.failure = "no feasible pose the robot can place (" + unreachable_reason + ")";
    } else if (available.empty()) {
      s.failure = s.available == 0 && (skipped.size() + excluded.size()) > 0
                      ? "no stone left that the operator did not reject"
                      : "no stone detected on the table";
    } else {
      s.failure = "no feasible pose";
    }
    s.times.other = 0.0;
    record.steps.push_back(s);
    // The robot's refusal is the operator's to read where the run ends.
    Finish(unreachable_reason.empty() ? "no feasible pose at step " + std::to_string(step)
                                      : "no feasible pose the robot can place at step " +
                                            std::to_string(step) + " (" + unreachable_reason + ")");
    return false;
  }
  s.planned = true;
  s.stone_id = stones[static_cast<size_t>(best.stone_index)]->id;
  s.cost = best.cost;
  s.restart = best.restart;
  s.robust_trials = best.robust_trials;
  s.robust_passed = best.robust_passed;
  s.target = best.mesh_pose;
  current = s;
  chosen = best;
  return true;
}

void Executor::Impl::AskApproval() {
  ApprovalRequest r;
  r.step = current.step;
  r.stone_id = current.stone_id;
  r.stone_index = chosen.stone_index;
  r.target = chosen.mesh_pose;
  r.cost = chosen.cost;
  r.robust_trials = chosen.robust_trials;
  r.robust_passed = chosen.robust_passed;
  r.verified = current.verified;
  r.followed_plan = current.followed_plan;
  for (const BelievedStackStone& b : stack) {
    r.measured_stack.emplace_back(stones[static_cast<size_t>(b.pool_index)]->id,
                                  b.measured_mesh_pose);
  }
  r.plan_revision = plan_revision;
  r.state_hash = StateHash();
  request = r;
  phase = Phase::kAwaiting;
  Transition(PlacementState::kAwaitingApproval,
             json{{"target", planning::PoseToJson(r.target)},
                  {"support", planning::SupportToJson(chosen.support)},
                  {"cost", planning::CostToJson(r.cost)},
                  {"robust_trials", r.robust_trials},
                  {"robust_passed", r.robust_passed},
                  {"verified", r.verified},
                  {"followed_plan", r.followed_plan},
                  {"plan_revision", r.plan_revision},
                  {"state_hash", r.state_hash}});
}

// Measures the placement just released and judges it into `current`: the
// placed stone joins the believed stack at its measured pose. False when
// the execution stopped instead, because no measurement could judge it.
bool Executor::Impl::MeasureAndJudge(int stone, const std::vector<int>& stack_before) {
  StepRecord& s = current;
  // Measure again: the new stone's measured pose is the base of the next
  // step. A judge that decides by the measurement must see the stone placed
  // (a stone of the stack hidden behind it is judged by what is seen, as
  // before); a measurement that cannot be used is taken again, and the
  // execution stops when none could (resumable: the fresh measurement then
  // reconciles the placement, never repeats it).
  belief[static_cast<size_t>(stone)] = chosen.mesh_pose;  // the prior if the sensor misses it
  std::vector<int> must_see;
  if (judge.JudgesByMeasurement()) must_see.push_back(stone);
  const int retries = std::max(0, settings.measurement_retries);
  const auto seed_of = [&](int attempt) {
    return attempt == 0 ? StreamSeed(seed, run, ExecutionStream::kMeasurement, s.step + 1)
                        : StreamSeed(seed, run, ExecutionStream::kMeasurement,
                                     0x20000 + 64 * (s.step + 1) + attempt);
  };
  UsableScene usable = MeasureUsable(must_see, seed_of, s.step);
  if (!usable.refused.empty()) {
    phase = Phase::kStopped;
    s.failure = SensorStop(usable);
    Transition(PlacementState::kStopped, json{{"reason", s.failure}, {"during", "measure"}});
    return false;
  }
  s.times.detection = usable.time_s;
  const auto bookkeeping_started = Clock::now();
  placed[static_cast<size_t>(stone)] = true;
  stack.push_back(BelievedStackStone{stone, chosen.mesh_pose, chosen.mesh_pose, chosen.support});
  // What the judge reads of the placed stone: as measured (the prior where
  // the sensor missed it).
  const auto absorb = [&](const MeasuredScene& scene) {
    Absorb(scene);
    s.measured_found = scene.stones.at(static_cast<size_t>(stone)).found;
    s.measured_pose = belief[static_cast<size_t>(stone)];
  };
  absorb(usable.scene);
  StepRecord judged = s;
  judge.Judge(stone, stack_before, usable.scene, judged);
  // A failure read from one measurement is confirmed by a second before it
  // counts: an outlier (a detection snapped to the wrong place) must not
  // end an execution whose stone stands where it should.
  double confirming = 0.0;  // s the confirming measurement took
  if (!judged.success && judge.JudgesByMeasurement()) {
    const std::string first = judged.failure;
    UsableScene second = MeasureUsable(
        must_see, [&](int attempt) { return seed_of(retries + 1 + attempt); }, s.step);
    confirming = second.time_s;
    if (second.refused.empty()) {
      absorb(second.scene);
      judged = s;
      judge.Judge(stone, stack_before, second.scene, judged);
      if (judged.success) {
        Journal(json{{"event", "measurement_refused"},
                     {"step", s.step},
                     {"reason", first + ", not confirmed by a second measurement"}});
      }
    }
  }
  s = judged;
  s.times.detection += confirming;
  s.times.other = Seconds(bookkeeping_started) - confirming;
  return true;
}

// Runs the approved placement: picking → moving → placing → releasing →
// measuring → placed or failed, or stopped where a driver call was.
void Executor::Impl::Execute() {
  StepRecord& s = current;
  const int stone = chosen.stone_index;
  const std::vector<int> stack_before = StackIndices();
  judge.BeforePlacement(stone, stack_before, belief);
  const auto manipulation_started = Clock::now();
  driver.BeginPlacement(s.step, StreamSeed(seed, run, ExecutionStream::kPlacement, s.step));
  auto check = [&](const DriverResult& result, const char* what) {
    s.robot_time += result.robot_time;
    if (result.ok()) return true;
    if (result.status == DriverStatus::kStopped || stop_requested.load()) {
      phase = Phase::kStopped;
      s.failure = std::string("robot: ") + what + ": " + result.reason;
      Transition(PlacementState::kStopped, json{{"reason", result.reason}, {"during", what}});
      return false;
    }
    s.failure = std::string("robot: ") + what + ": " + result.reason;
    Transition(PlacementState::kFailed, json{{"reason", s.failure}});
    record.steps.push_back(s);
    Finish("placement failed at step " + std::to_string(s.step) + ": " + s.failure);
    return false;
  };
  if (!check(driver.PrepareScene(stone, chosen.mesh_pose, belief, placed), "plan the motion")) {
    return;
  }
  json moving{{"command", {{"carry_to", planning::PoseToJson(chosen.mesh_pose)}}}};
  if (driver.ReadState().held_stone != stone) {
    Transition(
        PlacementState::kPicking,
        json{{"command",
              {{"pick", s.stone_id},
               {"measured_pose", planning::PoseToJson(belief[static_cast<size_t>(stone)])}}}});
    const DriverResult picked = driver.Pick(stone, belief[static_cast<size_t>(stone)]);
    if (!check(picked, "pick")) return;
    if (picked.grasp) moving["grasp"] = planning::PoseToJson(*picked.grasp);
  }
  Transition(PlacementState::kMoving, moving);
  if (!check(driver.Carry(chosen.mesh_pose), "carry")) return;
  Transition(PlacementState::kPlacing,
             json{{"command", {{"place_at", planning::PoseToJson(chosen.mesh_pose)}}}});
  if (!check(driver.Place(chosen.mesh_pose), "place")) return;
  Transition(PlacementState::kReleasing, json{{"command", "open_gripper"}});
  if (!check(driver.OpenGripper(), "open the gripper")) return;
  if (!check(driver.WaitForCompletion(settings.placement.settle_time), "settle")) return;
  judge.AfterRelease(stone);
  Transition(PlacementState::kMeasuring);
  // Judge: settled, then held for hold_time; the tower must stand.
  if (!check(driver.WaitForCompletion(settings.tolerance.hold_time), "hold")) return;
  s.times.manipulation = Seconds(manipulation_started);

  if (!MeasureAndJudge(stone, stack_before)) return;  // stopped: no measurement could judge
  const auto judged_at = Clock::now();
  if (observers.judged) observers.judged(s);
  s.times.other += Seconds(judged_at);
  skipped.clear();
  json measured{{"measured_pose", planning::PoseToJson(s.measured_pose)},
                {"measured_found", s.measured_found},
                {"target", planning::PoseToJson(chosen.mesh_pose)},
                {"support", planning::SupportToJson(chosen.support)},
                {"cost", planning::CostToJson(chosen.cost)},
                {"placed_displacement_m", s.placed_displacement},
                {"stack_displacement_m", s.stack_displacement}};
  if (!s.success) {
    measured["reason"] = s.failure;
    record.steps.push_back(s);
    record.steps.back().state = PlacementState::kFailed;
    Transition(PlacementState::kFailed, measured);
    Finish("placement failed at step " + std::to_string(s.step) + ": " + s.failure);
    return;
  }
  s.state = PlacementState::kPlaced;
  record.steps.push_back(s);
  ++record.stacked;
  Transition(PlacementState::kPlaced, measured);
  Report();
  phase = Phase::kChoose;
}

// After a crash or a stop: the fresh measurement decides what happened to
// the placement that was in flight, and whether the stack is still as the
// journal left it.
void Executor::Impl::Reconcile(const MeasuredScene& scene) {
  for (const BelievedStackStone& b : stack) {
    const MeasuredStone& seen = scene.stones.at(static_cast<size_t>(b.pool_index));
    const Eigen::Vector3d c = stones[static_cast<size_t>(b.pool_index)]->mass.center_of_mass;
    const double moved = (seen.mesh_pose * c - b.measured_mesh_pose * c).norm();
    if (!seen.found || moved > settings.tolerance.placed_displacement) {
      char why[200];
      std::snprintf(why, sizeof why,
                    "error: %s is no longer where it was placed (%s); check the stack by hand",
                    stones[static_cast<size_t>(b.pool_index)]->id.c_str(),
                    seen.found
                        ? (std::to_string(static_cast<int>(moved * 1e3)) + " mm away").c_str()
                        : "not found");
      Finish(why);
      return;
    }
  }
  Absorb(scene);
  if (!interrupted) return;
  const Interrupted in = *interrupted;
  interrupted.reset();
  const stones::Stone& stone = *stones[static_cast<size_t>(in.stone)];
  const MeasuredStone& seen = scene.stones.at(static_cast<size_t>(in.stone));
  const bool held = driver.ReadState().held_stone == in.stone;
  const double off =
      (seen.mesh_pose * stone.mass.center_of_mass - in.target * stone.mass.center_of_mass).norm();
  const bool at_target =
      seen.found && !held && off <= settings.tolerance.placed_displacement &&
      RotationDifference(seen.mesh_pose, in.target) <= settings.tolerance.placed_rotation;
  json note{{"event", "reconciled"}, {"step", in.step}, {"stone", stone.id}};
  if (!seen.found && !held) {
    // Placed or not, no one can tell: asking again could place it twice.
    note["finding"] =
        "undecided: " + stone.id + " was not seen; check the cell and the camera, then resume";
    Journal(note);
    interrupted = in;
    phase = Phase::kStopped;
    return;
  }
  if (at_target) {
    // It happened: mark it placed, never repeat it.
    StepRecord s;
    s.step = in.step;
    s.planned = true;
    s.stone_id = stone.id;
    s.target = in.target;
    s.measured_found = true;
    s.measured_pose = seen.mesh_pose;
    s.placed_displacement = off;
    s.success = true;
    s.reconciled = true;
    s.state = PlacementState::kPlaced;
    placed[static_cast<size_t>(in.stone)] = true;
    geometry::SupportPolygon support;
    const int k = in.step - tower_base;
    if (k >= 0 && k < static_cast<int>(tower.placements.size()) &&
        tower.placements[static_cast<size_t>(k)].stone_id == stone.id) {
      support = tower.placements[static_cast<size_t>(k)].support;
    }
    stack.push_back(BelievedStackStone{in.stone, seen.mesh_pose, in.target, support});
    record.steps.push_back(s);
    ++record.stacked;
    note["finding"] = "placed: measured at its target";
    Journal(note);
    current = s;
    chosen.stone_index = in.stone;
    chosen.mesh_pose = in.target;
    chosen.support = support;
    Transition(PlacementState::kPlaced,
               json{{"measured_pose", planning::PoseToJson(seen.mesh_pose)},
                    {"measured_found", true},
                    {"target", planning::PoseToJson(in.target)},
                    {"support", planning::SupportToJson(support)},
                    {"reconciled", true}});
    return;
  }
  note["finding"] = held ? "not placed: the stone is in the gripper; asked again"
                         : "not placed: the stone is not at its target; asked again";
  Journal(note);
}

Executor::Executor(std::vector<const stones::Stone*> stones, const ExecutionSettings& settings,
                   RobotDriver& driver, MeasureCell measure, PlacementJudge& judge,
                   unsigned long long seed, int run, JournalWriter* journal,
                   ExecutorObservers observers) {
  if (settings.count < 1 || settings.count > static_cast<int>(stones.size())) {
    throw InputError("execution: cannot stack " + std::to_string(settings.count) + " of " +
                     std::to_string(stones.size()) + " stones");
  }
  impl_ = std::make_unique<Impl>(std::move(stones), settings, driver, std::move(measure), judge,
                                 seed, run, journal, std::move(observers));
  RunRecord& record = impl_->record;
  record.run = run;
  record.seed = seed;
  record.requested = settings.count;
  for (const stones::Stone* stone : impl_->stones) record.stone_ids.push_back(stone->id);
}

Executor::~Executor() = default;

void Executor::Follow(const planning::Plan& plan) {
  for (const planning::Placement& p : plan.placements) {
    bool found = false;
    for (const stones::Stone* stone : impl_->stones) found = found || stone->id == p.stone_id;
    if (!found) {
      throw InputError("plan: placement " + std::to_string(p.step) + " uses stone '" + p.stone_id +
                       "', which is not in the cell");
    }
  }
  impl_->SetPlan(plan, 0);
}

void Executor::Replay(const JournalReplay& journal, const std::string& source) {
  Impl& m = *impl_;
  // The journal was written by this code: each entry is re-read strictly.
  std::optional<Interrupted> last;
  PlacementState last_state = PlacementState::kPending;
  try {
    for (const json& e : journal.entries) {
      const std::string event = e.at("event").get<std::string>();
      if (event == "plan") {
        m.tower = planning::PlanFromJson(e.at("plan"), source + ": plan");
        m.tower_base = WholeNumber(e.at("base_step"));
        m.plan_revision = e.at("revision").get<std::string>();
      } else if (event == "excluded") {
        m.excluded.insert(WholeNumber(e.at("stone_index")));
      } else if (event == "transition") {
        const PlacementState state =
            PlacementStateFromString(e.at("state").get<std::string>(), source);
        const int stone = WholeNumber(e.at("stone_index"));
        if (stone < 0 || stone >= m.n) {
          throw InputError(source + ": entry " + std::to_string(e.value("seq", 0)) +
                           " names stone index " + std::to_string(stone));
        }
        last_state = state;
        if (state == PlacementState::kAwaitingApproval) {
          last = Interrupted{WholeNumber(e.at("step")), stone,
                             planning::PoseFromJson(e.at("target"), source)};
        }
        if (state == PlacementState::kPlaced) {
          StepRecord s;
          s.step = WholeNumber(e.at("step"));
          s.planned = true;
          s.success = true;
          s.state = state;
          s.stone_id = e.at("stone").get<std::string>();
          s.target = planning::PoseFromJson(e.at("target"), source);
          s.measured_pose = planning::PoseFromJson(e.at("measured_pose"), source);
          s.measured_found = e.at("measured_found").get<bool>();
          s.reconciled = e.value("reconciled", false);
          if (e.contains("cost")) s.cost = planning::CostFromJson(e.at("cost"), source);
          m.placed[static_cast<size_t>(stone)] = true;
          m.stack.push_back(
              BelievedStackStone{stone, s.measured_pose, s.target,
                                 planning::SupportFromJson(e.at("support"), source + ": support")});
          m.record.steps.push_back(s);
          ++m.record.stacked;
          last.reset();
        }
      }
    }
  } catch (const json::exception& error) {
    throw InputError(source + ": malformed journal entry: " + error.what());
  }
  // A placement that was awaiting approval, approved or moving when the
  // journal ends is taken up again after a fresh measurement.
  if (last && last_state != PlacementState::kPlaced && last_state != PlacementState::kFailed) {
    m.interrupted = last;
  }
  if (m.journal != nullptr) {
    m.Journal(json{{"event", "resumed"},
                   {"placed", m.record.stacked},
                   {"interrupted_step", last ? last->step : -1},
                   {"last_state", ToString(last_state)}});
  }
  m.journal_replayed = true;
  m.record.outcome = "complete";
  m.phase = Impl::Phase::kMeasureTable;
}

ExecutorStatus Executor::Advance() {
  Impl& m = *impl_;
  try {
    while (true) {
      if (m.stop_requested.load() && m.phase != Impl::Phase::kFinished) {
        if (m.phase != Impl::Phase::kStopped) {
          m.phase = Impl::Phase::kStopped;
          if (!m.current.stone_id.empty() && m.current.state != PlacementState::kPlaced &&
              m.current.state != PlacementState::kFailed) {
            m.Transition(PlacementState::kStopped, json{{"reason", "stopped by the operator"}});
          }
        }
        return ExecutorStatus::kStopped;
      }
      switch (m.phase) {
        case Impl::Phase::kFinished:
          return ExecutorStatus::kFinished;
        case Impl::Phase::kStopped:
          return ExecutorStatus::kStopped;
        case Impl::Phase::kAwaiting:
          return ExecutorStatus::kAwaitingApproval;
        case Impl::Phase::kMeasureTable: {
          const bool first = m.remeasures == 0 && !m.journal_replayed;
          const std::uint64_t measure_seed =
              first ? StreamSeed(m.seed, m.run, ExecutionStream::kMeasurement, 0)
                    : StreamSeed(m.seed, m.run, ExecutionStream::kMeasurement,
                                 0x10000 + m.remeasures);
          ++m.remeasures;
          if (m.reconnect) {
            m.reconnect = false;
            if (!m.driver.ReadState().connected) {
              const DriverResult connected = m.driver.Connect();
              m.Journal(json{{"event", "reconnected"},
                             {"status", ToString(connected.status)},
                             {"reason", connected.reason}});
              if (!connected.ok()) {
                m.phase = Impl::Phase::kStopped;
                m.Journal(json{{"event", "stopped"},
                               {"reason", "the robot does not reconnect: " + connected.reason}});
                return ExecutorStatus::kStopped;
              }
            }
          }
          // After a resume the stack and the placement in flight must be
          // seen to be reconciled.
          std::vector<int> must_see = m.StackIndices();
          if (m.interrupted) must_see.push_back(m.interrupted->stone);
          const int remeasure = m.remeasures;
          const Impl::UsableScene usable = m.MeasureUsable(
              must_see,
              [&](int attempt) {
                return attempt == 0 ? measure_seed
                                    : StreamSeed(m.seed, m.run, ExecutionStream::kMeasurement,
                                                 0x30000 + 64 * remeasure + attempt);
              },
              m.step());
          const MeasuredScene& table = usable.scene;
          if (!table.failure.empty()) {
            m.phase = Impl::Phase::kStopped;
            m.Journal(json{{"event", "stopped"}, {"reason", m.SensorStop(usable)}});
            return ExecutorStatus::kStopped;
          }
          if (first) {
            m.record.table_detection_time = usable.time_s;
            m.record.table_missed = table.missed;
            m.record.outcome = "complete";
          }
          json measured{{"event", "measured"}, {"missed", table.missed}, {"time_s", table.time_s}};
          for (const SensorView& view : table.views) {
            json entry{{"camera_m",
                        {view.camera.translation().x(), view.camera.translation().y(),
                         view.camera.translation().z()}}};
            if (!view.joints.empty()) entry["joints_rad"] = view.joints;
            if (!view.refused.empty()) entry["refused"] = view.refused;
            measured["views"].push_back(entry);
          }
          m.Journal(measured);
          m.Reconcile(table);
          if (m.phase == Impl::Phase::kFinished || m.phase == Impl::Phase::kStopped) break;
          m.phase = Impl::Phase::kChoose;
          break;
        }
        case Impl::Phase::kChoose:
          if (m.record.stacked >= m.settings.count) {
            m.Finish("complete");
            break;
          }
          if (!m.Choose()) break;
          m.AskApproval();
          return ExecutorStatus::kAwaitingApproval;
        case Impl::Phase::kApproved:
          m.Execute();  // ends placed (kChoose), failed (kFinished) or stopped
          break;
      }
    }
  } catch (const std::exception& error) {
    m.Finish(std::string("error: ") + error.what());
    return ExecutorStatus::kFinished;
  }
}

const ApprovalRequest* Executor::pending() const {
  return impl_->phase == Impl::Phase::kAwaiting ? &impl_->request : nullptr;
}

namespace {

void CheckBinding(const ApprovalRequest* pending, int step, const std::string* revision,
                  const std::string* state_hash) {
  if (pending == nullptr) throw InputError("no placement is awaiting approval");
  if (step != pending->step) {
    throw InputError("approval of step " + std::to_string(step) +
                     " does not match the placement awaiting approval (step " +
                     std::to_string(pending->step) + ")");
  }
  if (revision != nullptr && *revision != pending->plan_revision) {
    throw InputError("approval of step " + std::to_string(step) +
                     " is stale: the plan was revised (approved " + *revision + ", now " +
                     pending->plan_revision + ")");
  }
  if (state_hash != nullptr && *state_hash != pending->state_hash) {
    throw InputError("approval of step " + std::to_string(step) +
                     " is stale: the measured state changed since it was shown (approved " +
                     *state_hash + ", now " + pending->state_hash + ")");
  }
}

}  // namespace

void Executor::Approve(const Approval& approval) {
  Impl& m = *impl_;
  CheckBinding(pending(), approval.step, &approval.plan_revision, &approval.state_hash);
  m.current.approved_by = approval.operator_name;
  m.phase = Impl::Phase::kApproved;
  m.Transition(PlacementState::kApproved, json{{"operator", approval.operator_name},
                                               {"face", approval.face},
                                               {"plan_revision", approval.plan_revision},
                                               {"state_hash", approval.state_hash}});
}

void Executor::Reject(int step, RejectChoice choice, const std::string& operator_name,
                      const std::string& face) {
  Impl& m = *impl_;
  CheckBinding(pending(), step, nullptr, nullptr);
  const int stone = m.chosen.stone_index;
  const char* choice_name = choice == RejectChoice::kSkip            ? "skip"
                            : choice == RejectChoice::kReplanWithout ? "replan"
                                                                     : "stop";
  m.Transition(PlacementState::kRejected,
               json{{"operator", operator_name}, {"face", face}, {"choice", choice_name}});
  switch (choice) {
    case RejectChoice::kSkip:
      m.skipped.insert(stone);
      m.phase = Impl::Phase::kChoose;
      break;
    case RejectChoice::kReplanWithout:
      m.excluded.insert(stone);
      m.Journal(json{{"event", "excluded"}, {"stone_index", stone}, {"stone", m.current.stone_id}});
      m.phase = Impl::Phase::kChoose;
      break;
    case RejectChoice::kStop:
      m.stop_requested.store(true);
      m.driver.Stop();
      m.phase = Impl::Phase::kStopped;
      m.Journal(json{{"event", "stopped"}, {"by", operator_name}, {"face", face}});
      break;
  }
}

void Executor::Stop() {
  impl_->stop_requested.store(true);
  impl_->driver.Stop();
}

void Executor::Resume() {
  Impl& m = *impl_;
  if (m.phase == Impl::Phase::kFinished) return;
  const bool in_flight =
      !m.current.stone_id.empty() && m.current.state != PlacementState::kPlaced &&
      m.current.state != PlacementState::kFailed && m.current.state != PlacementState::kRejected;
  if (in_flight)
    m.interrupted = Interrupted{m.current.step, m.chosen.stone_index, m.chosen.mesh_pose};
  m.stop_requested.store(false);
  m.driver.ClearStop();
  m.reconnect = true;
  m.Journal(json{{"event", "resumed"}, {"placed", m.record.stacked}});
  m.phase = Impl::Phase::kMeasureTable;  // measure afresh, then ask again
}

ExecutorStatus Executor::status() const {
  switch (impl_->phase) {
    case Impl::Phase::kAwaiting:
      return ExecutorStatus::kAwaitingApproval;
    case Impl::Phase::kStopped:
      return ExecutorStatus::kStopped;
    case Impl::Phase::kFinished:
      return ExecutorStatus::kFinished;
    default:
      return impl_->stop_requested.load() ? ExecutorStatus::kStopped : ExecutorStatus::kRunning;
  }
}

const RunRecord& Executor::record() const {
  return impl_->record;
}

std::vector<int> Executor::StackIndices() const {
  return impl_->StackIndices();
}

const planning::Plan& Executor::followed_plan() const {
  return impl_->tower;
}

int Executor::followed_plan_base() const {
  return impl_->tower_base;
}

}  // namespace cairn::execution
