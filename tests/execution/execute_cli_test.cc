// `cairn execute` as a process: killed with SIGKILL at 30 seeded moments and
// resumed, and refusing bad input with one line before anything moves.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "engine/execution/journal.h"
#include "engine/planning/random.h"
#include "tests/cli_run.h"

namespace cairn::execution {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

const fs::path kLibrary = fs::path(CAIRN_SOURCE_DIR) / "assets" / "stones" / "default";

pid_t Spawn(const std::vector<std::string>& args, const fs::path& log,
            const fs::path& input = "/dev/null") {
  return testing::SpawnCairn(args, log, input);
}
int Wait(pid_t pid) {
  return testing::WaitExit(pid);
}
std::string Read(const fs::path& path) {
  return testing::ReadText(path);
}

struct Outcome {
  int code = 0;
  std::string output;
};

Outcome RunCairn(const std::vector<std::string>& args, const fs::path& log) {
  const int code = Wait(Spawn(args, log));
  return {code, Read(log)};
}

// The last line of an output (the one-line error of a refused input).
std::string LastLine(const std::string& text) {
  std::string trimmed = text;
  while (!trimmed.empty() && trimmed.back() == '\n') trimmed.pop_back();
  const size_t newline = trimmed.rfind('\n');
  return newline == std::string::npos ? trimmed : trimmed.substr(newline + 1);
}

class ExecuteCli : public ::testing::Test {
 protected:
  // Each test its own folder: ctest runs the tests of this file as
  // parallel processes.
  void SetUp() override {
    dir_ = fs::path(CAIRN_BINARY_DIR) / "execute-cli-test" /
           ::testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    const Outcome planned =
        RunCairn({"plan", "--library", kLibrary.string(), "--count", "4", "--seed", "1",
                  "--threads", "2", "--no-timing", "-o", (dir_ / "plan.json").string()},
                 dir_ / "plan.log");
    ASSERT_EQ(planned.code, 0) << planned.output;
  }
  // An execution of the 4-stone plan: the sim robot places without error and
  // the truth sensor measures without noise, so that every placement of the
  // plan verifies and the execution is quick (~2 s); what is tested is the
  // bookkeeping across crashes, not the planner.
  static std::vector<std::string> Execute(const std::string& name, bool resume = false,
                                          const std::string& plan = "plan.json") {
    std::vector<std::string> args = {"execute",
                                     (dir_ / plan).string(),
                                     "--library",
                                     kLibrary.string(),
                                     "--robot",
                                     "sim",
                                     "--approve",
                                     "all",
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
                                     (dir_ / (name + ".jsonl")).string(),
                                     "-o",
                                     (dir_ / name).string()};
    if (resume) args.push_back("--resume");
    return args;
  }
  // Polls until `path` exists (or the process ended).
  static void WaitForFile(const fs::path& path, pid_t pid) {
    while (!fs::exists(path) && waitpid(pid, nullptr, WNOHANG) == 0) {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }
  // Polls until the journal at `path` has `lines` lines (or the process ended).
  static void WaitForLines(const fs::path& path, int lines, pid_t pid) {
    while (waitpid(pid, nullptr, WNOHANG) == 0) {
      const std::string text = Read(path);
      if (std::count(text.begin(), text.end(), '\n') >= lines) return;
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }
  // Runs an execution to its end; seconds from its journal's creation to its exit.
  static double JournalToExit(const std::string& name) {
    const pid_t pid = Spawn(Execute(name), dir_ / (name + ".log"));
    WaitForFile(dir_ / (name + ".jsonl"), pid);
    const auto journal_created = Clock::now();
    const int code = Wait(pid);
    EXPECT_EQ(code, 0) << Read(dir_ / (name + ".log"));
    return std::chrono::duration<double>(Clock::now() - journal_created).count();
  }
  static json Report(const std::string& name) {
    return json::parse(Read(dir_ / name / "report.json"));
  }
  static std::vector<std::string> PlannedStones() {
    std::vector<std::string> ids;
    const json plan = json::parse(Read(dir_ / "plan.json"));
    for (const json& p : plan.at("placements")) ids.push_back(p.at("stone_id"));
    return ids;
  }
  static fs::path dir_;
};
fs::path ExecuteCli::dir_;

TEST_F(ExecuteCli, SurvivesSigkillAtThirtyMomentsAndPlacesEachStoneExactlyOnce) {
  const std::vector<std::string> planned = PlannedStones();
  ASSERT_EQ(planned.size(), 4u);
  const std::string plan_fingerprint = FileFingerprint(dir_ / "plan.json");

  // The uninterrupted execution: its journal's length spreads the kills over
  // it, whatever the machine's speed.
  JournalToExit("reference");
  const std::string reference_journal = Read(dir_ / "reference.jsonl");
  const int lines =
      static_cast<int>(std::count(reference_journal.begin(), reference_journal.end(), '\n'));
  ASSERT_GT(lines, 30);
  ASSERT_EQ(Report("reference").at("stack").get<std::vector<std::string>>(), planned);

  planning::CandidateRandom random(20261217);
  std::map<std::string, int> killed_in;  // the journal's last state at each kill
  int interrupted = 0;
  for (int i = 0; i < 30; ++i) {
    const std::string name = "crash-" + std::to_string(i);
    // The moment: once the journal has a seeded number of lines, a seeded
    // 0-40 ms later (inside the state that line began).
    const int line = 1 + static_cast<int>((i + random.Uniform()) * (lines - 1) / 30.0);
    const double moment = 0.040 * random.Uniform();
    const pid_t pid = Spawn(Execute(name), dir_ / (name + ".log"));
    WaitForLines(dir_ / (name + ".jsonl"), line, pid);
    std::this_thread::sleep_for(std::chrono::duration<double>(moment));
    kill(pid, SIGKILL);
    const int code = Wait(pid);
    if (code == 128 + SIGKILL) ++interrupted;
    std::string last = "(before the first transition)";
    if (fs::exists(dir_ / (name + ".jsonl"))) {
      for (const json& e : ReadJournal(dir_ / (name + ".jsonl")).entries) {
        if (e.at("event") == "transition")
          last = e.at("state").get<std::string>() + "@" + std::to_string(e.at("step").get<int>());
      }
    }
    ++killed_in[last];

    const Outcome resumed = RunCairn(Execute(name, fs::exists(dir_ / (name + ".jsonl"))),
                                     dir_ / (name + "-resume.log"));
    ASSERT_EQ(resumed.code, 0) << name << " killed at line " << line << " + " << moment << " s ("
                               << last << "):\n"
                               << resumed.output;
    const json report = Report(name);
    EXPECT_EQ(report.at("stack").get<std::vector<std::string>>(), planned) << name;
    EXPECT_EQ(report.at("placed"), 4) << name;
    int picks = 0;
    for (const auto& [id, count] : report.at("pick_counts").items()) {
      EXPECT_LE(count.get<int>(), 1) << name << ": " << id << " was picked twice";
      picks += count.get<int>();
    }
    EXPECT_EQ(picks, 4) << name;
    EXPECT_NO_THROW(ReadJournal(dir_ / (name + ".jsonl"))) << name;
  }
  EXPECT_EQ(FileFingerprint(dir_ / "plan.json"), plan_fingerprint) << "the plan was changed";
  // The moments hit the execution, in many of its states.
  EXPECT_GE(interrupted, 25);
  EXPECT_GE(killed_in.size(), 10u);
  std::string where;
  for (const auto& [state, count] : killed_in) where += state + " x" + std::to_string(count) + " ";
  std::cout << "killed in: " << where << "\n";
}

TEST_F(ExecuteCli, BuildsTheSameTowerAsTheMatchingSimulateRun) {
  // One loop, not two: `simulate --plan` runs the same executor with the
  // same cell, seeds and sensor, judged by the truth instead of the
  // measurement. Seed 5 with the sensor's noise: the placements are measured
  // off their targets and re-anchored.
  std::vector<std::string> execute = Execute("same-as-simulate");
  const auto noise = std::find(execute.begin(), execute.end(), "--measure-noise");
  execute.erase(noise, noise + 2);
  execute.insert(execute.end(), {"--seed", "5"});
  const Outcome executed = RunCairn(execute, dir_ / "same-as-simulate.log");
  ASSERT_EQ(executed.code, 0) << executed.output;
  const Outcome simulated =
      RunCairn({"simulate", "--plan", (dir_ / "plan.json").string(), "--library", kLibrary.string(),
                "--runs", "1", "--seed", "5", "--measure", "truth", "--noise", "none", "--threads",
                "1", "--no-render", "-o", (dir_ / "simulated").string()},
               dir_ / "simulated.log");
  ASSERT_EQ(simulated.code, 0) << simulated.output;
  const json report = Report("same-as-simulate");
  const json results = json::parse(Read(dir_ / "simulated" / "results.json"));
  const json& run = results.at("runs").at(0);
  ASSERT_EQ(run.at("steps").size(), report.at("steps").size());
  for (size_t k = 0; k < run.at("steps").size(); ++k) {
    const json& simulated_step = run.at("steps").at(k);
    const json& executed_step = report.at("steps").at(k);
    EXPECT_EQ(simulated_step.at("stone"), executed_step.at("stone")) << "step " << k;
    EXPECT_EQ(simulated_step.at("target_pose"), executed_step.at("target")) << "step " << k;
    EXPECT_EQ(simulated_step.at("measured_pose"), executed_step.at("measured_pose"))
        << "step " << k;
  }
}

TEST_F(ExecuteCli, SimulateRunKIsTheKthRunOfTheWholeProtocol) {
  const auto simulate = [&](const std::string& name, std::vector<std::string> more) {
    std::vector<std::string> args{"simulate",
                                  "--plan",
                                  (dir_ / "plan.json").string(),
                                  "--library",
                                  kLibrary.string(),
                                  "--seed",
                                  "5",
                                  "--measure",
                                  "truth",
                                  "--threads",
                                  "1",
                                  "--no-render",
                                  "-o",
                                  (dir_ / name).string()};
    args.insert(args.end(), more.begin(), more.end());
    return RunCairn(args, dir_ / (name + ".log"));
  };
  const Outcome whole = simulate("whole", {"--runs", "2"});
  ASSERT_EQ(whole.code, 0) << whole.output;
  const Outcome second = simulate("second", {"--runs", "2", "--run", "2"});
  ASSERT_EQ(second.code, 0) << second.output;
  const json all = json::parse(Read(dir_ / "whole" / "results.json")).at("runs");
  const json one = json::parse(Read(dir_ / "second" / "results.json"));
  ASSERT_EQ(one.at("runs").size(), 1u);
  EXPECT_TRUE(one.at("finished").get<bool>());
  const json& run = one.at("runs").at(0);
  EXPECT_EQ(run.at("run"), all.at(1).at("run"));
  ASSERT_EQ(run.at("steps").size(), all.at(1).at("steps").size());
  for (size_t k = 0; k < run.at("steps").size(); ++k) {
    EXPECT_EQ(run.at("steps").at(k).at("true_pose"), all.at(1).at("steps").at(k).at("true_pose"))
        << "step " << k;
  }
  const Outcome beyond = simulate("beyond", {"--runs", "2", "--run", "3"});
  EXPECT_NE(beyond.code, 0);
  EXPECT_NE(beyond.output.find("--run 3: must be in 1..--runs 2"), std::string::npos)
      << beyond.output;
}

TEST_F(ExecuteCli, AJournalCutMidLineResumesWithAWarning) {
  const pid_t pid = Spawn(Execute("cut"), dir_ / "cut.log");
  WaitForLines(dir_ / "cut.jsonl", 12, pid);  // the first placement under way
  kill(pid, SIGKILL);
  Wait(pid);
  ASSERT_TRUE(fs::exists(dir_ / "cut.jsonl"));
  const std::string journal = Read(dir_ / "cut.jsonl");
  const int lines = static_cast<int>(std::count(journal.begin(), journal.end(), '\n'));
  { std::ofstream(dir_ / "cut.jsonl", std::ios::app) << R"({"event":"transition","sta)"; }
  const Outcome resumed = RunCairn(Execute("cut", true), dir_ / "cut-resume.log");
  ASSERT_EQ(resumed.code, 0) << resumed.output;
  EXPECT_NE(resumed.output.find("warning: " + (dir_ / "cut.jsonl").string() + ": line " +
                                std::to_string(lines + 1) +
                                " was cut mid-write (power loss?) and is dropped"),
            std::string::npos)
      << resumed.output;
  EXPECT_EQ(Report("cut").at("placed"), 4);
}

TEST_F(ExecuteCli, BadInputIsOneLineAndNothingMoves) {
  const json plan = json::parse(Read(dir_ / "plan.json"));
  const std::string first = plan.at("placements").at(0).at("stone_id");
  auto write = [&](const std::string& name, const json& document) {
    std::ofstream(dir_ / name) << document.dump(2) << "\n";
  };
  auto refused = [&](const std::vector<std::string>& args, const std::string& name) {
    const Outcome outcome = RunCairn(args, dir_ / (name + ".log"));
    EXPECT_NE(outcome.code, 0) << outcome.output;
    EXPECT_FALSE(fs::exists(dir_ / (name + ".jsonl.cell.json")) &&
                 !fs::exists(dir_ / (name + ".jsonl")))
        << "a cell was made for a refused input";
    return LastLine(outcome.output);
  };

  // A plan for another library: a stone of the same name, another weight.
  json heavier = plan;
  for (json& stone : heavier.at("stones")) {
    if (stone.at("id") == first) stone["mass_kg"] = stone.at("mass_kg").get<double>() * 2.0;
  }
  write("heavier.json", heavier);
  const std::string another = refused(Execute("another", false, "heavier.json"), "another");
  EXPECT_EQ(another.rfind("cairn: " + (dir_ / "heavier.json").string() +
                              ": made for another library: stone '" + first + "' weighs ",
                          0),
            0u)
      << another;
  EXPECT_FALSE(fs::exists(dir_ / "another.jsonl"));

  // A wall's plan: the executor builds towers only, and says so.
  json wall = plan;
  wall["structure"] = {{"kind", "wall"}, {"length_m", 0.6}, {"thickness_m", 0.16}, {"courses", 2}};
  write("wall.json", wall);
  EXPECT_EQ(refused(Execute("wall", false, "wall.json"), "wall"),
            "cairn: " + (dir_ / "wall.json").string() +
                ": a wall plan; the executor builds towers only so far (walls and cairns are "
                "planned and judged, not yet executed)");
  EXPECT_FALSE(fs::exists(dir_ / "wall.jsonl"));

  // An unknown stone.
  json unknown = plan;
  unknown.at("placements").at(0)["stone_id"] = "ghost_999";
  write("unknown.json", unknown);
  EXPECT_EQ(refused(Execute("unknown", false, "unknown.json"), "unknown"),
            "cairn: " + (dir_ / "unknown.json").string() +
                ": unknown stone 'ghost_999' in placement 0 (not in the plan's stones)");
  EXPECT_FALSE(fs::exists(dir_ / "unknown.jsonl"));

  // A journal from another plan: start one, stop it at the first question.
  const fs::path stop_answers = dir_ / "stop.txt";
  { std::ofstream(stop_answers) << "s\n"; }
  std::vector<std::string> each = Execute("journal");
  each[std::find(each.begin(), each.end(), "all") - each.begin()] = "each";
  ASSERT_EQ(Wait(Spawn(each, dir_ / "journal.log", stop_answers)), 3) << Read(dir_ / "journal.log");
  const std::string journal_before = Read(dir_ / "journal.jsonl");
  json other = plan;
  other["seed"] = 99;
  write("other.json", other);
  std::vector<std::string> resume_other = Execute("journal", true, "other.json");
  EXPECT_EQ(refused(resume_other, "journal-other"),
            "cairn: " + (dir_ / "journal.jsonl").string() + ": written for plan " +
                (dir_ / "plan.json").string() + ", not " + (dir_ / "other.json").string());

  // The plan file changed since it was approved.
  write("changed.json", plan);
  fs::copy_file(dir_ / "plan.json", dir_ / "approved.json", fs::copy_options::overwrite_existing);
  std::vector<std::string> approve_each = Execute("changed", false, "approved.json");
  approve_each[std::find(approve_each.begin(), approve_each.end(), "all") - approve_each.begin()] =
      "each";
  ASSERT_EQ(Wait(Spawn(approve_each, dir_ / "changed.log", stop_answers)), 3);
  const std::string before = FileFingerprint(dir_ / "approved.json");
  { std::ofstream(dir_ / "approved.json", std::ios::app) << " \n"; }
  const std::string after = FileFingerprint(dir_ / "approved.json");
  EXPECT_EQ(refused(Execute("changed", true, "approved.json"), "changed-resume"),
            "cairn: " + (dir_ / "approved.json").string() +
                ": changed since it was approved (journal " + (dir_ / "changed.jsonl").string() +
                " has fingerprint " + before + ", the file now " + after + ")");
  EXPECT_EQ(Read(dir_ / "journal.jsonl"), journal_before) << "a refused resume wrote the journal";

  // A real robot is never approved in bulk; the UR driver is not there yet.
  std::vector<std::string> ur = Execute("ur");
  ur[std::find(ur.begin(), ur.end(), "sim") - ur.begin()] = "ur://127.0.0.1";
  EXPECT_EQ(refused(ur, "ur"),
            "cairn: --approve all: simulation only; a real robot (ur://127.0.0.1) needs "
            "--approve each");
}

// An injected fault through the command line (docs/reliability.md): the
// camera gives no frame after the second placement, the execution stops
// (exit 3) naming why, and --resume finds that placement done and finishes
// without placing a stone twice; the plan is only read.
TEST_F(ExecuteCli, AnInjectedFaultStopsAndTheResumeFinishesWithoutRepeating) {
  const std::string plan_before = Read(dir_ / "plan.json");
  std::vector<std::string> faulty = Execute("fault");
  faulty.insert(faulty.end(), {"--inject", "no-frame@1x3"});
  const Outcome stopped = RunCairn(faulty, dir_ / "fault.log");
  ASSERT_EQ(stopped.code, 3) << stopped.output;
  EXPECT_NE(stopped.output.find("step 1 " + PlannedStones().at(1) +
                                ": stopped (the sensor: the camera returned no frame (3 "
                                "measurements); check the camera and the cell, then resume)"),
            std::string::npos)
      << stopped.output;
  const Outcome resumed = RunCairn(Execute("fault", true), dir_ / "fault-resume.log");
  ASSERT_EQ(resumed.code, 0) << resumed.output;
  EXPECT_NE(resumed.output.find("(found done when measured afresh)"), std::string::npos)
      << resumed.output;
  const json report = Report("fault");
  EXPECT_EQ(report.at("placed"), 4);
  EXPECT_EQ(Read(dir_ / "plan.json"), plan_before);

  std::vector<std::string> unknown = Execute("melt");
  unknown.insert(unknown.end(), {"--inject", "melt@1"});
  const Outcome refused = RunCairn(unknown, dir_ / "melt.log");
  EXPECT_NE(refused.code, 0);
  EXPECT_EQ(LastLine(refused.output),
            "cairn: --inject 'melt@1': unknown fault 'melt' (known: slip, grasp-fails, "
            "protective-stop, connection-drop, no-frame, hole, detector-empty, measurement-far)");
  EXPECT_FALSE(fs::exists(dir_ / "melt.jsonl"));
  std::vector<std::string> again = Execute("fault", true);
  again.insert(again.end(), {"--inject", "slip@1"});
  EXPECT_EQ(LastLine(RunCairn(again, dir_ / "again.log").output),
            "cairn: --inject: a resumed execution's fault has passed; inject into a new one");
}

}  // namespace
}  // namespace cairn::execution
