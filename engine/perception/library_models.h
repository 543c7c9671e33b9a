#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "engine/perception/detector.h"
#include "engine/stones/stone_library.h"

namespace cairn::perception {

/// Adds every usable (not refused) stone of `library` to `detector`: its own
/// model point cloud when the manifest names one, else its mesh (sampled at
/// Prepare), except those whose ids are in `leave_out` (stones the detector
/// is to meet as unscanned). Returns how many were added.
int AddLibraryModels(Detector& detector, const stones::StoneLibrary& library,
                     const std::vector<std::string>& leave_out = {});

/// Where a library's prepared detector models are kept: "models" in its
/// cache folder (stones::LibraryCacheFolder: LIBRARY/cache for a library
/// folder, the user's cache for a bare folder of meshes); empty for a
/// library built in memory.
std::filesystem::path DefaultModelCache(const stones::StoneLibrary& library);

}  // namespace cairn::perception
