// `cairn explore` as a process: a sweep killed half-way (the command and
// its workers, SIGKILL) resumes without redoing finished tasks and merges
// into the results of an uninterrupted run; bad specs are refused before
// any task runs; a folder holds one sweep; shards, merge and the Slurm
// scripts as documented.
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
#include <string>
#include <thread>

#include "tests/cli_run.h"

namespace {

namespace fs = std::filesystem;
using cairn::testing::Cairn;
using cairn::testing::ReadText;
using nlohmann::json;

class ExploreCli : public ::testing::Test {
 protected:
  void SetUp() override {
    folder_ = fs::temp_directory_path() /
              ("cairn-explore-cli-" + std::to_string(::getpid()) + "-" +
               ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(folder_);
    fs::create_directories(folder_);
  }
  void TearDown() override { fs::remove_all(folder_); }

  // A sweep of `seeds` seeds × 2 presets of 2-stone towers on the built-in stones.
  fs::path WriteSpec(const std::string& name, int seeds, const json& extra = json::object()) {
    json spec{{"schema", "cairn.explore/1"},
              {"library", std::string(CAIRN_SOURCE_DIR) + "/assets/stones/default"},
              {"structures", json::array({json{{"kind", "tower"}, {"stones", 2}}})},
              {"presets", json::array({"default", "paper"})},
              {"seeds", json{{"from", 1}, {"count", seeds}}}};
    spec.update(extra);
    const fs::path path = folder_ / name;
    std::ofstream(path) << spec.dump(2);
    return path;
  }

  // results.json without what depends on the machine (timings) or the path.
  static json Comparable(const fs::path& out) {
    json results = json::parse(ReadText(out / "results.json"));
    for (json& entry : results["results"]) entry.erase("timings");
    results.erase("spec");
    return results;
  }

  static int ResultsIn(const fs::path& out) {
    int count = 0;
    std::error_code error;
    for (const auto& entry : fs::directory_iterator(out / "tasks", error))
      count += fs::is_regular_file(entry.path() / "result.json");
    return count;
  }

  fs::path folder_;
};

TEST_F(ExploreCli, AKilledSweepResumesAndMergesIntoTheUninterruptedResults) {
  const fs::path spec = WriteSpec("sweep.json", 5);  // 10 tasks
  const fs::path whole = folder_ / "whole";
  const auto run = Cairn("explore " + spec.string() + " -o " + whole.string() +
                         " --jobs 2 --no-thumbnails --quiet");
  ASSERT_EQ(run.code, 0) << run.output;
  ASSERT_EQ(ResultsIn(whole), 10);

  // The same sweep, killed (the command and its workers) after 3 tasks.
  const fs::path killed = folder_ / "killed";
  const pid_t pid = fork();
  if (pid == 0) {
    setpgid(0, 0);  // its own process group, so that one kill reaches the workers
    const int null = open("/dev/null", O_WRONLY);
    dup2(null, 1);
    dup2(null, 2);
    std::string program = std::string(CAIRN_BINARY_DIR) + "/bin/cairn";
    std::vector<std::string> args{program,  "explore", spec.string(),     "-o",     killed.string(),
                                  "--jobs", "2",       "--no-thumbnails", "--quiet"};
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(program.c_str(), argv.data());
    _exit(127);
  }
  setpgid(pid, pid);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (ResultsIn(killed) < 3 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  kill(-pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  const int before = ResultsIn(killed);
  ASSERT_GE(before, 3);
  ASSERT_LT(before, 10) << "the sweep finished before it could be killed";
  EXPECT_FALSE(fs::exists(killed / "results.json")) << "killed before its merge";
  std::map<std::string, fs::file_time_type> finished;
  for (const auto& entry : fs::directory_iterator(killed / "tasks"))
    if (fs::is_regular_file(entry.path() / "result.json"))
      finished[entry.path().filename()] = fs::last_write_time(entry.path() / "result.json");

  const auto resumed = Cairn("explore " + spec.string() + " -o " + killed.string() +
                             " --jobs 2 --no-thumbnails --quiet");
  ASSERT_EQ(resumed.code, 0) << resumed.output;
  for (const auto& [id, time] : finished)
    EXPECT_EQ(fs::last_write_time(killed / "tasks" / id / "result.json"), time)
        << "task " << id << " was finished before the kill and ran again";
  EXPECT_EQ(Comparable(killed), Comparable(whole));
  EXPECT_TRUE(fs::is_regular_file(killed / "results.csv"));
  EXPECT_TRUE(fs::is_regular_file(killed / "index.html"));

  // A rerun of a finished sweep runs nothing and merges the same.
  std::map<std::string, fs::file_time_type> all;
  for (const auto& entry : fs::directory_iterator(killed / "tasks"))
    all[entry.path().filename()] = fs::last_write_time(entry.path() / "result.json");
  const auto again = Cairn("explore " + spec.string() + " -o " + killed.string() + " --quiet");
  EXPECT_EQ(again.code, 0) << again.output;
  for (const auto& [id, time] : all)
    EXPECT_EQ(fs::last_write_time(killed / "tasks" / id / "result.json"), time)
        << "task " << id << " ran again in a finished sweep";
  EXPECT_EQ(Comparable(killed), Comparable(whole));
}

TEST_F(ExploreCli, ShardsRunTheirOwnTasksAndMergeListsWhatIsMissing) {
  const fs::path spec = WriteSpec("sweep.json", 2);  // 4 tasks
  const fs::path out = folder_ / "out";
  const auto first = Cairn("explore " + spec.string() + " -o " + out.string() +
                           " --shard 1/2 --no-thumbnails --quiet");
  ASSERT_EQ(first.code, 0) << first.output;
  EXPECT_TRUE(fs::is_regular_file(out / "tasks/0001/result.json"));
  EXPECT_TRUE(fs::is_regular_file(out / "tasks/0003/result.json"));
  EXPECT_FALSE(fs::exists(out / "tasks/0000"));
  EXPECT_FALSE(fs::exists(out / "results.json")) << "a shard does not merge";

  const auto merge = Cairn("explore merge " + out.string());
  EXPECT_EQ(merge.code, 2) << merge.output;
  EXPECT_NE(merge.output.find("merged 2 of 4 tasks"), std::string::npos) << merge.output;
  EXPECT_NE(merge.output.find("2 tasks not done: 0000 0002"), std::string::npos) << merge.output;
  const json results = json::parse(ReadText(out / "results.json"));
  EXPECT_EQ(results["missing"], json::array({"0000", "0002"}));
}

TEST_F(ExploreCli, BadSpecsAreRefusedBeforeAnyTaskRuns) {
  const fs::path out = folder_ / "out";
  const fs::path unknown =
      WriteSpec("unknown.json", 2, json{{"parameters", json{{"restartz", json::array({3})}}}});
  auto run = Cairn("explore " + unknown.string() + " -o " + out.string());
  EXPECT_EQ(run.code, 1);
  EXPECT_EQ(run.output, "cairn: " + unknown.string() +
                            ": parameters.restartz: unknown planner parameter (docs/planner.md "
                            "lists them)\n");
  const fs::path empty = WriteSpec("empty.json", 2, json{{"seeds", json::array()}});
  run = Cairn("explore " + empty.string() + " -o " + out.string());
  EXPECT_EQ(run.output,
            "cairn: " + empty.string() + ": seeds: empty range: give at least one value\n");
  const fs::path missing = WriteSpec("missing.json", 2, json{{"library", "no-such-library"}});
  run = Cairn("explore " + missing.string() + " -o " + out.string());
  EXPECT_EQ(run.code, 1);
  EXPECT_EQ(run.output.rfind("cairn: " + missing.string() + ": library: ", 0), 0u) << run.output;
  EXPECT_EQ(std::count(run.output.begin(), run.output.end(), '\n'), 1) << run.output;
  run = Cairn("explore " + (folder_ / "nothing.json").string() + " -o " + out.string());
  EXPECT_EQ(run.output, "cairn: " + (folder_ / "nothing.json").string() + ": no such spec file\n");
  EXPECT_FALSE(fs::exists(out)) << "nothing is written for a refused spec";
}

TEST_F(ExploreCli, AFolderHoldsOneSweep) {
  const fs::path out = folder_ / "out";
  const fs::path one = WriteSpec("one.json", 1);
  ASSERT_EQ(
      Cairn("explore " + one.string() + " -o " + out.string() + " --no-thumbnails --quiet").code,
      0);
  const fs::path two = WriteSpec("two.json", 3);
  const auto run = Cairn("explore " + two.string() + " -o " + out.string() + " --quiet");
  EXPECT_EQ(run.code, 1);
  EXPECT_EQ(run.output, "cairn: " + out.string() +
                            ": holds another sweep (its spec.json differs from " + two.string() +
                            "); give another -o, or remove the folder\n");
}

TEST_F(ExploreCli, PrintSbatchWritesTheScriptsAndSubmitsNothing) {
  const fs::path spec = WriteSpec("sweep.json", 3);  // 6 tasks
  const fs::path out = folder_ / "out";
  const auto run = Cairn("explore " + spec.string() + " -o " + out.string() +
                         " --print-sbatch --max-parallel 2 --partition short");
  ASSERT_EQ(run.code, 0) << run.output;
  EXPECT_NE(run.output.find("#SBATCH --array=0-5%2"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("#SBATCH --partition=short"), std::string::npos);
  EXPECT_NE(run.output.find("sbatch --dependency=afterok:"), std::string::npos);
  EXPECT_TRUE(fs::is_regular_file(out / "slurm/array.sbatch"));
  EXPECT_TRUE(fs::is_regular_file(out / "slurm/merge.sbatch"));
  EXPECT_FALSE(fs::exists(out / "slurm/submitted.json"));
  EXPECT_EQ(Cairn("explore " + spec.string() + " -o " + out.string() + " --slurm --jobs 2").output,
            "cairn: --slurm: Slurm runs the shards; drop --shard and --jobs\n");
}

}  // namespace
