#pragma once

#include <filesystem>
#include <string_view>

namespace cairn {

/// Writes `content` to `path` atomically: into a temporary file in the same
/// folder, flushed, then renamed over `path`. A reader sees the old file or
/// the new one, never a half-written one; on failure the old file is intact.
/// @throws cairn::InputError naming `path` when the folder is missing or not
///         writable, or the disk is full.
void WriteFileAtomically(const std::filesystem::path& path, std::string_view content);

/// Reads a whole file. @throws cairn::InputError naming `path` when it cannot be read.
std::string ReadFile(const std::filesystem::path& path);

}  // namespace cairn
