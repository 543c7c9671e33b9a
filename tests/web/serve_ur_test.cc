// `cairn serve --robot ur://` end to end: the web console's operator approves
// in the browser's API, and the placement is built by the UR driver through
// `cairn robot emulate` (RTDE, URScript, the dashboard server) — two real
// processes, a real HTTP client, the shipped cell and scanned stones.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "tests/cli_run.h"
#include "tests/robot/test_cell.h"
#include "web/server/http_client.h"

namespace cairn::web {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::ReadText;
using testing::SpawnCairn;

const std::string kJson = "Content-Type: application/json";

// Waits for `file` to appear (a process's ready or ports file); "" after 60 s.
std::string WaitForFile(const fs::path& file) {
  for (int i = 0; i < 6000 && !fs::exists(file); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return ReadText(file);
}

// The two processes: stopped however the test ends, their logs shown when it failed.
struct Processes {
  fs::path dir;
  pid_t emulator = -1;
  pid_t server = -1;
  ~Processes() {
    for (const pid_t pid : {server, emulator}) {
      if (pid > 0) {
        kill(pid, SIGTERM);
        testing::WaitExit(pid);
      }
    }
    if (::testing::Test::HasFailure()) {
      ADD_FAILURE() << "serve.log:\n"
                    << ReadText(dir / "serve.log") << "\nemulator.log:\n"
                    << ReadText(dir / "emulator.log");
    }
  }
};

TEST(ServeUr, TheWebOperatorApprovesAndTheUrDriverBuildsIt) {
  const fs::path dir = fs::path(CAIRN_BINARY_DIR) / "test-output" / "web" / "serve-ur";
  fs::remove_all(dir);
  fs::create_directories(dir / "stones");
  const fs::path scanned = fs::path(CAIRN_SHARED_DIR) / "stones" / "scanned" / "clean";
  for (const char* id : {"stone_001", "stone_002", "stone_003", "stone_004"}) {
    fs::copy_file(scanned / (std::string(id) + ".obj"),
                  dir / "stones" / (std::string(id) + ".obj"));
  }
  Processes processes{dir};
  processes.emulator =
      SpawnCairn({"robot", "emulate", "--rtde-port", "0", "--script-port", "0", "--dashboard-port",
                  "0", "--time-scale", "20", "--ports-file", (dir / "ports.json").string(),
                  "--record", (dir / "emulator.jsonl").string()},
                 dir / "emulator.log");
  const std::string url = json::parse(WaitForFile(dir / "ports.json")).at("url");
  processes.server = SpawnCairn(
      {"serve", "--bind", "127.0.0.1:0", "--project", (dir / "tower.cairn").string(), "--library",
       (dir / "stones").string(), "--cell", cairn::testing::ShippedCellPath().string(), "--robot",
       url, "--state-folder", (dir / "state").string(), "--ready-file",
       (dir / "ready.json").string(), "--duration", "300"},
      dir / "serve.log");
  const std::string ready = WaitForFile(dir / "ready.json");
  ASSERT_FALSE(ready.empty()) << ReadText(dir / "serve.log");
  const int port = json::parse(ready).at("port");
  const std::string bearer =
      "Authorization: Bearer " + ReadText(dir / "state" / "serve-token").substr(0, 64);
  const auto get = [&](const std::string& path) {
    return json::parse(Fetch(port, "GET", path).body, nullptr, false);
  };
  const auto wait_for = [&](const std::string& path, const std::function<bool(const json&)>& done) {
    json value;
    for (int i = 0; i < 1800; ++i) {
      value = get(path);
      if (done(value)) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return value;
  };

  // Design one stone and accept it.
  ASSERT_EQ(Fetch(port, "POST", "/api/jobs/plan-tower", R"({"count":1})", {kJson}).status, 202);
  wait_for("/api/jobs/current", [](const json& job) { return !job.value("running", true); });
  ASSERT_EQ(Fetch(port, "PATCH", "/api/placements/0", R"({"status":"accepted"})", {kJson}).status,
            200)
      << ReadText(dir / "serve.log");

  // Start with the token, approve what was shown, and the UR builds it.
  const HttpResult start =
      Fetch(port, "POST", "/api/execution/start", R"({"operator":"ada"})", {kJson, bearer});
  ASSERT_EQ(start.status, 202) << start.body;
  json execution = wait_for("/api/execution", [](const json& e) {
    return !e.value("busy", true) && e.value("status", "") != "running";
  });
  ASSERT_EQ(execution["status"], "awaiting_approval")
      << execution.dump() << ReadText(dir / "serve.log");
  const json pending = execution["pending"];
  const json approval = {{"operator", "ada"},
                         {"step", pending["step"]},
                         {"plan_revision", pending["plan_revision"]},
                         {"state_hash", pending["state_hash"]}};
  ASSERT_EQ(Fetch(port, "POST", "/api/execution/approve", approval.dump(), {kJson, bearer}).status,
            202);
  execution = wait_for("/api/execution", [](const json& e) {
    return !e.value("busy", true) && e.value("status", "") == "finished";
  });
  EXPECT_EQ(execution["status"], "finished") << execution.dump();
  EXPECT_EQ(execution["placed"], 1) << execution.dump();

  // The journal names the UR as the robot and the web as the face.
  const json journal = get("/api/execution/journal");
  std::istringstream first(ReadText(journal.at("file").get<std::string>()));
  std::string header;
  std::getline(first, header);
  EXPECT_EQ(json::parse(header).at("robot"), url);
  bool approved = false;
  for (const json& entry : journal["entries"]) {
    approved = approved || (entry.value("state", "") == "approved" && entry["face"] == "web");
  }
  EXPECT_TRUE(approved);
  kill(processes.server, SIGTERM);
  EXPECT_EQ(testing::WaitExit(processes.server), 0) << "cairn serve stops in order on SIGTERM";
  processes.server = -1;
  // The controller really ran programs (its record is complete once it stopped).
  kill(processes.emulator, SIGTERM);
  testing::WaitExit(processes.emulator);
  processes.emulator = -1;
  EXPECT_NE(ReadText(dir / "emulator.jsonl").find("\"program\""), std::string::npos);
}

}  // namespace
}  // namespace cairn::web
