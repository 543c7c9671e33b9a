// `cairn bench grasps [LIB]`: how long a stone's grasps take (candidates from
// its mesh, then the reach and collision check on the tray and atop a 3-stone
// tower), how many stones have one, and how fast the cache loads.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "app/cli/commands.h"
#include "app/cli/plan_support.h"
#include "engine/core/error.h"
#include "engine/robot/cell.h"
#include "engine/robot/grasp.h"
#include "engine/robot/grasp_cache.h"
#include "engine/robot/grasp_trial.h"

namespace cairn::cli {
namespace {

struct BenchArgs {
  std::string library;
  std::string unit = "cm";
  std::string cell = CAIRN_SOURCE_DIR "/assets/cells/ur10_table.json";
};

void RunBench(const BenchArgs& args) {
  const std::string dir = args.library.empty() ? BenchLibrary() : args.library;
  const robot::Cell cell = robot::ReadCell(args.cell);
  const LoadedPool loaded = LoadPool(dir, "", args.unit);
  if (loaded.pool.size() < 4) throw InputError("library '" + dir + "': needs at least 4 stones");
  std::vector<robot::GraspSet> sets;
  std::vector<Eigen::Isometry3d> rests;
  for (const stones::Stone* stone : loaded.pool) {
    sets.push_back(robot::ComputeGraspCandidates(*stone, cell.gripper));
    rests.push_back(robot::SettleOnTable(*stone));
  }
  std::vector<const robot::GraspSet*> pointers;
  for (const robot::GraspSet& set : sets) pointers.push_back(&set);
  std::vector<double> candidates_s, check_s, total_s;
  int found = 0;
  for (size_t i = 0; i < loaded.pool.size(); ++i) {
    const robot::GraspTrial trial =
        robot::RunGraspTrial(cell, loaded.pool, rests, pointers, static_cast<int>(i));
    found += trial.answer.grasp.has_value();
    candidates_s.push_back(sets[i].seconds);
    check_s.push_back(trial.seconds);
    total_s.push_back(sets[i].seconds + trial.seconds);
  }
  // The cache: written once, then loaded (the second call's time).
  const std::filesystem::path cache =
      std::filesystem::temp_directory_path() /
      ("cairn-bench-grasps-" + std::to_string(::getpid()) + ".json");
  robot::LoadOrComputeGrasps(*loaded.library, cell.gripper, robot::GraspOptions{}, cache);
  const robot::LibraryGrasps again =
      robot::LoadOrComputeGrasps(*loaded.library, cell.gripper, robot::GraspOptions{}, cache);
  std::error_code error;
  const auto cache_bytes = std::filesystem::file_size(cache, error);
  std::filesystem::remove(cache, error);

  auto max = [](const std::vector<double>& v) { return *std::max_element(v.begin(), v.end()); };
  std::printf("grasps of %zu stones (%s, %s gripper, stroke %.3f m)\n", loaded.pool.size(),
              dir.c_str(), robot::ToString(cell.gripper.kind), cell.gripper.stroke);
  std::printf("%-24s %10s %10s\n", "per stone, ms", "median", "max");
  std::printf("%-24s %10.1f %10.1f\n", "candidates", 1000 * Median(candidates_s),
              1000 * max(candidates_s));
  std::printf("%-24s %10.1f %10.1f\n", "reach + collision check", 1000 * Median(check_s),
              1000 * max(check_s));
  std::printf("%-24s %10.1f %10.1f\n", "total", 1000 * Median(total_s), 1000 * max(total_s));
  std::printf("with a reachable, collision-free grasp: %d of %zu\n", found, loaded.pool.size());
  std::printf("cache: %.1f ms to load %d stones (%.1f MB)\n", 1000 * again.seconds, again.loaded,
              static_cast<double>(cache_bytes) / 1e6);
}

void AddGraspsBench(CLI::App& root) {
  auto args = std::make_shared<BenchArgs>();
  CLI::App* bench = BenchGroup(root).add_subcommand(
      "grasps", "Median time per stone to compute and check its grasps, and how many have one");
  bench->add_option("library", args->library,
                    "Stones (default: ../shared/stones/scanned/clean, else assets/stones/default)");
  bench->add_option("--unit", args->unit, "Unit of mesh files when importing a bare folder")
      ->capture_default_str();
  bench->add_option("--cell", args->cell, "cell file")->capture_default_str();
  bench->callback([args] { RunBench(*args); });
}

const CommandRegistration kGraspsBench(93, AddGraspsBench);

}  // namespace
}  // namespace cairn::cli
