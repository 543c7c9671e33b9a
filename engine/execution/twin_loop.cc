#include "engine/execution/twin_loop.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <numeric>
#include <optional>

#include "engine/core/error.h"
#include "engine/execution/executor.h"
#include "engine/execution/pose_noise.h"
#include "engine/execution/sim_driver.h"
#include "engine/planning/random.h"
#include "engine/planning/tower_planner.h"
#include "engine/robot/sim_arm_driver.h"
#include "engine/stones/stone.h"

namespace cairn::execution {
namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point from) {
  return std::chrono::duration<double>(Clock::now() - from).count();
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
                  const TwinObservers& observers, const planning::Plan* plan,
                  const robot::SimArmOptions* arm) {
  const auto run_started = Clock::now();
  if (settings.count < 1 || settings.count > static_cast<int>(stones.size())) {
    throw InputError("twin: cannot stack " + std::to_string(settings.count) + " of " +
                     std::to_string(stones.size()) + " stones");
  }
  // The twin is the executor with the sim robot (a reality world of its own,
  // seeded per run), the truth judge, and approvals given by the protocol.
  RealityOptions reality_options = settings.reality;
  reality_options.seed = StreamSeed(seed, run, ExecutionStream::kReality);
  SimDriver cell(stones, settings.planner, reality_options, settings.placement);
  std::unique_ptr<robot::SimArmDriver> arm_driver;
  if (arm != nullptr) arm_driver = std::make_unique<robot::SimArmDriver>(*arm, cell, stones);
  RobotDriver& robot = arm_driver ? static_cast<RobotDriver&>(*arm_driver) : cell;
  robot.Connect();
  // With the arm, the wrist camera is its own: the arm moves to each view
  // (and the next motion starts there). Lent for this run only.
  struct LentCamera {
    SceneMeasurement& sensor;
    CameraPlacement previous;
    ~LentCamera() { sensor.SwapCameraPlacement(std::move(previous)); }
  };
  std::optional<LentCamera> lent_camera;
  if (arm_driver) {
    robot::SimArmDriver* arm_robot = arm_driver.get();
    lent_camera.emplace(LentCamera{
        measurement,
        measurement.SwapCameraPlacement([arm_robot](const Eigen::Isometry3d& wanted,
                                                    const std::vector<Eigen::Isometry3d>& priors) {
          return arm_robot->LookFrom(wanted, priors);
        })});
  }
  TruthJudge judge(cell.reality(), settings.tolerance);
  // Stones the sensor cannot recognise are planned by the shapes it
  // estimates of them; the gripper carries the true stone from where the
  // estimate's frame was seen (RealityWorld::SetPlannerFrame).
  // Not yet with the sim arm (its grasps need a mesh of the true stone): a
  // stone the detector misses there keeps its prior, as before surveys.
  std::vector<const stones::Stone*> planned = stones;
  const std::vector<EstimatedStone> estimated =
      arm_driver ? std::vector<EstimatedStone>{}
                 : measurement.Survey(cell.reality(),
                                      StreamSeed(seed, run, ExecutionStream::kMeasurement, 0xE5));
  std::vector<RunRecord::Estimated> estimated_record;
  for (const EstimatedStone& e : estimated) {
    planned.at(static_cast<size_t>(e.index)) = e.stone.get();
    cell.reality().SetPlannerFrame(e.index,
                                   e.mesh_pose.inverse() * cell.reality().TrueMeshPose(e.index));
    estimated_record.push_back(
        {e.stone->id, e.stone->mass.volume, cell.reality().stone(e.index).mass.volume});
  }
  auto named = [&](RunRecord record) {
    record.measurement = measurement.name();
    record.estimated = estimated_record;
    return record;
  };
  ExecutorObservers hooks;
  hooks.planner_input = observers.planner_input;
  hooks.judged = [&](StepRecord& step) {
    step.execution = cell.placement();
    if (arm_driver) {  // the arm's motions, timed (the executor's sum)
      step.arm_clearance = arm_driver->current_placement().nearest.distance;
    } else {
      step.robot_time = step.execution.robot_time;
    }
  };
  if (observers.progress) {
    hooks.progress = [&](const RunRecord& partial) { observers.progress(named(partial)); };
  }
  const MeasureCell measure = [&](const std::vector<Eigen::Isometry3d>& priors,
                                  std::uint64_t measure_seed) {
    return measurement.Measure(cell.reality(), priors, measure_seed);
  };
  Executor executor(planned, settings, robot, measure, judge, seed, run, nullptr, hooks);
  if (plan != nullptr) executor.Follow(*plan);
  while (executor.Advance() == ExecutorStatus::kAwaitingApproval) {
    executor.Approve(ApprovalOf(*executor.pending(), "protocol", "protocol"));
  }

  RunRecord record = named(executor.record());
  // A placement the arm ended (a refusal or a hit) is not judged: its
  // clearance is recorded here, where the run ended.
  if (arm_driver && !record.steps.empty() && !record.steps.back().success &&
      !std::isfinite(record.steps.back().arm_clearance)) {
    record.steps.back().arm_clearance = arm_driver->current_placement().nearest.distance;
  }
  const RealityWorld& reality = cell.reality();
  for (int i = 0; i < reality.stone_count(); ++i)
    record.final_true_poses.push_back(reality.TrueMeshPose(i));
  const std::vector<int> stack = executor.StackIndices();
  for (size_t k = 0; k < stack.size(); ++k) {
    const std::vector<int> touching = reality.Touching(stack[k]);
    // The failed stone of the last step is on the stack only if it stayed there.
    if (k + 1 == stack.size() && !record.steps.empty() && !record.steps.back().success && k > 0 &&
        std::find(touching.begin(), touching.end(), physics::kGround) != touching.end()) {
      continue;
    }
    record.stack.push_back(stack[k]);
  }
  record.finished = true;
  record.wall_time = Seconds(run_started);
  if (observers.progress) observers.progress(record);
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
      if (std::isfinite(step.arm_clearance)) {
        ++summary.arm_placements;
        if (step.arm_clearance <= 0.0) ++summary.arm_contacts;
        summary.min_arm_clearance = std::min(summary.min_arm_clearance, step.arm_clearance);
      }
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
