#pragma once

// `cairn explore merge`: what the tasks of a sweep wrote, collected and
// ranked into OUT/results.json, OUT/results.csv and OUT/index.html (the
// gallery's contact sheet is drawn by the render layer). Merging reads only
// the task folders, so it can run at any time, as often as wanted, while
// tasks are still running elsewhere.

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "engine/explore/sweep.h"
#include "engine/explore/task.h"

namespace cairn::explore {

inline constexpr const char* kSweepResultsSchema = "cairn.explore-results/1";

struct SweepResults {
  int total = 0;                     ///< tasks in the sweep
  std::vector<TaskOutcome> ranked;   ///< finished tasks, best first (TaskOutcome::RanksBefore)
  std::vector<std::string> missing;  ///< ids of tasks with no (current) result
  /// Result files that could not be read (id: message); those tasks are
  /// also missing, to be run again.
  std::vector<std::string> unreadable;

  /// Finished tasks whose plan is complete and standing (TaskOutcome::Standing).
  int StandingCount() const;
};

/// Reads every task's result.json in `out` (TaskDone's rule: a result
/// made by another spec's task counts as missing) and ranks them.
SweepResults CollectResults(const std::vector<ExploreTask>& tasks,
                            const std::filesystem::path& out);

/// results.json: the spec, the counts, the missing ids, and every result in
/// rank order with its rank.
nlohmann::json ResultsToJson(const SweepSpec& spec, const SweepResults& results);

/// One row per finished task, rank order, with a header row (RFC 4180
/// quoting).
std::string ResultsCsv(const SweepResults& results);

/// The gallery page: every finished task's thumbnail, verdicts and measures
/// in a table whose columns sort on a click, the missing tasks listed, the
/// contact sheet at `sheet` (relative to the page; empty: none), under
/// `title`. One file, no external assets: it opens from a cluster's shared
/// folder as it is.
std::string GalleryHtml(const SweepSpec& spec, const SweepResults& results,
                        const std::string& sheet, const std::string& title);

}  // namespace cairn::explore
