// What `cairn verify` computes, shared with `cairn bench verify`.
#pragma once

#include <optional>
#include <string>

#include "engine/analysis/equilibrium.h"
#include "engine/analysis/verdict.h"
#include "engine/planning/plan.h"

namespace cairn::cli {

/// A plan judged again from its settled poses.
struct VerifyOutcome {
  planning::Plan plan;
  analysis::BlockStructure structure;
  /// The full analysis, when asked (its verdict is also in `verdicts`).
  std::optional<analysis::EquilibriumResult> equilibrium;
  /// Every judge asked, as a plan records them.
  analysis::TowerVerdicts verdicts;
};

/// Reads `plan_path`, loads its stones from `library` and judges the tower
/// by `engine`: "equilibrium", "bullet", "mujoco" or "all".
/// @throws InputError, one line naming the input: an unknown engine, a plan
///   that cannot be read or has no placements, a placement without a
///   settled pose, a stone the library lacks, stones that interpenetrate.
VerifyOutcome VerifyPlan(const std::string& plan_path, const std::string& library,
                         const std::string& engine, const std::string& unit);

}  // namespace cairn::cli
