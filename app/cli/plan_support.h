// Shared by `cairn plan` and `cairn bench plan`: loading a pool of stones.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "engine/planning/plan.h"
#include "engine/stones/stone_library.h"

namespace cairn::cli {

struct LoadedPool {
  std::unique_ptr<stones::StoneLibrary> library;
  std::vector<const stones::Stone*> pool;  ///< into *library
};

/// Loads `dir` (a library with manifest.json, or a bare folder of meshes in
/// `unit`) and picks `pool_csv` ("id,id,…"; empty: every usable stone).
/// @throws InputError: "library 'DIR': no such folder", an unknown id, a
///   refused stone in the pool, or an empty pool.
LoadedPool LoadPool(const std::string& dir, const std::string& pool_csv, const std::string& unit);

/// True for the mesh file extensions the importer reads.
bool MeshExtension(const std::filesystem::path& path);

/// The first `count` stone ids of `dir` (manifest order, or sorted file
/// stems of a bare folder). @throws InputError when `dir` is not a folder.
std::vector<std::string> FirstStoneIds(const std::string& dir, int count);

/// Highest point (m) of a placed stone's collision hull at its settled pose.
double TopOfStone(const LoadedPool& loaded, const planning::Placement& placement);

/// The median of `values` (0 for none): what every benchmark reports.
double Median(std::vector<double> values);

/// The stones benchmarks run on: ../shared/stones/scanned/clean beside the
/// source tree when present, else assets/stones/default.
std::string BenchLibrary();

}  // namespace cairn::cli
