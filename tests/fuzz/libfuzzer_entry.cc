// libFuzzer's entry for the one target this binary is built for
// (CAIRN_FUZZ_NAME, set by tests/fuzz/CMakeLists.txt).
#include <cstdio>
#include <cstdlib>

#include "tests/fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const cairn::fuzz::TargetFunction target = [] {
    const cairn::fuzz::TargetFunction found = cairn::fuzz::FindTarget(CAIRN_FUZZ_NAME);
    if (found == nullptr) {
      std::fprintf(stderr, "fuzz: no target named %s\n", CAIRN_FUZZ_NAME);
      std::abort();
    }
    return found;
  }();
  target(data, size);
  return 0;
}
