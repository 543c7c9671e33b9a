// The paper's protocol on real scanned stones: 11 seeded runs, 4 stones
// planned from a pool of 6 drawn from ../shared/stones/scanned/clean.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>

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

// The protocol: 11 runs, each planning 4 stones from its own pool of 6.
// Prints one line per run; checks that every complete tower is vertical
// (each stone touches the one below and the one above, nothing else).
// Returns how many runs placed all 4 stones and stood.
int RunProtocol() {
  int stands = 0;
  int complete = 0;
  for (int run = 0; run < 11; ++run) {
    const std::vector<const stones::Stone*> pool = DrawPool(run, 6);
    TowerRequest request;
    request.library = kClean.string();
    request.count = 4;
    request.seed = static_cast<unsigned long long>(run);
    request.threads = 0;
    request.record_timing = false;
    std::string why;
    const Plan plan = PlanTower(
        pool, request, [&](const Placement& placement, const PlacementSearchResult& result) {
          if (result.found) return;
          why = "step " + std::to_string(placement.step) + " rejections:";
          for (const auto& [reason, n] : placement.candidates.rejections) {
            why += " " + reason + "=" + std::to_string(n);
          }
        });
    const bool all_placed = plan.outcome == "complete";
    complete += all_placed ? 1 : 0;
    stands += (all_placed && plan.stability.stands) ? 1 : 0;
    double worst_move = 0.0;
    double worst_turn = 0.0;
    for (const auto& s : plan.stability.stones) {
      worst_move = std::max(worst_move, s.max_displacement);
      worst_turn = std::max(worst_turn, s.max_rotation);
    }
    std::printf(
        "run %2d: %zu placed (%s, %d backtracks), %s, max move %.2f mm, max turn %.2f deg, costs",
        run, plan.placements.size(), plan.outcome.c_str(), plan.backtracks,
        plan.stability.stands ? "stands" : "falls", worst_move * 1e3, worst_turn * 180.0 / M_PI);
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
  std::printf("stands in %d of 11 runs (%d complete); the paper's robot: 2 of 11\n", stands,
              complete);
  return stands;
}

// The acceptance target: at least 10 of 11 (the paper's real robot: 2 of
// 11). Measured 10 of 11 (before resting orientations, the top term and the
// backtracking tower search: 1 of 11).
TEST(ScannedTower, ElevenSeededRunsOfFourFromSixStandInAtLeastTen) {
  if (!fs::is_directory(kClean)) GTEST_SKIP() << kClean << " missing";
  const int stands = RunProtocol();
  RecordProperty("stands", stands);
  EXPECT_GE(stands, 10);
}

}  // namespace
}  // namespace cairn::planning
