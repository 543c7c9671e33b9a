// `cairn execute --robot ur://` against `cairn robot emulate` on 127.0.0.1:
// both as processes, talking RTDE, URScript and the dashboard protocol. The
// stones are six real scanned ones (read from ../shared, copied into the
// test's folder), the plan is planned here, the operator's answers come
// from a file, as a script would give them.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "engine/core/atomic_file.h"
#include "engine/planning/plan.h"
#include "engine/robot/cell.h"
#include "engine/robot/ur_kinematics.h"
#include "tests/cli_run.h"
#include "tests/robot/test_cell.h"

namespace cairn::robot {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::ReadText;
using testing::SpawnCairn;
using testing::WaitExit;

const fs::path kCell = cairn::testing::ShippedCellPath();
const fs::path kScanned = fs::path(CAIRN_SHARED_DIR) / "stones" / "scanned" / "clean";
const std::vector<std::string> kPool = {"stone_001", "stone_002", "stone_003",
                                        "stone_004", "stone_005", "stone_006"};

std::vector<json> JsonLines(const fs::path& path) {
  std::vector<json> lines;
  std::istringstream text(ReadText(path));
  std::string line;
  while (std::getline(text, line)) {
    if (!line.empty()) lines.push_back(json::parse(line));
  }
  return lines;
}

class UrExecute : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(CAIRN_BINARY_DIR) / "ur-execute-test" /
           ::testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "stones");
    for (const std::string& id : kPool)
      fs::copy_file(kScanned / (id + ".obj"), dir_ / "stones" / (id + ".obj"));
    const int planned = WaitExit(
        SpawnCairn({"plan", "--library", Library(), "--count", "4", "--seed", "1", "--threads", "2",
                    "--no-timing", "--set", "max_tray_tilt=0.35", "-o", Plan()},
                   dir_ / "plan.log"));
    ASSERT_EQ(planned, 0) << ReadText(dir_ / "plan.log");
  }
  void TearDown() override { StopEmulator(); }

  std::string Library() const { return (dir_ / "stones").string(); }
  std::string Plan() const { return (dir_ / "plan.json").string(); }
  std::string Journal() const { return (dir_ / "plan.journal.jsonl").string(); }
  fs::path Record(int n) const { return dir_ / ("emulator-" + std::to_string(n) + ".jsonl"); }

  // Starts an emulator (x20 real time) and returns its ur:// address.
  std::string StartEmulator(const std::vector<std::string>& extra = {}) {
    StopEmulator();
    ++emulators_;
    const fs::path ports = dir_ / ("ports-" + std::to_string(emulators_) + ".json");
    std::vector<std::string> args{"robot",
                                  "emulate",
                                  "--rtde-port",
                                  "0",
                                  "--script-port",
                                  "0",
                                  "--dashboard-port",
                                  "0",
                                  "--time-scale",
                                  "20",
                                  "--ports-file",
                                  ports.string(),
                                  "--record",
                                  Record(emulators_).string()};
    args.insert(args.end(), extra.begin(), extra.end());
    emulator_ = SpawnCairn(args, dir_ / ("emulator-" + std::to_string(emulators_) + ".log"));
    for (int i = 0; i < 1000 && !fs::exists(ports); ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    return json::parse(ReadText(ports)).at("url").get<std::string>();
  }
  void StopEmulator() {
    if (emulator_ <= 0) return;
    kill(emulator_, SIGTERM);
    WaitExit(emulator_);
    emulator_ = -1;
  }

  struct Run {
    int code = 0;
    std::string output;
  };
  // `cairn execute` with the operator's `answers`, one per line.
  Run Execute(const std::string& url, const std::string& answers, bool resume = false,
              const std::string& cell = kCell.string()) {
    const fs::path input = dir_ / "answers.txt";
    WriteFileAtomically(input, answers);
    std::vector<std::string> args{"execute",
                                  Plan(),
                                  "--library",
                                  Library(),
                                  "--robot",
                                  url,
                                  "--cell",
                                  cell,
                                  "--operator",
                                  "test",
                                  "--measure",
                                  "truth",
                                  "--measure-noise",
                                  "none",
                                  "--noise",
                                  "none",
                                  "--threads",
                                  "1",
                                  "--no-render",
                                  "--journal",
                                  Journal(),
                                  "-o",
                                  (dir_ / "out").string()};
    if (resume) args.push_back("--resume");
    const fs::path log = dir_ / ("execute-" + std::to_string(++executions_) + ".log");
    const int code = WaitExit(SpawnCairn(args, log, input));
    return {code, ReadText(log)};
  }

  static fs::path dir_;
  pid_t emulator_ = -1;
  int emulators_ = 0;
  int executions_ = 0;
};
fs::path UrExecute::dir_;

