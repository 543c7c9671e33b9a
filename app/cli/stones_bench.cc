// `cairn bench stones`: how long the stone pipeline takes per scanned stone.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "app/cli/commands.h"
#include "app/cli/plan_support.h"
#include "engine/core/error.h"
#include "engine/geometry/convex_hull.h"
#include "engine/geometry/mass_properties.h"
#include "engine/geometry/mesh_io.h"
#include "engine/geometry/mesh_repair.h"
#include "engine/geometry/mesh_simplify.h"
#include "engine/geometry/mesh_validation.h"
#include "engine/stones/stone_library.h"

namespace cairn::cli {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double Milliseconds(Clock::time_point start, Clock::time_point end) {
  return std::chrono::duration<double, std::milli>(end - start).count();
}

double Percentile(std::vector<double> values, double fraction) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  return values[std::min(values.size() - 1, static_cast<size_t>(fraction * values.size()))];
}

struct BenchArgs {
  std::string dir = std::string(CAIRN_SOURCE_DIR) + "/../shared/stones/scanned/clean";
  std::string unit = "cm";
  int faces = 500;
  int repeat = 3;
};

void RunBench(const BenchArgs& args) {
  std::vector<fs::path> files;
  std::error_code error;
  for (const auto& item : fs::directory_iterator(args.dir, error)) {
    if (item.is_regular_file() && item.path().extension() == ".obj") files.push_back(item.path());
  }
  if (error || files.empty()) throw InputError(args.dir + ": no .obj files to benchmark");
  std::sort(files.begin(), files.end());
  stones::ImportOptions options;
  options.unit = args.unit;
  options.simulation_faces = args.faces;
  const double scale = geometry::UnitScale(args.unit);

  // Per stone, the best of `repeat` runs of each stage (the least disturbed
  // by other work on the machine), then the median over stones.
  std::map<std::string, std::vector<double>> stage_ms;
  const char* kStages[] = {"import",   "validate+repair", "mass properties",
                           "decimate", "convex hull",     "whole pipeline"};
  int refused = 0;
  for (const auto& file : files) {
    std::map<std::string, double> best;
    for (const char* stage : kStages) best[stage] = 1e300;
    for (int run = 0; run < std::max(1, args.repeat); ++run) {
      auto t0 = Clock::now();
      geometry::TriangleMesh mesh = geometry::ImportMesh(file, scale);
      auto t1 = Clock::now();
      const geometry::MeshDefects defects = geometry::ValidateMesh(mesh);
      if (!defects.IsValidSolid()) {
        geometry::MeshRepairReport report;
        mesh = geometry::RepairMesh(mesh, &report);
      }
      auto t2 = Clock::now();
      if (mesh.empty()) break;
      const geometry::MassProperties mass = geometry::ComputeMassProperties(mesh, 2600.0);
      auto t3 = Clock::now();
      const geometry::TriangleMesh simulation = geometry::SimplifyMesh(mesh, args.faces);
      auto t4 = Clock::now();
      const geometry::TriangleMesh hull = geometry::ComputeConvexHull(simulation.vertices);
      auto t5 = Clock::now();
      const stones::Stone stone = stones::ImportStone(file, options);
      auto t6 = Clock::now();
      if (stone.status == stones::StoneStatus::kRefused && run == 0) ++refused;
      (void)mass;
      (void)hull;
      best["import"] = std::min(best["import"], Milliseconds(t0, t1));
      best["validate+repair"] = std::min(best["validate+repair"], Milliseconds(t1, t2));
      best["mass properties"] = std::min(best["mass properties"], Milliseconds(t2, t3));
      best["decimate"] = std::min(best["decimate"], Milliseconds(t3, t4));
      best["convex hull"] = std::min(best["convex hull"], Milliseconds(t4, t5));
      best["whole pipeline"] = std::min(best["whole pipeline"], Milliseconds(t5, t6));
    }
    for (const char* stage : kStages) {
      if (best[stage] < 1e300) stage_ms[stage].push_back(best[stage]);
    }
  }

  // Loading the saved library: what the planner pays on every run.
  const fs::path library_dir =
      fs::temp_directory_path() / ("cairn-bench-stones-" + std::to_string(::getpid()));
  const stones::StoneLibrary library = stones::StoneLibrary::ImportDirectory(args.dir, options);
  library.Save(library_dir);
  double best_load = 1e300;
  for (int run = 0; run < std::max(1, args.repeat); ++run) {
    auto t0 = Clock::now();
    const stones::StoneLibrary loaded = stones::StoneLibrary::Load(library_dir);
    best_load = std::min(best_load, Milliseconds(t0, Clock::now()));
  }
  fs::remove_all(library_dir, error);

  std::printf("stones: %zu files from %s (unit %s, %d simulation faces, best of %d runs each)\n",
              files.size(), args.dir.c_str(), args.unit.c_str(), args.faces, args.repeat);
  std::printf("%-18s %10s %10s %10s\n", "stage", "median_ms", "p90_ms", "max_ms");
  for (const char* stage : kStages) {
    const auto& values = stage_ms[stage];
    std::printf("%-18s %10.3f %10.3f %10.3f\n", stage, Median(values), Percentile(values, 0.9),
                values.empty() ? 0.0 : *std::max_element(values.begin(), values.end()));
  }
  std::printf("library load (%zu stones, cached): %.1f ms total, %.3f ms per stone\n",
              library.stones().size(), best_load, best_load / library.stones().size());
  if (refused > 0) std::printf("refused: %d\n", refused);
}

void AddStonesBench(CLI::App& root) {
  auto args = std::make_shared<BenchArgs>();
  CLI::App* bench = BenchGroup(root).add_subcommand(
      "stones", "Median time per scanned stone to import, repair, compute properties and decimate");
  bench->add_option("--dir", args->dir, "folder of .obj stones")->capture_default_str();
  bench->add_option("--unit", args->unit, "unit of the files")->capture_default_str();
  bench->add_option("--faces", args->faces, "simulation face budget")->capture_default_str();
  bench->add_option("--repeat", args->repeat, "runs per stone (the best is kept)")
      ->capture_default_str();
  bench->callback([args] { RunBench(*args); });
}

const CommandRegistration kStonesBench(90, AddStonesBench);

}  // namespace
}  // namespace cairn::cli
