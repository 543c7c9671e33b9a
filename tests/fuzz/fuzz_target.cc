#include "tests/fuzz/fuzz_target.h"

#include <unistd.h>

#include <fstream>
#include <map>
#include <stdexcept>
#include <system_error>

namespace cairn::fuzz {
namespace {

std::map<std::string, TargetFunction>& Targets() {
  static std::map<std::string, TargetFunction> targets;  // built before main
  return targets;
}

// The process's scratch folder, removed when the process exits normally (a
// crash leaves it, with the input that crashed, for a look).
struct ProcessScratch {
  std::filesystem::path path;
  ProcessScratch() {
    std::error_code error;
    const std::filesystem::path shm = "/dev/shm";
    const std::filesystem::path base =
        std::filesystem::is_directory(shm, error) ? shm : std::filesystem::temp_directory_path();
    path = base / ("cairn-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(path);
  }
  ~ProcessScratch() {
    std::error_code ignored;
    std::filesystem::remove_all(path, ignored);
  }
};

const std::filesystem::path& ProcessFolder() {
  static const ProcessScratch scratch;
  return scratch.path;
}

}  // namespace

bool RegisterTarget(const char* name, TargetFunction function) {
  Targets()[name] = function;
  return true;
}

TargetFunction FindTarget(const std::string& name) {
  const auto found = Targets().find(name);
  return found == Targets().end() ? nullptr : found->second;
}

std::filesystem::path ScratchFile(const std::uint8_t* data, std::size_t size,
                                  const std::string& name) {
  const std::filesystem::path path = ProcessFolder() / name;
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  if (!out) throw std::runtime_error("fuzz: cannot write the scratch file " + path.string());
  return path;
}

std::filesystem::path ScratchFolder(const std::string& name) {
  const std::filesystem::path path = ProcessFolder() / name;
  std::filesystem::remove_all(path);
  std::filesystem::create_directories(path);
  return path;
}

}  // namespace cairn::fuzz