// The TCP poses the journal says were approved: each approved target (the
// stone's mesh pose) lifted by the release height, times the grasp the pick
// journaled, in the robot's base frame.
std::vector<Eigen::Isometry3d> ApprovedPlaceTcps(const fs::path& journal, const Cell& cell) {
  std::vector<Eigen::Isometry3d> poses;
  std::map<int, Eigen::Isometry3d> grasps;
  for (const json& line : JsonLines(journal)) {
    if (line.value("event", "") != "transition") continue;
    const int step = line.at("step").get<int>();
    if (line.at("state") == "moving" && line.contains("grasp")) {
      grasps[step] = planning::PoseFromJson(line.at("grasp"), "grasp");
    }
    if (line.at("state") == "placing" && grasps.count(step)) {
      Eigen::Isometry3d target =
          planning::PoseFromJson(line.at("command").at("place_at"), "place_at");
      target.translation().z() += 0.002;  // UrDriverOptions::release_height
      poses.push_back(cell.mount.base_in_cell.inverse() * target * grasps[step]);
    }
  }
  return poses;
}

// The TCP sample of the record nearest `pose`: its distance (m) and its
// rotation from `pose` (rad).
PoseError ClosestSample(const std::vector<json>& record, const Eigen::Isometry3d& pose) {
  PoseError best{1e9, 1e9};
  for (const json& line : record) {
    if (!line.contains("tcp")) continue;
    const PoseError error = PoseDifference(PoseFromUr(line.at("tcp").get<UrPose>()), pose);
    if (error.position < best.position) best = error;
  }
  return best;
}

TEST_F(UrExecute, BuildsTheTowerAndTheTcpPassesEveryApprovedPlacePose) {
  const std::string url = StartEmulator();
  const Run run = Execute(url, "a\na\na\na\n");
  ASSERT_EQ(run.code, 0) << run.output;
  EXPECT_NE(run.output.find("complete: 4 of 4 placed"), std::string::npos) << run.output;
  EXPECT_EQ(run.output.find("warning"), std::string::npos) << run.output;
  StopEmulator();
  const std::vector<Eigen::Isometry3d> places = ApprovedPlaceTcps(Journal(), ReadCell(kCell));
  ASSERT_EQ(places.size(), 4u);
  const std::vector<json> record = JsonLines(Record(1));
  for (size_t i = 0; i < places.size(); ++i) {
    const PoseError error = ClosestSample(record, places[i]);
    EXPECT_LT(error.position, 1e-3) << "place " << i;
    EXPECT_LT(error.angle, 1e-3) << "place " << i;
  }
  // Every program the emulator ran was the driver's, and none was refused.
  for (const json& line : record)
    EXPECT_NE(line.value("event", ""), "program_refused") << line.dump();
}

// Two seconds into the second placement's carry (each carry takes 8 s or
// more at --speed 0.1): in the middle of a motion, with a stone in the
// gripper and one on the stack.
constexpr const char* kMidCarry = "cairn_carry#2+2";

// The same plan with the sim robot and the cell's arm: every motion planned
// as for the UR controller and checked against the sim cell's truth.
TEST_F(UrExecute, TheSimArmBuildsTheSamePlanAndJournalsItsRobot) {
  const Run run = Execute("sim", "a\na\na\na\n");
  ASSERT_EQ(run.code, 0) << run.output;
  EXPECT_NE(run.output.find("complete: 4 of 4 placed"), std::string::npos) << run.output;
  const std::vector<json> journal = JsonLines(Journal());
  ASSERT_FALSE(journal.empty());
  EXPECT_EQ(journal.front().value("robot", ""), "sim+arm") << journal.front().dump();
  int arm_motions = 0;
  for (const json& line : journal) {
    if (line.value("event", "") == "transition" && line.value("state", "") == "moving" &&
        line.contains("grasp"))
      ++arm_motions;
  }
  EXPECT_EQ(arm_motions, 4);
}

