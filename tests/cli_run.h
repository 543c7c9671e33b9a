#pragma once

// Runs the built `cairn` as a user would, for the CLI tests of every area.

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace cairn::testing {

struct CliRun {
  int code = 0;  ///< exit status, -1 when it did not exit normally
  std::string output;
};

/// `cairn ARGUMENTS` (a shell command line) with its standard output and,
/// unless `with_stderr` is false, its standard error.
inline CliRun Cairn(const std::string& arguments, bool with_stderr = true) {
  const std::string command = std::string(CAIRN_BINARY_DIR) + "/bin/cairn " + arguments +
                              (with_stderr ? " 2>&1" : " 2>/dev/null");
  CliRun run;
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return {-1, "popen failed"};
  std::array<char, 4096> buffer{};
  while (fgets(buffer.data(), buffer.size(), pipe) != nullptr) run.output += buffer.data();
  const int status = pclose(pipe);
  run.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return run;
}

/// Starts `cairn ARGS` without a shell, standard input from `input` (a file,
/// or /dev/null), standard output and error into `log`; returns its pid, for
/// tests that kill it or run another process beside it.
inline pid_t SpawnCairn(const std::vector<std::string>& args, const std::filesystem::path& log,
                        const std::filesystem::path& input = "/dev/null") {
  const pid_t pid = fork();
  if (pid == 0) {
    const int in = open(input.c_str(), O_RDONLY);
    const int out = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(in, 0);
    dup2(out, 1);
    dup2(out, 2);
    std::string program = std::string(CAIRN_BINARY_DIR) + "/bin/cairn";
    std::vector<std::string> copy = args;
    std::vector<char*> argv{program.data()};
    for (std::string& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(program.c_str(), argv.data());
    _exit(127);
  }
  return pid;
}

/// The exit code of `pid`, or 128 + the signal that ended it.
inline int WaitExit(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

/// A whole file ("" when it cannot be read).
inline std::string ReadText(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

}  // namespace cairn::testing
