#pragma once

// The cell an approved plan is built in: which stones lie on the table, read
// from the library the plan was made from. `cairn execute` and `cairn
// simulate --plan` build the same cell, so that the same seed gives the same
// tower in both.

#include <filesystem>
#include <string>
#include <vector>

#include "engine/planning/plan.h"
#include "engine/stones/stone_library.h"

namespace cairn::execution {

/// The plan to build: a cairn.plan/1 file, or the plan inside a cairn.project/1.
/// @throws InputError naming the file when it is unreadable, not JSON, or neither.
planning::Plan ReadPlanOrProject(const std::filesystem::path& path);

/// Spare stones the cell holds beside the plan's placed ones, for
/// re-planning: the paper's table held 6 stones for a 4-stone tower. More
/// crowd the table (three rows per camera view instead of two), where the
/// detector was not validated and confuses similar stones.
inline constexpr int kCellSpareStones = 2;

/// The cell's stones, index order: the plan's placed stones in their order,
/// then up to kCellSpareStones more of its pool, while the table's
/// `table_slots` have room.
/// @throws InputError "<plan_source>: unknown stone 'id' …" when a placement
///   names a stone outside the plan's pool or the library lacks a stone;
///   "<plan_source>: made for another library: stone 'id' weighs …" when a
///   stone's mass differs by more than 1 %; when the placements do not fit
///   on the table, or a stone was refused; "<plan_source>: a wall plan; the
///   executor builds towers only so far …" for a wall's or cairn's plan.
std::vector<const stones::Stone*> CellStonesForPlan(const planning::Plan& plan,
                                                    const stones::StoneLibrary& library,
                                                    const std::string& plan_source,
                                                    const std::string& library_name,
                                                    int table_slots);

/// Fingerprint of the cell's stones (ids and masses): a journal is resumed
/// only with the library it was written for.
std::string CellFingerprint(const std::vector<const stones::Stone*>& stones);

}  // namespace cairn::execution
