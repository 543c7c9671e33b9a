#pragma once

// Runs the built `cairn` as a user would, for the CLI tests of every area.

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <string>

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

}  // namespace cairn::testing
