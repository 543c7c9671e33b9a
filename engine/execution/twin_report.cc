#include "engine/execution/twin_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "engine/stones/stone.h"

namespace cairn::execution {
namespace {

using nlohmann::json;

constexpr double kDeg = 180.0 / M_PI;

std::string Printf(const char* format, double a, double b = 0.0) {
  char buffer[128];
  std::snprintf(buffer, sizeof buffer, format, a, b);
  return buffer;
}

json TwinCostToJson(const planning::CostBreakdown& c) {
  return json{{"total", c.total},
              {"area_term", c.area_term},
              {"energy_term", c.energy_term},
              {"distance_term", c.distance_term},
              {"normal_term", c.normal_term},
              {"support_area_m2", c.support_area},
              {"kinetic_energy_j", c.kinetic_energy},
              {"com_distance_m", c.com_distance},
              {"normal_tilt_rad", c.normal_tilt}};
}

}  // namespace

json PhaseTimesToJson(const PhaseTimes& t) {
  return json{{"pose_search_s", t.pose_search},
              {"detection_s", t.detection},
              {"manipulation_s", t.manipulation},
              {"other_s", t.other},
              {"total_s", t.total()}};
}

json StepToJson(const StepRecord& s) {
  json step{{"step", s.step},
            {"planned", s.planned},
            {"available", s.available},
            {"candidates_tried", s.candidates.tried},
            {"candidates_valid", s.candidates.valid},
            {"rejections", s.candidates.rejections},
            {"times", PhaseTimesToJson(s.times)}};
  if (!s.planned) {
    step["success"] = false;
    step["failure"] = s.failure;
    return step;
  }
  const PlacementExecution& e = s.execution;
  step.update(json{
      {"stone", s.stone_id},
      {"restart", s.restart},
      {"robustness", {{"trials", s.robust_trials}, {"survived", s.robust_passed}}},
      {"verified", s.verified},
      {"verification_checked", s.verification_checked},
      {"verification_rejected", s.verification_rejected},
      {"unreachable", s.unreachable},
      {"search_rounds", s.search_rounds},
      {"followed_plan", s.followed_plan},
      {"replanned", s.replanned},
      {"cost", TwinCostToJson(s.cost)},
      {"success", s.success},
      {"failure", s.failure},
      {"target_pose", planning::PoseToJson(s.target)},
      {"commanded_pose", planning::PoseToJson(e.commanded)},
      {"released_pose", planning::PoseToJson(e.released)},
      {"true_pose", planning::PoseToJson(s.true_pose)},
      {"measured_pose", planning::PoseToJson(s.measured_pose)},
      {"measured_found", s.measured_found},
      {"measurement_error",
       {{"position_m", s.measurement_position_error},
        {"rotation_deg", s.measurement_rotation_error * kDeg}}},
      {"impact_detected", e.impact_detected},
      {"peak_contact_force_n", e.peak_contact_force},
      {"released_above_commanded_m", e.stopped_above_commanded},
      {"placed_displacement_m", s.placed_displacement},
      {"placed_rotation_deg", s.placed_rotation * kDeg},
      {"stack_displacement_m", s.stack_displacement},
      {"stack_rotation_deg", s.stack_rotation * kDeg},
      {"creep_m", s.creep},
      {"robot_time_s", s.robot_time},
      {"arm_clearance_m", std::isfinite(s.arm_clearance) ? json(s.arm_clearance) : json(nullptr)},
      {"physics_steps", e.physics_steps}});
  return step;
}

json RunToJson(const RunRecord& run) {
  json steps = json::array();
  for (const StepRecord& s : run.steps) steps.push_back(StepToJson(s));
  json final_poses = json::object();
  for (size_t i = 0; i < run.final_true_poses.size() && i < run.stone_ids.size(); ++i) {
    final_poses[run.stone_ids[i]] = planning::PoseToJson(run.final_true_poses[i]);
  }
  json stack = json::array();
  for (int index : run.stack) stack.push_back(run.stone_ids.at(static_cast<size_t>(index)));
  PhaseTimes total;
  for (const StepRecord& s : run.steps) total += s.times;
  json estimated = json::array();
  for (const RunRecord::Estimated& e : run.estimated)
    estimated.push_back(
        {{"stone", e.id}, {"volume_m3", e.volume}, {"true_volume_m3", e.true_volume}});
  return json{{"run", run.run},
              {"stones", run.stone_ids},
              {"measurement", run.measurement},
              {"requested", run.requested},
              {"stacked", run.stacked},
              {"complete", run.stacked >= run.requested},
              {"finished", run.finished},
              {"outcome", run.outcome},
              {"table_detection_s", run.table_detection_time},
              {"table_missed", run.table_missed},
              {"estimated_stones", estimated},
              {"steps", steps},
              {"stack", stack},
              {"final_true_poses", final_poses},
              {"times", PhaseTimesToJson(total)},
              {"wall_time_s", run.wall_time}};
}

json SummaryToJson(const TwinSummary& s) {
  return json{{"runs", s.runs},
              {"complete", s.complete},
              {"mean_stacked", s.mean_stacked},
              {"stacked_histogram", s.stacked_histogram},
              {"placements_succeeded", s.successes},
              {"placements_failed", s.failures},
              {"no_feasible_pose", s.no_pose},
              {"errors", s.errors},
              {"mean_cost_success", s.mean_cost_success},
              {"mean_cost_last_success", s.mean_cost_last_success},
              {"mean_cost_failure", s.failures > 0 ? json(s.mean_cost_failure) : json(nullptr)},
              {"mean_step_times", PhaseTimesToJson(s.mean_step_times)},
              {"sd_step_times", PhaseTimesToJson(s.sd_step_times)},
              {"mean_robot_time_s", s.mean_robot_time},
              {"arm", s.arm_placements > 0 ? json{{"placements_checked", s.arm_placements},
                                                  {"contacts_with_the_true_cell", s.arm_contacts},
                                                  {"min_clearance_m", s.min_arm_clearance}}
                                           : json(nullptr)},
              {"paper",
               {{"complete", 2},
                {"runs", 11},
                {"mean_stacked", 2.9},
                {"mean_cost_success", 0.74},
                {"mean_cost_failure", 1.80}}}};
}

json SettingsToJson(const TwinSettings& t) {
  const PlacementSettings& p = t.placement;
  const SuccessTolerance& s = t.tolerance;
  const RealityOptions& r = t.reality;
  return json{{"count", t.count},
              {"threads", t.threads},
              {"verify_placements", t.verify_placements},
              {"verification",
               {{"displacement_m", t.verification.displacement},
                {"rotation_deg", t.verification.rotation * kDeg},
                {"stack_displacement_m", t.verification.stack_displacement},
                {"max_candidates", t.verification.max_candidates}}},
              {"replan_rounds", t.replan_rounds},
              {"lookahead", t.lookahead},
              {"follow_plan", t.follow_plan},
              {"planner", planning::ParametersToJson(t.planner)},
              {"placement",
               {{"error", FormatPoseNoise(t.RobotError())},
                {"position_sigma_m", t.RobotError().position_sigma},
                {"rotation_sigma_deg", t.RobotError().rotation_sigma * kDeg},
                {"release_height_m", p.release_height},
                {"approach_height_m", p.approach_height},
                {"descent_step_m", p.descent_step},
                {"impact_force_n", p.impact_force},
                {"settle_time_s", p.settle_time}}},
              {"reality",
               {{"engine", physics::EngineName(r.engine)},
                {"site", {r.site.x(), r.site.y()}},
                {"slot_columns", r.slot_columns},
                {"site_clearance_m", r.site_clearance},
                {"friction_spread", r.mismatch.friction_spread},
                {"mass_spread", r.mismatch.mass_spread}}},
              {"success_tolerance",
               {{"placed_displacement_m", s.placed_displacement},
                {"placed_rotation_deg", s.placed_rotation * kDeg},
                {"stack_displacement_m", s.stack_displacement},
                {"stack_rotation_deg", s.stack_rotation * kDeg},
                {"hold_time_s", s.hold_time},
                {"creep_displacement_m", s.creep_displacement}}}};
}

std::string FormatRunTable(const std::vector<RunRecord>& runs, int requested) {
  std::ostringstream out;
  out << "run  stacked  costs of the placements (F: failed)        time    outcome\n";
  for (const RunRecord& run : runs) {
    std::string costs;
    for (const StepRecord& s : run.steps) {
      if (!s.planned) continue;
      costs += Printf("%.2f", s.cost.total) + (s.success ? "  " : "F ");
    }
    std::string estimated;  // stones planned by their estimated shapes
    for (const RunRecord::Estimated& e : run.estimated)
      estimated += " (" + e.id + " estimated: " +
                   Printf("%.0f cm³, truly %.0f", e.volume * 1e6, e.true_volume * 1e6) + ")";
    char line[640];
    std::snprintf(line, sizeof line, "%3d  %d of %d   %-42s %6.1f s  %s%s\n", run.run + 1,
                  run.stacked, requested, costs.c_str(), run.wall_time, run.outcome.c_str(),
                  estimated.c_str());
    out << line;
  }
  return out.str();
}

std::string FormatSummary(const TwinSummary& s, int requested) {
  std::ostringstream out;
  out << "runs stacking all " << requested << ": " << s.complete << " of " << s.runs
      << "   (paper: 2 of 11)\n";
  out << "stacked per run:";
  for (size_t k = 0; k < s.stacked_histogram.size(); ++k) {
    out << "  " << k << ": " << s.stacked_histogram[k];
  }
  out << "\n";
  out << Printf("mean stacked: %.2f", s.mean_stacked) << "   (paper: 2.9)\n";
  out << Printf("mean cost: last success per run %.2f", s.mean_cost_last_success)
      << Printf(", every success %.2f", s.mean_cost_success)
      << (s.failures > 0 ? Printf(", failures %.2f", s.mean_cost_failure) : ", failures -")
      << "   (paper: 0.74 vs 1.80)\n";
  out << "placements: " << s.successes << " succeeded, " << s.failures << " failed; " << s.no_pose
      << " steps found no feasible pose; " << s.errors << " runs ended in errors\n";
  if (s.arm_placements > 0) {
    out << "arm (checked against the true cell): " << s.arm_contacts << " of " << s.arm_placements
        << " placements touched it"
        << Printf("; least clearance %.1f mm", s.min_arm_clearance * 1e3) << "\n";
  }
  return out.str();
}

std::string FormatTimingTable(const TwinSummary& s) {
  const PhaseTimes& m = s.mean_step_times;
  const PhaseTimes& d = s.sd_step_times;
  std::ostringstream out;
  out << "time per step (Table II)   twin mean (sd), s    paper mean (sd), s\n";
  out << Printf("pose search                %8.2f (%5.2f)", m.pose_search, d.pose_search)
      << "     66.2 (7.0)\n";
  out << Printf("object detection           %8.2f (%5.2f)", m.detection, d.detection)
      << "     17.0 (4.4)\n";
  out << Printf("manipulation (simulated)   %8.2f (%5.2f)", m.manipulation, d.manipulation)
      << "    166.7 (17.2)\n";
  out << Printf("other                      %8.2f (%5.2f)", m.other, d.other) << "     21.1\n";
  out << Printf("total                      %8.2f        ", m.total()) << "    271.0\n";
  out << Printf("(robot motion the twin simulates: %.1f s per step)\n", s.mean_robot_time);
  return out.str();
}

planning::Plan TowerPlan(const RunRecord& run, const std::vector<const stones::Stone*>& stones,
                         const TwinSettings& settings, const std::string& library) {
  planning::Plan plan;
  plan.library = library;
  plan.seed = run.seed;
  plan.parameters = settings.planner;
  plan.requested_count = run.requested;
  plan.outcome = run.outcome;
  for (const stones::Stone* stone : stones) {
    plan.stones.push_back(planning::PlanStone{stone->id, stone->mesh_file, stone->unit_scale,
                                              stone->mass.mass, settings.planner.friction});
  }
  std::string below = "ground";
  for (const StepRecord& s : run.steps) {
    if (!s.planned) continue;
    planning::Placement p;
    p.step = s.step;
    p.stone_id = s.stone_id;
    // An estimated stone was planned in its estimate's frame; the plan names
    // the library's stone, so it gets the target of its mesh file's frame.
    const bool estimated =
        std::any_of(run.estimated.begin(), run.estimated.end(),
                    [&](const RunRecord::Estimated& e) { return e.id == s.stone_id; });
    p.pose = estimated ? s.execution.target : s.target;
    for (size_t i = 0; i < run.stone_ids.size(); ++i) {
      if (run.stone_ids[i] == s.stone_id && i < run.final_true_poses.size()) {
        p.settled_pose = run.final_true_poses[i];
      }
    }
    p.status =
        s.success ? planning::PlacementStatus::kExecuted : planning::PlacementStatus::kFailed;
    p.supported_by = below;
    p.restart = s.restart;
    p.robust_trials = s.robust_trials;
    p.robust_passed = s.robust_passed;
    p.cost = s.cost;
    p.candidates = s.candidates;
    p.time_s = s.times.pose_search;
    plan.placements.push_back(p);
    below = s.stone_id;
  }
  return plan;
}

}  // namespace cairn::execution
