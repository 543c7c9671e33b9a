#include "engine/execution/plan_cell.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "engine/core/error.h"
#include "engine/execution/journal.h"
#include "engine/project/project.h"
#include "engine/stones/stone.h"

namespace cairn::execution {

using nlohmann::json;

planning::Plan ReadPlanOrProject(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path.string() + ": cannot read the plan or project");
  json document;
  try {
    document = json::parse(in);
  } catch (const json::exception&) {
    throw InputError(path.string() + ": not valid JSON");
  }
  if (document.is_object() && document.value("schema", "") == project::kProjectSchema) {
    return project::ReadProject(path).plan;
  }
  return planning::ReadPlan(path);
}

// The stones of the cell, from the library, refusing a plan made for another
// library: every stone must be there and weigh what the plan says. The cell
// holds the plan's placed stones in their order, then the rest of its pool
// (spare stones for re-planning) while the table has room.
std::vector<const stones::Stone*> CellStonesForPlan(const planning::Plan& plan,
                                                    const stones::StoneLibrary& library,
                                                    const std::string& plan_file,
                                                    const std::string& library_dir,
                                                    int table_slots) {
  if (plan.structure.kind != "tower") {
    throw InputError(plan_file + ": a " + plan.structure.kind +
                     " plan; the executor builds towers only so far (walls and cairns are "
                     "planned and judged, not yet executed)");
  }
  std::vector<const planning::PlanStone*> order;
  for (const planning::Placement& p : plan.placements) {
    const planning::PlanStone* found = nullptr;
    for (const planning::PlanStone& planned : plan.stones) {
      if (planned.id == p.stone_id) found = &planned;
    }
    if (found == nullptr) {
      throw InputError(plan_file + ": unknown stone '" + p.stone_id + "' in placement " +
                       std::to_string(p.step) + " (not in the plan's stones)");
    }
    order.push_back(found);
  }
  for (const planning::PlanStone& planned : plan.stones) {
    if (std::find(order.begin(), order.end(), &planned) == order.end()) order.push_back(&planned);
  }
  if (static_cast<int>(plan.placements.size()) > table_slots) {
    throw InputError(plan_file + ": " + std::to_string(plan.placements.size()) +
                     " placements do not fit on the sim cell's table (" +
                     std::to_string(table_slots) + " slots)");
  }
  const size_t room =
      std::min<size_t>(static_cast<size_t>(table_slots), plan.placements.size() + kCellSpareStones);
  if (order.size() > room) order.resize(room);
  std::vector<const stones::Stone*> stones;
  for (const planning::PlanStone* planned_stone : order) {
    const planning::PlanStone& planned = *planned_stone;
    const stones::Stone* found = nullptr;
    for (const stones::Stone& stone : library.stones()) {
      if (stone.id == planned.id) found = &stone;
    }
    if (found == nullptr) {
      throw InputError(plan_file + ": unknown stone '" + planned.id + "': not in library " +
                       library_dir);
    }
    if (found->status == stones::StoneStatus::kRefused) {
      throw InputError(plan_file + ": stone '" + planned.id + "' was refused by library " +
                       library_dir + ": " + found->refusal);
    }
    const double mass = found->mass.mass;
    if (planned.mass > 0.0 && std::abs(mass - planned.mass) > 0.01 * planned.mass) {
      char why[256];
      std::snprintf(why, sizeof why,
                    ": made for another library: stone '%s' weighs %.3f kg in the plan, %.3f kg "
                    "in %s",
                    planned.id.c_str(), planned.mass, mass, library_dir.c_str());
      throw InputError(plan_file + why);
    }
    stones.push_back(found);
  }
  return stones;
}

std::string CellFingerprint(const std::vector<const stones::Stone*>& stones) {
  std::string text;
  for (const stones::Stone* stone : stones) {
    char entry[160];
    std::snprintf(entry, sizeof entry, "%s:%.6f;", stone->id.c_str(), stone->mass.mass);
    text += entry;
  }
  return Fingerprint(text);
}

}  // namespace cairn::execution
