#include "engine/execution/twin_loop.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <numeric>

#include "engine/core/error.h"
#include "engine/execution/pose_noise.h"
#include "engine/planning/random.h"
#include "engine/planning/tower_planner.h"
#include "engine/stones/stone.h"

namespace cairn::execution {
namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point from) {
  return std::chrono::duration<double>(Clock::now() - from).count();
}

// Distinct, reproducible streams for each purpose of a run.
enum StreamKey : uint64_t {
  kRealityStream = 0xA1,
  kPlannerStream = 0xA2,
  kPlacementStream = 0xA3,
  kMeasurementStream = 0xA4,
};

uint64_t StreamSeed(unsigned long long seed, int run, StreamKey key, int step = 0) {
  return planning::CandidateRandom::FromKeys(
             {seed, static_cast<uint64_t>(run), key, static_cast<uint64_t>(step)})
      .NextBits();
}

}  // namespace

PhaseTimes& PhaseTimes::operator+=(const PhaseTimes& o) {
  pose_search += o.pose_search;
  detection += o.detection;
  manipulation += o.manipulation;
  other += o.other;
  return *this;
}

RunRecord RunTwin(const std::vector<const stones::Stone*>& stones, const TwinSettings& settings,
                  SceneMeasurement& measurement, int run, unsigned long long seed,
                  const TwinObservers& observers) {
  const auto run_started = Clock::now();
  if (settings.count < 1 || settings.count > static_cast<int>(stones.size())) {
    throw InputError("twin: cannot stack " + std::to_string(settings.count) + " of " +
                     std::to_string(stones.size()) + " stones");
  }
  RunRecord record;
  record.run = run;
  record.seed = seed;
  record.requested = settings.count;
  record.measurement = measurement.name();
  for (const stones::Stone* stone : stones) record.stone_ids.push_back(stone->id);
  auto report = [&] {
    if (observers.progress) observers.progress(record);
  };

  // The planner's model of the stones and the reality they stand for.
  const planning::PlanningContext context(stones, settings.planner);
  RealityOptions reality_options = settings.reality;
  reality_options.seed = StreamSeed(seed, run, kRealityStream);
  RealityWorld reality(stones, settings.planner, reality_options);
  const unsigned long long planner_seed = StreamSeed(seed, run, kPlannerStream);

  // What the loop believes, built from measurements only. Before the first
  // one nothing is known: a stone the sensor misses on the table is not
  // available to the planner.
  const int n = reality.stone_count();
  std::vector<Eigen::Isometry3d> belief(static_cast<size_t>(n), Eigen::Isometry3d::Identity());
  std::vector<bool> known(static_cast<size_t>(n), false);
  std::vector<BelievedStackStone> stack;
  std::vector<bool> placed(static_cast<size_t>(n), false);
  // follow_plan: the tower plan being followed; its placement k is for step
  // tower_base + k.
  planning::Plan tower;
  int tower_base = 0;

  auto absorb = [&](const MeasuredScene& scene) {
    for (const MeasuredStone& s : scene.stones) {
      if (!s.found) continue;
      belief[static_cast<size_t>(s.index)] = s.mesh_pose;
      known[static_cast<size_t>(s.index)] = true;
    }
    for (BelievedStackStone& b : stack)
      b.measured_mesh_pose = belief[static_cast<size_t>(b.pool_index)];
  };

  try {
    const MeasuredScene table =
        measurement.Measure(reality, belief, StreamSeed(seed, run, kMeasurementStream, 0));
    record.table_detection_time = table.time_s;
    record.table_missed = table.missed;
    absorb(table);

    record.outcome = "complete";
    for (int step = 0; step < settings.count; ++step) {
      const auto step_started = Clock::now();
      StepRecord s;
      s.step = step;
      std::vector<int> available;
      for (int i = 0; i < n; ++i) {
        if (!placed[static_cast<size_t>(i)] && known[static_cast<size_t>(i)])
          available.push_back(i);
      }
      s.available = static_cast<int>(available.size());

      // Plan on the measured stack. A search that finds no pose standing
      // in the model is repeated with fresh random streams (new initial
      // orientations) up to replan_rounds times.
      // The support polygons measured again at the measured poses: carried
      // rigidly from the plan, a polygon of a stone that came to rest a few
      // millimetres off on the one below marks where it does not bear, and
      // the next stone's load check rejects poses that stand.
      const planning::StackState planner_stack =
          planning::RemeasureSupports(context, BeliefStack(stack));
      if (observers.planner_input) observers.planner_input(step, planner_stack);
      planning::PlacementSearchResult search;
      planning::CandidateOutcome best;
      bool have_candidate = false;
      // Follow the plan: its next placement, moved with the stone below from
      // where the plan put it to where it was measured, if it stands there
      // in the model.
      const int k = step - tower_base;
      if (settings.follow_plan && k >= 0 && k < static_cast<int>(tower.placements.size())) {
        const planning::Placement& next = tower.placements[static_cast<size_t>(k)];
        int index = -1;
        for (int i : available) {
          if (stones[static_cast<size_t>(i)]->id == next.stone_id) index = i;
        }
        if (index >= 0) {
          Eigen::Isometry3d motion = Eigen::Isometry3d::Identity();
          if (k > 0 && !stack.empty()) {
            motion = stack.back().measured_mesh_pose *
                     tower.placements[static_cast<size_t>(k - 1)].settled_pose.inverse();
          }
          planning::CandidateOutcome planned;
          planned.stone_index = index;
          planned.valid = true;
          planned.restart = next.restart;
          planned.mesh_pose = motion * next.pose;
          planned.center_of_mass =
              planned.mesh_pose * stones[static_cast<size_t>(index)]->mass.center_of_mass;
          planned.support = next.support.Moved(motion);
          planned.cost = next.cost;
          planned.contact_count = next.contact_count;
          planned.robust_trials = next.robust_trials;
          planned.robust_passed = next.robust_passed;
          planning::PlacementSearchResult from_plan;
          from_plan.found = true;
          from_plan.best = planned;
          from_plan.candidates = {planned};
          from_plan.summary = next.candidates;
          const VerifiedChoice choice =
              ChooseVerifiedPlacement(context, planner_stack, from_plan, settings.verification);
          s.verification_checked += choice.checked;
          s.verification_rejected += choice.rejected;
          if (choice.verified) {
            search = from_plan;
            best = planned;
            have_candidate = true;
            s.verified = true;
            s.followed_plan = true;
          }
        }
      }
      // Look ahead (or plan again): the first placement of a whole plan of
      // the remaining tower (a greedy choice can leave a top nothing rests
      // on). Its search is the first round's; later rounds search its stone
      // again.
      planning::PlacementSearchResult ahead_search;
      bool have_ahead = false;
      // Following a plan, its failure is planned again down to the last
      // stone (with the tower search's retries); looking ahead needs a
      // choice of stones.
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
        const planning::Plan ahead = planning::PlanTowerOn(context, stones, rest, planner_stack,
                                                           available, {}, &ahead_search);
        if (settings.follow_plan) {
          s.replanned = true;
          tower = ahead;
          tower_base = step;
        }
        if (!ahead.placements.empty()) {
          have_ahead = true;
          available = {ahead_search.best.stone_index};
        }
      }
      for (int round = 0; !have_candidate && !available.empty() && round <= settings.replan_rounds;
           ++round) {
        // The planner's draws depend on (seed, step, stone, restart): a new seed, new draws.
        const unsigned long long round_seed =
            round == 0
                ? planner_seed
                : planning::CandidateRandom::FromKeys({planner_seed, static_cast<uint64_t>(round)})
                      .NextBits();
        const planning::PlacementSearchResult attempt =
            round == 0 && have_ahead
                ? ahead_search
                : planning::SearchNextPlacement(context, planner_stack, available, step, round_seed,
                                                settings.threads, step + 1 == settings.count);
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
            ChooseVerifiedPlacement(context, planner_stack, attempt, settings.verification);
        s.verification_checked += choice.checked;
        s.verification_rejected += choice.rejected;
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
        s.failure = available.empty() ? "no stone detected on the table" : "no feasible pose";
        s.times.other = 0.0;
        record.steps.push_back(s);
        record.outcome = "no feasible pose at step " + std::to_string(step);
        break;
      }
      const int chosen = best.stone_index;
      s.planned = true;
      s.stone_id = stones[static_cast<size_t>(chosen)]->id;
      s.cost = best.cost;
      s.restart = best.restart;
      s.robust_trials = best.robust_trials;
      s.robust_passed = best.robust_passed;
      s.target = best.mesh_pose;

      // Place it in reality. The judge below reads the truth; the planner never does.
      std::vector<Eigen::Vector3d> stack_com_before;
      std::vector<Eigen::Isometry3d> stack_pose_before;
      for (const BelievedStackStone& b : stack) {
        stack_com_before.push_back(reality.TrueCenterOfMass(b.pool_index));
        stack_pose_before.push_back(reality.TrueMeshPose(b.pool_index));
      }
      const auto manipulation_started = Clock::now();
      planning::CandidateRandom placement_random(StreamSeed(seed, run, kPlacementStream, step));
      s.execution = reality.Place(chosen, best.mesh_pose, settings.placement, placement_random);
      s.robot_time = s.execution.robot_time;

      // Judge: settled, then held for hold_time; the tower must stand.
      std::vector<Eigen::Vector3d> com_settled;
      for (const BelievedStackStone& b : stack)
        com_settled.push_back(reality.TrueCenterOfMass(b.pool_index));
      const Eigen::Vector3d placed_settled = reality.TrueCenterOfMass(chosen);
      reality.Simulate(settings.tolerance.hold_time);
      s.times.manipulation = Seconds(manipulation_started);
      const auto judging_started = Clock::now();

      const SuccessTolerance& tol = settings.tolerance;
      const stones::Stone& stone = *stones[static_cast<size_t>(chosen)];
      const Eigen::Vector3d planned_com = best.mesh_pose * stone.mass.center_of_mass;
      s.true_pose = reality.TrueMeshPose(chosen);
      s.placed_displacement = (reality.TrueCenterOfMass(chosen) - planned_com).norm();
      s.placed_rotation = RotationDifference(s.true_pose, best.mesh_pose);
      s.creep = (reality.TrueCenterOfMass(chosen) - placed_settled).norm();
      for (size_t k = 0; k < stack.size(); ++k) {
        const int index = stack[k].pool_index;
        s.stack_displacement = std::max(
            s.stack_displacement, (reality.TrueCenterOfMass(index) - stack_com_before[k]).norm());
        s.stack_rotation =
            std::max(s.stack_rotation,
                     RotationDifference(reality.TrueMeshPose(index), stack_pose_before[k]));
        s.creep = std::max(s.creep, (reality.TrueCenterOfMass(index) - com_settled[k]).norm());
      }
      const std::vector<int> touching = reality.Touching(chosen);
      const bool on_table =
          std::find(touching.begin(), touching.end(), physics::kGround) != touching.end();
      bool touches_off_stack = false;
      for (int other : touching) {
        if (other < 0 || other == chosen) continue;
        bool in_stack = false;
        for (const BelievedStackStone& b : stack) in_stack = in_stack || b.pool_index == other;
        touches_off_stack = touches_off_stack || !in_stack;
      }
      char why[160] = "";
      if (touches_off_stack) {
        std::snprintf(why, sizeof why, "the stone rests against a stone off the stack");
      } else if (step > 0 && on_table) {
        std::snprintf(why, sizeof why, "the stone fell to the table");
      } else if (s.stack_displacement > tol.stack_displacement ||
                 s.stack_rotation > tol.stack_rotation) {
        std::snprintf(why, sizeof why, "the stack moved %.1f mm / %.1f deg",
                      s.stack_displacement * 1e3, s.stack_rotation * 180.0 / M_PI);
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
      double judging = Seconds(judging_started);

      // Measure again: the new stone's measured pose is the base of the next step.
      placed[static_cast<size_t>(chosen)] = true;
      belief[static_cast<size_t>(chosen)] = best.mesh_pose;  // the prior if the sensor misses it
      stack.push_back(BelievedStackStone{chosen, best.mesh_pose, best.mesh_pose, best.support});
      const MeasuredScene after =
          measurement.Measure(reality, belief, StreamSeed(seed, run, kMeasurementStream, step + 1));
      s.times.detection = after.time_s;
      const auto bookkeeping_started = Clock::now();
      absorb(after);
      const MeasuredStone& seen = after.stones.at(static_cast<size_t>(chosen));
      s.measured_found = seen.found;
      s.measured_pose = belief[static_cast<size_t>(chosen)];
      // At the centre of mass: a scanned mesh's origin can lie far outside
      // the stone, where a fraction of a degree is millimetres.
      s.measurement_position_error =
          (s.measured_pose * stone.mass.center_of_mass - s.true_pose * stone.mass.center_of_mass)
              .norm();
      s.measurement_rotation_error = RotationDifference(s.measured_pose, s.true_pose);
      judging += Seconds(bookkeeping_started);
      s.times.other = judging;
      record.steps.push_back(s);
      if (!s.success) {
        record.outcome = "placement failed at step " + std::to_string(step) + ": " + s.failure;
        break;
      }
      ++record.stacked;
      report();
    }
  } catch (const std::exception& error) {
    record.outcome = std::string("error: ") + error.what();
  }
  for (int i = 0; i < n; ++i) record.final_true_poses.push_back(reality.TrueMeshPose(i));
  for (const BelievedStackStone& b : stack) {
    const std::vector<int> touching = reality.Touching(b.pool_index);
    // The failed stone of the last step is on the stack only if it stayed there.
    if (&b == &stack.back() && !record.steps.empty() && !record.steps.back().success &&
        b.pool_index != stack.front().pool_index &&
        std::find(touching.begin(), touching.end(), physics::kGround) != touching.end()) {
      continue;
    }
    record.stack.push_back(b.pool_index);
  }
  record.finished = true;
  record.wall_time = Seconds(run_started);
  report();
  return record;
}

