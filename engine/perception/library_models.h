#pragma once

#include <filesystem>
#include <string>

#include "engine/perception/detector.h"
#include "engine/stones/stone_library.h"

namespace cairn::perception {

/// Adds every usable (not refused) stone of `library` to `detector`: its own
/// model point cloud when the manifest names one, else its mesh sampled.
/// Returns how many were added.
int AddLibraryModels(Detector& detector, const stones::StoneLibrary& library);

}  // namespace cairn::perception