TEST_F(UrExecute, ProtectiveStopMidMotionStopsAndResumesAfterTheOperatorUnlocks) {
  const std::string url = StartEmulator({"--inject", std::string("protective-stop@") + kMidCarry});
  const Run stopped = Execute(url, "a\na\na\na\n");
  ASSERT_EQ(stopped.code, 3) << stopped.output;
  EXPECT_NE(stopped.output.find("PROTECTIVE_STOP during carry"), std::string::npos)
      << stopped.output;
  bool journaled = false;
  for (const json& line : JsonLines(Journal())) {
    if (line.value("state", "") == "stopped" &&
        line.value("reason", "").find("PROTECTIVE_STOP") != std::string::npos) {
      journaled = true;
    }
  }
  EXPECT_TRUE(journaled) << "no stopped transition with the protective stop in the journal";

  // Resuming while the robot is still stopped: the operator must agree to
  // unlock it; "n" leaves it stopped and refuses in one line.
  const Run refused = Execute(url, "n\n", /*resume=*/true);
  EXPECT_EQ(refused.code, 1);
  EXPECT_NE(refused.output.find("the robot is in a protective stop: unlock it (with the operator's "
                                "approval) to go on"),
            std::string::npos)
      << refused.output;

  const Run resumed = Execute(url, "y\na\na\na\na\n", /*resume=*/true);
  ASSERT_EQ(resumed.code, 0) << resumed.output;
  EXPECT_NE(resumed.output.find("complete: 4 of 4 placed"), std::string::npos) << resumed.output;
  // No placement repeated: every stone of the tower was picked once.
  const json report = json::parse(ReadText(dir_ / "out" / "report.json"));
  ASSERT_EQ(report.at("stack").size(), 4u);
  for (const json& id : report.at("stack")) {
    EXPECT_EQ(report.at("pick_counts").at(id.get<std::string>()).get<int>(), 1) << id;
  }
  StopEmulator();
  int unlocks = 0;
  for (const json& line : JsonLines(Record(1))) unlocks += line.value("event", "") == "unlocked";
  EXPECT_EQ(unlocks, 1);
}

TEST_F(UrExecute, DroppedConnectionIsReportedInOneLine) {
  const std::string url = StartEmulator({"--inject", std::string("drop@") + kMidCarry});
  const Run dropped = Execute(url, "a\na\na\na\n");
  ASSERT_EQ(dropped.code, 3) << dropped.output;
  int lines = 0;
  std::istringstream text(dropped.output);
  std::string line;
  while (std::getline(text, line)) {
    if (line.find("connection lost") != std::string::npos) {
      ++lines;
      EXPECT_NE(line.find("stopped (robot: carry: connection lost: RTDE 127.0.0.1:"),
                std::string::npos)
          << line;
    }
  }
  EXPECT_EQ(lines, 1) << dropped.output;
}

TEST_F(UrExecute, ATargetOutsideTheWorkspaceIsRefusedBeforeAnyByteIsSent) {
  // The same cell with a workspace box that ends 5 cm above the table: the
  // approach above every stone lies outside it, which the executor learns
  // from the driver (CanPlace) before it proposes a placement.
  std::string text = ReadText(kCell);
  const std::string box = "\"max\": [1.05, 0.45, 0.90]";
  ASSERT_NE(text.find(box), std::string::npos);
  text.replace(text.find(box), box.size(), "\"max\": [1.05, 0.45, 0.05]");
  const fs::path low = dir_ / "low-workspace.json";
  WriteFileAtomically(low, text);
  const std::string url = StartEmulator();
  const Run run = Execute(url, "a\n", false, low.string());
  EXPECT_EQ(run.code, 2) << run.output;
  EXPECT_NE(run.output.find("workspace box"), std::string::npos) << run.output;
  StopEmulator();
  for (const json& line : JsonLines(Record(1))) {
    EXPECT_NE(line.value("event", ""), "script") << "a program was sent: " << line.dump();
  }
}