std::vector<std::vector<int>> ProtocolSubsets(int pool, int subset, int runs,
                                              unsigned long long seed) {
  if (subset < 1 || subset > pool || runs < 1) {
    throw InputError("protocol: cannot draw " + std::to_string(runs) + " runs of " +
                     std::to_string(subset) + " from " + std::to_string(pool) + " stones");
  }
  std::vector<std::vector<int>> all;
  std::vector<bool> mask(static_cast<size_t>(pool), false);
  std::fill(mask.begin(), mask.begin() + subset, true);
  do {  // every combination, in lexicographic order of the chosen indices
    std::vector<int> chosen;
    for (int i = 0; i < pool; ++i) {
      if (mask[static_cast<size_t>(i)]) chosen.push_back(i);
    }
    all.push_back(chosen);
  } while (std::prev_permutation(mask.begin(), mask.end()));
  planning::CandidateRandom random = planning::CandidateRandom::FromKeys({seed, 0x5B5E7ULL});
  for (size_t i = all.size(); i > 1; --i) {  // Fisher–Yates
    const size_t j = static_cast<size_t>(random.Uniform() * static_cast<double>(i));
    std::swap(all[i - 1], all[std::min(j, i - 1)]);
  }
  std::vector<std::vector<int>> result;
  for (int r = 0; r < runs; ++r) result.push_back(all[static_cast<size_t>(r) % all.size()]);
  return result;
}

