#pragma once
// A small generated stone library for the studio tests: deterministic (fixed
// seed), written once per build folder, independent of the shipped assets so
// that reference screenshots do not move when assets/stones/default changes.
#include <filesystem>
#include <mutex>

#include "engine/stones/stone_generator.h"

namespace cairn::studio::testing {

inline std::filesystem::path TestLibraryFolder() {
  static std::once_flag once;
  static std::filesystem::path folder =
      std::filesystem::path(CAIRN_BINARY_DIR) / "test-output" / "studio" / "library-6";
  std::call_once(once, [] {
    if (std::filesystem::exists(folder / "manifest.json")) return;
    stones::GenerateOptions options;
    options.count = 6;
    options.seed = 1;
    options.style = stones::StoneStyle::kLimestone;
    stones::GenerateLibrary(options).Save(folder);
  });
  return folder;
}

}  // namespace cairn::studio::testing
