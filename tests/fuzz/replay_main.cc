// cairn_fuzz_replay TARGET PATH...: runs fuzz target TARGET over every file
// under each PATH (a file or a folder, recursively, in name order), as the
// normal test suite's check that the seed corpus and every kept regression
// still pass. Exit status 1, naming the file, when an input throws what the
// target does not expect; a crash is a crash.
#include <algorithm>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

#include "tests/fuzz/fuzz_target.h"

namespace fs = std::filesystem;

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: cairn_fuzz_replay TARGET PATH...\n");
    return 2;
  }
  const cairn::fuzz::TargetFunction target = cairn::fuzz::FindTarget(argv[1]);
  if (target == nullptr) {
    std::fprintf(stderr, "cairn_fuzz_replay: no target named %s\n", argv[1]);
    return 2;
  }
  std::vector<fs::path> files;
  for (int i = 2; i < argc; ++i) {
    const fs::path path = argv[i];
    if (fs::is_directory(path)) {
      for (const fs::directory_entry& entry : fs::recursive_directory_iterator(path)) {
        if (entry.is_regular_file()) files.push_back(entry.path());
      }
    } else if (fs::is_regular_file(path)) {
      files.push_back(path);
    } else {
      std::fprintf(stderr, "cairn_fuzz_replay: %s: no such file or folder\n", argv[i]);
      return 2;
    }
  }
  std::sort(files.begin(), files.end());
  if (files.empty()) {
    std::fprintf(stderr, "cairn_fuzz_replay: %s: no inputs\n", argv[1]);
    return 2;
  }
  for (const fs::path& file : files) {
    std::ifstream in(file, std::ios::binary);
    const std::vector<char> bytes((std::istreambuf_iterator<char>(in)),
                                  std::istreambuf_iterator<char>());
    try {
      target(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
    } catch (const std::exception& error) {
      std::fprintf(stderr, "cairn_fuzz_replay: %s: %s: unexpected exception: %s\n", argv[1],
                   file.string().c_str(), error.what());
      return 1;
    }
  }
  std::printf("%s: %zu inputs, none crashed\n", argv[1], files.size());
  return 0;
}
