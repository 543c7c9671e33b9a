#pragma once

// One fuzz target: a function that reads one input the way Cairn reads it
// from a user or a machine. CAIRN_FUZZ_TARGET(name) { ... } defines it and
// registers it by name, so that the same code runs under libFuzzer (one
// binary per target, `make fuzz`) and in the normal test suite, where
// `cairn_fuzz_replay` runs every target over its seed corpus and its kept
// regressions (tests/fuzz/corpus/NAME, tests/fuzz/regressions/NAME).
//
// A target returns normally for every input Cairn refuses the documented
// way (InputError, ProtocolError: one line naming the input); anything else
// — a crash, a sanitizer report, an undocumented exception, a hang — is a
// finding.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>

namespace cairn::fuzz {

using TargetFunction = void (*)(const std::uint8_t* data, std::size_t size);

/// Registers `function` as target `name` (at static initialisation).
bool RegisterTarget(const char* name, TargetFunction function);
/// The target named `name`, or nullptr.
TargetFunction FindTarget(const std::string& name);

/// Writes the input to a scratch file of this process (in /dev/shm when it
/// exists: fuzzing writes one per execution) ending in `name`, and returns
/// its path. The readers under test take paths, as Cairn's commands do.
std::filesystem::path ScratchFile(const std::uint8_t* data, std::size_t size,
                                  const std::string& name);
/// A scratch folder of this process, emptied.
std::filesystem::path ScratchFolder(const std::string& name);

}  // namespace cairn::fuzz

#define CAIRN_FUZZ_TARGET(name)                                                   \
  static void CairnFuzzTarget_##name(const std::uint8_t* data, std::size_t size); \
  [[maybe_unused]] static const bool cairn_fuzz_registered_##name =               \
      ::cairn::fuzz::RegisterTarget(#name, &CairnFuzzTarget_##name);              \
  static void CairnFuzzTarget_##name(const std::uint8_t* data, std::size_t size)
