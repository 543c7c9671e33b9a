#pragma once
// Runs cairn-studio as a child process for the scripted tests.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "engine/core/atomic_file.h"

namespace cairn::studio::testing {

// Copies `script` to `out`/script.txt with @LIBRARY@ replaced by `library`.
inline std::filesystem::path PrepareScript(const std::filesystem::path& script,
                                           const std::filesystem::path& library,
                                           const std::filesystem::path& out) {
  std::string text = ReadFile(script);
  for (size_t at = text.find("@LIBRARY@"); at != std::string::npos; at = text.find("@LIBRARY@")) {
    text.replace(at, 9, library.string());
  }
  const std::string cell =
      (std::filesystem::path(CAIRN_SOURCE_DIR) / "assets/cells/ur10_table.json").string();
  for (size_t at = text.find("@CELL@"); at != std::string::npos; at = text.find("@CELL@")) {
    text.replace(at, 6, cell);
  }
  std::filesystem::create_directories(out);
  WriteFileAtomically(out / "script.txt", text);
  return out / "script.txt";
}

// Runs `command` through the shell with its output in `out`/log.txt; the
// exit status, and the log text in `log`.
inline int RunLogged(const std::string& command, const std::filesystem::path& out,
                     std::string* log) {
  const std::filesystem::path log_file = out / "log.txt";
  const int status = std::system((command + " > '" + log_file.string() + "' 2>&1").c_str());
  std::ifstream in(log_file);
  std::stringstream text;
  text << in.rdbuf();
  *log = text.str();
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace cairn::studio::testing
