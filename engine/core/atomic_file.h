#pragma once

#include <filesystem>
#include <string_view>

namespace cairn {

/// Writes `content` to `path` atomically: into a temporary file in the same
/// folder ("<name>.tmp-<pid>"), flushed to disk, then renamed over `path`,
/// and the folder flushed. A reader sees the old file or the new one, never
/// a half-written one; on failure, or when the process is killed at any
/// moment, the old file is intact. Temporaries that killed writers left of
/// the same file are removed. Every file Cairn writes goes through here,
/// but the append-only execution journal (journal.h) and the emulator's
/// traffic record (tests/core/atomic_file_test.cc holds the list).
/// @throws cairn::InputError naming `path` when the folder is missing or not
///         writable, or the disk is full.
void WriteFileAtomically(const std::filesystem::path& path, std::string_view content);

/// Reads a whole file. @throws cairn::InputError naming `path` when it cannot be read.
std::string ReadFile(const std::filesystem::path& path);

}  // namespace cairn
