#include "app/cli/child_process.h"

#include <fcntl.h>
#include <unistd.h>

#include <cstdlib>

#include "engine/core/error.h"

namespace cairn::cli {

Child Spawn(const std::filesystem::path& program, const std::vector<std::string>& args,
            const std::filesystem::path& log,
            const std::vector<std::pair<std::string, std::string>>& environment) {
  Child child;
  child.log = log;
  child.pid = fork();
  if (child.pid < 0) throw EnvironmentError("fork failed starting " + program.string());
  if (child.pid == 0) {
    const int out = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int in = open("/dev/null", O_RDONLY);
    dup2(in, 0);
    dup2(out, 1);
    dup2(out, 2);
    for (const auto& [name, value] : environment) setenv(name.c_str(), value.c_str(), 1);
    std::vector<std::string> copy = args;
    std::string name = program.string();
    std::vector<char*> argv{name.data()};
    for (std::string& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(name.c_str(), argv.data());
    _exit(127);
  }
  return child;
}

std::filesystem::path SelfExecutable() {
  std::error_code error;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", error);
  if (error) throw EnvironmentError("cannot find this program's own file (/proc/self/exe)");
  return self;
}

}  // namespace cairn::cli
