// The paper's protocol on real scanned stones: 11 seeded runs, 4 stones
// planned from a pool of 6 drawn from ../shared/stones/scanned/clean.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "engine/planning/random.h"
#include "engine/planning/tower_planner.h"
#include "engine/stones/stone_library.h"

namespace cairn::planning {
namespace {

namespace fs = std::filesystem;

const fs::path kClean = fs::path(CAIRN_SHARED_DIR) / "stones" / "scanned" / "clean";

// Imports scanned stones on first use (centimetres → metres), cached.
const stones::Stone& Scanned(int index) {
  static std::map<int, stones::Stone> cache;
  auto it = cache.find(index);
  if (it == cache.end()) {
    char name[32];
    std::snprintf(name, sizeof name, "stone_%03d.obj", index);
    stones::ImportOptions options;
    options.unit = "cm";
    it = cache.emplace(index, stones::ImportStone(kClean / name, options)).first;
  }
  return it->second;
}

// Six distinct stones out of the 66, drawn by `run`.
std::vector<const stones::Stone*> DrawPool(int run, int size) {
  CandidateRandom random = CandidateRandom::FromKeys({0xC1EA4ULL, static_cast<uint64_t>(run)});
  std::vector<int> chosen;
  while (static_cast<int>(chosen.size()) < size) {
    const int index = static_cast<int>(random.Uniform() * 66.0);
    if (std::find(chosen.begin(), chosen.end(), index) == chosen.end()) chosen.push_back(index);
  }
  std::vector<const stones::Stone*> pool;
  for (int index : chosen) pool.push_back(&Scanned(index));
  return pool;
}

// The default parameters, or with CAIRN_SCANNED_SET="key=value,key=value"
// changed, to measure a variant on the same protocol (docs/stability.md).
PlannerParameters ProtocolParameters() {
  PlannerParameters parameters = PlannerParameters::Default();
  const char* set = std::getenv("CAIRN_SCANNED_SET");
  std::stringstream items(set != nullptr ? set : "");
  std::string item;
  while (std::getline(items, item, ',')) {
    const auto equals = item.find('=');
    if (equals == std::string::npos) continue;
    parameters.Set(item.substr(0, equals), item.substr(equals + 1));
    std::printf("protocol variant: %s\n", item.c_str());
  }
  parameters.Validate();
  return parameters;
}

// The protocol: 11 runs, each planning 4 stones from its own pool of 6.
// Prints one line per run; checks that every complete tower is vertical
// (each stone touches the one below and the one above, nothing else).
// Returns how many runs placed all 4 stones and stood by every judge
// (Bullet, MuJoCo, equilibrium with a load factor of at least 0.05).
int RunProtocol() {
  int stands = 0;
  int complete = 0;
  std::vector<double> load_factors;  // of the complete towers
  for (int run = 0; run < 11; ++run) {
    const std::vector<const stones::Stone*> pool = DrawPool(run, 6);
    TowerRequest request;
    request.library = kClean.string();
    request.count = 4;
    request.seed = static_cast<unsigned long long>(run);
    request.threads = 0;
    request.record_timing = false;
    request.parameters = ProtocolParameters();
    std::string why;
    const Plan plan = PlanTower(pool, request, [&](const StepEvent& event) {
      if (event.kind != StepEvent::Kind::kNoPose) return;
      why = "step " + std::to_string(event.step) + " rejections:";
      for (const auto& [reason, n] : event.search.summary.rejections) {
        why += " " + reason + "=" + std::to_string(n);
      }
    });
    const bool all_placed = plan.outcome == "complete";
    complete += all_placed ? 1 : 0;
    // Issue 16: it stands in Bullet and in MuJoCo and is in equilibrium with
    // a lateral load factor of at least 0.05 (about 3 degrees of tilt).
    const bool judged_standing = all_placed && StandsByEveryJudge(plan) &&
                                 plan.equilibrium.evaluated && plan.equilibrium.load_factor >= 0.05;
    stands += judged_standing ? 1 : 0;
    if (all_placed) load_factors.push_back(plan.equilibrium.load_factor);
    double worst_move = 0.0;
    double worst_turn = 0.0;
    for (const auto& s : plan.stability.stones) {
      worst_move = std::max(worst_move, s.max_displacement);
      worst_turn = std::max(worst_turn, s.max_rotation);
    }
    double mujoco_move = 0.0;
    for (const auto& s : plan.mujoco_stability.stones) {
      mujoco_move = std::max(mujoco_move, s.max_displacement);
    }
    std::printf(
        "run %2d: %zu placed (%s, %d backtracks), Bullet %s (max move %.2f mm, turn %.2f deg), "
        "MuJoCo %s (%.2f mm), equilibrium %s, load factor %.3f; costs",
        run, plan.placements.size(), plan.outcome.c_str(), plan.backtracks,
        plan.stability.stands ? "stands" : "falls", worst_move * 1e3, worst_turn * 180.0 / M_PI,
        plan.mujoco_stability.stands ? "stands" : "falls", mujoco_move * 1e3,
        plan.equilibrium.feasible ? "yes" : "NO", plan.equilibrium.load_factor);
    for (const auto& p : plan.placements) std::printf(" %.2f", p.cost.total);
    std::printf("\n        pool");
    for (const stones::Stone* stone : pool) std::printf(" %s", stone->id.c_str());
    std::printf("%s%s\n", why.empty() || all_placed ? "" : "; last failure ",
                all_placed ? "" : why.c_str());
    if (all_placed) {
      const auto contacts =
          StackContacts(PlanningContext(pool, request.parameters), StackFromPlan(plan, pool));
      for (size_t i = 1; i < contacts.size(); ++i) {
        std::vector<int> expected{static_cast<int>(i) - 1};
        if (i + 1 < contacts.size()) expected.push_back(static_cast<int>(i) + 1);
        EXPECT_EQ(contacts[i], expected) << "run " << run << " stone " << i;
      }
    }
  }
  std::sort(load_factors.begin(), load_factors.end());
  const double median =
      load_factors.empty()
          ? 0.0
          : (load_factors[(load_factors.size() - 1) / 2] + load_factors[load_factors.size() / 2]) /
                2.0;
  std::printf(
      "stands by every judge with a load factor >= 0.05 in %d of 11 runs (%d complete; median "
      "load factor %.3f); the paper's robot: 2 of 11\n",
      stands, complete, median);
  return stands;
}

// The acceptance target: at least 10 of 11 (the paper's real robot: 2 of
// 11), judged by Bullet, MuJoCo and the equilibrium (issue 16). Measured
// 10 of 11 by Bullet alone before issue 16 (before resting orientations,
// the top term and the backtracking tower search: 1 of 11).
TEST(ScannedTower, ElevenSeededRunsOfFourFromSixStandInAtLeastTen) {
  if (!fs::is_directory(kClean)) GTEST_SKIP() << kClean << " missing";
  const int stands = RunProtocol();
  RecordProperty("stands", stands);
  EXPECT_GE(stands, 10);
}

}  // namespace
}  // namespace cairn::planning
