#pragma once

// What the twin writes: results as JSON ("cairn.twin-results/1"), the run
// table and the Table II-like timing table as text, and each run's tower as
// a plan document (cairn.plan/1) that `cairn render` can draw.

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "engine/execution/twin_loop.h"
#include "engine/planning/plan.h"

namespace cairn::stones {
struct Stone;
}

namespace cairn::execution {

inline constexpr const char* kTwinResultsSchema = "cairn.twin-results/1";

nlohmann::json PhaseTimesToJson(const PhaseTimes& times);
nlohmann::json StepToJson(const StepRecord& step);
nlohmann::json RunToJson(const RunRecord& run);
nlohmann::json SummaryToJson(const TwinSummary& summary);
nlohmann::json SettingsToJson(const TwinSettings& settings);

/// One line per run: stones stacked, outcome, the cost of each placement
/// (F marks a failed one), time.
std::string FormatRunTable(const std::vector<RunRecord>& runs, int requested);
/// Stacked k of n, mean stacked, mean costs (against the paper's numbers).
std::string FormatSummary(const TwinSummary& summary, int requested);
/// Table II: mean (σ) seconds per step for pose search, detection,
/// manipulation, other, and total, beside the paper's.
std::string FormatTimingTable(const TwinSummary& summary);

/// The run's tower as a plan: each placement with its planned pose as `pose`
/// and the final true pose as `settled_pose`, status executed or failed;
/// `stones` the run's stones (index order of the record).
planning::Plan TowerPlan(const RunRecord& run, const std::vector<const stones::Stone*>& stones,
                         const TwinSettings& settings, const std::string& library);

}  // namespace cairn::execution