std::vector<int> DrawPool(int candidates, int count, unsigned long long seed) {
  if (count < 1 || count > candidates) {
    throw InputError("pool: cannot draw " + std::to_string(count) + " stones from " +
                     std::to_string(candidates));
  }
  std::vector<int> order(static_cast<size_t>(candidates));
  std::iota(order.begin(), order.end(), 0);
  planning::CandidateRandom random = planning::CandidateRandom::FromKeys({seed, 0x9001ULL});
  for (size_t i = order.size(); i > 1; --i) {
    const size_t j = static_cast<size_t>(random.Uniform() * static_cast<double>(i));
    std::swap(order[i - 1], order[std::min(j, i - 1)]);
  }
  order.resize(static_cast<size_t>(count));
  return order;
}

TwinSummary Summarize(const std::vector<RunRecord>& runs, int requested) {
  TwinSummary summary;
  summary.stacked_histogram.assign(static_cast<size_t>(std::max(requested, 0) + 1), 0);
  double stacked = 0.0, success_cost = 0.0, last_cost = 0.0, failure_cost = 0.0;
  int last_count = 0;
  std::vector<PhaseTimes> step_times;
  double robot_time = 0.0;
  for (const RunRecord& run : runs) {
    if (!run.finished) continue;
    ++summary.runs;
    stacked += run.stacked;
    if (run.stacked >= requested) ++summary.complete;
    if (run.stacked >= 0 && run.stacked < static_cast<int>(summary.stacked_histogram.size())) {
      ++summary.stacked_histogram[static_cast<size_t>(run.stacked)];
    }
    if (run.outcome.rfind("error:", 0) == 0) ++summary.errors;
    const StepRecord* last_success = nullptr;
    for (const StepRecord& step : run.steps) {
      if (!step.planned) {
        ++summary.no_pose;
        continue;
      }
      step_times.push_back(step.times);
      robot_time += step.robot_time;
      if (step.success) {
        ++summary.successes;
        success_cost += step.cost.total;
        last_success = &step;
      } else {
        ++summary.failures;
        failure_cost += step.cost.total;
      }
    }
    if (last_success != nullptr) {
      last_cost += last_success->cost.total;
      ++last_count;
    }
  }
  if (summary.runs > 0) summary.mean_stacked = stacked / summary.runs;
  if (summary.successes > 0) summary.mean_cost_success = success_cost / summary.successes;
  if (last_count > 0) summary.mean_cost_last_success = last_cost / last_count;
  if (summary.failures > 0) summary.mean_cost_failure = failure_cost / summary.failures;
  if (!step_times.empty()) {
    const double count = static_cast<double>(step_times.size());
    for (const PhaseTimes& t : step_times) summary.mean_step_times += t;
    PhaseTimes& mean = summary.mean_step_times;
    mean.pose_search /= count;
    mean.detection /= count;
    mean.manipulation /= count;
    mean.other /= count;
    PhaseTimes& sd = summary.sd_step_times;
    for (const PhaseTimes& t : step_times) {
      sd.pose_search += std::pow(t.pose_search - mean.pose_search, 2);
      sd.detection += std::pow(t.detection - mean.detection, 2);
      sd.manipulation += std::pow(t.manipulation - mean.manipulation, 2);
      sd.other += std::pow(t.other - mean.other, 2);
    }
    sd.pose_search = std::sqrt(sd.pose_search / count);
    sd.detection = std::sqrt(sd.detection / count);
    sd.manipulation = std::sqrt(sd.manipulation / count);
    sd.other = std::sqrt(sd.other / count);
    summary.mean_robot_time = robot_time / count;
  }
  return summary;
}

}  // namespace cairn::execution
