// Shared by `cairn explore` and `cairn bench explore`: a sweep's output
// folder and its merge.
#pragma once

#include <filesystem>

#include "engine/explore/results.h"
#include "engine/explore/sweep.h"

namespace cairn::cli {

/// Makes `out` the folder of `spec`'s sweep: OUT/tasks and OUT/spec.json
/// (the spec, its library made absolute, which `cairn explore merge` reads).
/// @throws InputError when `out` already holds another sweep.
void ClaimSweepFolder(const explore::SweepSpec& spec, const std::filesystem::path& out);

/// `cairn explore merge OUT`: writes results.json, results.csv,
/// gallery.png (when the font can be read) and index.html; prints a summary
/// and what is missing when `print`.
/// @throws InputError when `out` is not a sweep's folder.
explore::SweepResults MergeSweep(const std::filesystem::path& out, bool print);

}  // namespace cairn::cli
