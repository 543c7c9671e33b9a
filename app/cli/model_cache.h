#pragma once

// The detector's model cache on the command line: `--model-cache DIR` and
// `--no-model-cache` for every command that detects (detect, bench detect,
// stones prepare), and the one way they prepare a library's models.

#include <CLI/CLI.hpp>
#include <filesystem>
#include <string>
#include <vector>

#include "engine/perception/detector.h"
#include "engine/stones/stone_library.h"

namespace cairn::cli {

struct ModelCacheArgs {
  std::string folder;  ///< empty: the library's (perception::DefaultModelCache)
  bool off = false;
};

void AddModelCacheOptions(CLI::App* command, ModelCacheArgs& args);

/// The folder the cache options name for `library` (empty when off).
std::filesystem::path ModelCacheFolder(const stones::StoneLibrary& library,
                                       const ModelCacheArgs& args);

/// Prepares `detector`'s models through `cache` (empty: none) with a
/// progress bar on a terminal, each cache warning on stderr as "cairn:
/// warning: …".
perception::PreparationReport PrepareModels(perception::Detector& detector,
                                            const std::filesystem::path& cache);

/// Adds `library`'s stones (but those in `leave_out`) to `detector` and
/// prepares them through the cache (a progress bar on a terminal; each cache
/// warning on stderr as "cairn: warning: …").
/// @throws cairn::InputError "LIBRARY: no usable stones" when none can be added.
perception::PreparationReport PrepareLibraryModels(perception::Detector& detector,
                                                   const stones::StoneLibrary& library,
                                                   const std::string& library_name,
                                                   const ModelCacheArgs& cache,
                                                   const std::vector<std::string>& leave_out = {});

/// "66 models: 66 from the cache in 0.41 s", "66 models: 3 prepared, 63 from the cache in 2.10 s".
std::string DescribePreparation(const perception::PreparationReport& report);

}  // namespace cairn::cli