TEST_F(UrExecute, DryRunSendsNothingAndPrintsThePrograms) {
  const std::string url = StartEmulator();
  std::vector<std::string> args{"execute",   Plan(),
                                "--library", Library(),
                                "--robot",   url,
                                "--cell",    kCell.string(),
                                "--dry-run", "--operator",
                                "test",      "--measure",
                                "truth",     "--measure-noise",
                                "none",      "--noise",
                                "none",      "--threads",
                                "1",         "--no-render",
                                "--journal", (dir_ / "dry.jsonl").string(),
                                "-o",        (dir_ / "dry").string()};
  WriteFileAtomically(dir_ / "dry-answers.txt", "a\na\na\na\n");
  const int code = WaitExit(SpawnCairn(args, dir_ / "dry.log", dir_ / "dry-answers.txt"));
  const std::string output = ReadText(dir_ / "dry.log");
  EXPECT_EQ(code, 0) << output;
  EXPECT_NE(output.find("dry run: nothing is sent to " + url), std::string::npos) << output;
  EXPECT_NE(output.find("def cairn_pick():\n  set_tcp(p[0.000000, 0.000000, 0.200000"),
            std::string::npos)
      << output;
  EXPECT_NE(output.find("  set_tool_digital_out(0, True)\n"), std::string::npos);
  StopEmulator();
  for (const json& line : JsonLines(Record(1))) {
    EXPECT_NE(line.value("event", ""), "script") << "a dry run sent " << line.dump();
    EXPECT_NE(line.value("interface", ""), "script") << "a dry run connected: " << line.dump();
  }
}

// Bad input, before anything connects or moves: one line and exit 1.
TEST(UrExecuteInput, BadInputIsOneLine) {
  const fs::path dir = fs::path(CAIRN_BINARY_DIR) / "ur-execute-test" / "input";
  fs::create_directories(dir);
  WriteFileAtomically(dir / "bad.json", "{ not json");
  const auto last_line = [](const std::string& text) {
    std::string t = text;
    while (!t.empty() && t.back() == '\n') t.pop_back();
    return t.substr(t.rfind('\n') == std::string::npos ? 0 : t.rfind('\n') + 1);
  };
  const std::string plan = (dir / "plan.json").string();
  const auto run = [&](const std::string& args) {
    return testing::Cairn("execute " + plan + " --library " + dir.string() + " " + args);
  };
  testing::CliRun r = run("--robot ur://127.0.0.1 --cell " + (dir / "bad.json").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(last_line(r.output).rfind("cairn: bad.json: not valid JSON (", 0), 0u) << r.output;
  r = run("--robot ur://127.0.0.1");
  EXPECT_EQ(last_line(r.output),
            "cairn: --robot ur://127.0.0.1: needs --cell FILE (the robot cell, e.g. "
            "assets/cells/ur10_table.json)");
  r = run("--robot ur://127.0.0.1:30004 --cell " + kCell.string());
  EXPECT_EQ(
      last_line(r.output),
      "cairn: --robot 'ur://127.0.0.1:30004': the host is a name or an IPv4 address; ports go "
      "in the query (ur://HOST or ur://HOST?rtde=P&script=P&dashboard=P)");
  r = run("--robot ur://127.0.0.1 --approve all --cell " + kCell.string());
  EXPECT_EQ(
      last_line(r.output),
      "cairn: --approve all: simulation only; a real robot (ur://127.0.0.1) needs --approve each");
  r = testing::Cairn("robot emulate --model ur3 --duration 0.1");
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(last_line(r.output), "cairn: unknown robot model 'ur3' (ur10 or ur5e)");
}

TEST(UrEmulateCli, APortInUseIsOneLine) {
  const fs::path dir = fs::path(CAIRN_BINARY_DIR) / "ur-execute-test" / "port";
  fs::create_directories(dir);
  const fs::path ports = dir / "ports.json";
  fs::remove(ports);
  const pid_t first =
      SpawnCairn({"robot", "emulate", "--rtde-port", "0", "--script-port", "0", "--dashboard-port",
                  "0", "--ports-file", ports.string(), "--duration", "20"},
                 dir / "first.log");
  for (int i = 0; i < 1000 && !fs::exists(ports); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  const int taken = json::parse(ReadText(ports)).at("rtde").get<int>();
  const testing::CliRun second =
      testing::Cairn("robot emulate --rtde-port " + std::to_string(taken) +
                     " --script-port 0 --dashboard-port 0 --duration 1");
  kill(first, SIGTERM);
  WaitExit(first);
  EXPECT_EQ(second.code, 1);
  EXPECT_EQ(second.output,
            "cairn: robot emulate: port " + std::to_string(taken) + " on 127.0.0.1 is in use\n");
}

}  // namespace
}  // namespace cairn::robot
