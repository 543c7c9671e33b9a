// Child processes of a command (`cairn bench resources` measures them,
// `cairn explore --jobs` runs its workers in them): fork + exec of a
// program with its output in a log file, its input /dev/null.
#pragma once

#include <sys/types.h>

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace cairn::cli {

struct Child {
  pid_t pid = -1;
  std::filesystem::path log;
};

/// Starts `program` with `args` (argv[1..]) and `environment` set on top of
/// this process's, stdout and stderr into `log` (truncated).
/// @throws cairn::EnvironmentError when fork fails.
Child Spawn(const std::filesystem::path& program, const std::vector<std::string>& args,
            const std::filesystem::path& log,
            const std::vector<std::pair<std::string, std::string>>& environment = {});

/// This process's own executable (/proc/self/exe), to start more of itself.
std::filesystem::path SelfExecutable();

}  // namespace cairn::cli
