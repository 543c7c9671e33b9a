// The sweep's shape (explore/sweep.h), its results (explore/results.h) and
// its Slurm scripts (explore/slurm.h): a spec is read or refused with one
// line naming the key, its tasks are a fixed product with fixed ids, shards
// partition them, a task counts as done only with its own result, results
// rank and export as documented.
#include "engine/explore/sweep.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "engine/core/atomic_file.h"
#include "engine/core/error.h"
#include "engine/explore/results.h"
#include "engine/explore/slurm.h"
#include "engine/explore/task.h"

namespace cairn::explore {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const fs::path kLibrary = fs::path(CAIRN_SOURCE_DIR) / "assets/stones/default";

json BaseSpec() {
  return json{{"schema", "cairn.explore/1"},
              {"library", kLibrary.string()},
              {"structures", json::array({json{{"kind", "tower"}, {"stones", 2}}})},
              {"presets", json::array({"default", "paper"})},
              {"seeds", json{{"from", 1}, {"count", 3}}}};
}

std::string Refusal(const json& document) {
  try {
    OpenSweepLibrary(SweepSpecFromJson(document, "sweep.json"));
  } catch (const InputError& error) {
    return error.what();
  }
  return "(accepted)";
}

TEST(SweepSpec, BadSpecsAreRefusedWithOneLineNamingTheKey) {
  json unknown_parameter = BaseSpec();
  unknown_parameter["parameters"] = json{{"restartz", json::array({3, 5})}};
  EXPECT_EQ(
      Refusal(unknown_parameter),
      "sweep.json: parameters.restartz: unknown planner parameter (docs/planner.md lists them)");

  json empty_range = BaseSpec();
  empty_range["parameters"] = json{{"restarts", json::array()}};
  EXPECT_EQ(Refusal(empty_range),
            "sweep.json: parameters.restarts: empty range: give at least one value");

  json empty_seeds = BaseSpec();
  empty_seeds["seeds"] = json{{"from", 1}, {"count", 0}};
  EXPECT_EQ(Refusal(empty_seeds), "sweep.json: seeds: empty range: count is 0");

  json no_library = BaseSpec();
  no_library["library"] = "/nonexistent/stones";
  EXPECT_EQ(Refusal(no_library).rfind("sweep.json: library: ", 0), 0u) << Refusal(no_library);
  EXPECT_NE(Refusal(no_library).find("/nonexistent/stones"), std::string::npos);

  json unknown_key = BaseSpec();
  unknown_key["seed"] = 3;
  EXPECT_EQ(Refusal(unknown_key).rfind("sweep.json: seed: unknown key (known: ", 0), 0u)
      << Refusal(unknown_key);

  json wall = BaseSpec();
  wall["structures"] = json::array({json{{"kind", "wall"}}});
  EXPECT_EQ(Refusal(wall),
            "sweep.json: structures[0].kind: 'wall': Cairn plans single-file towers only so far "
            "(cairns and walls are not built yet); use \"tower\"");

  json variants = BaseSpec();
  variants["variants"] = 4;
  EXPECT_EQ(Refusal(variants).rfind(
                "sweep.json: variants: 4: a sweep task makes one plan (design variants of one "
                "request are `cairn plan --variants K`)",
                0),
            0u);

  json bad_value = BaseSpec();
  bad_value["parameters"] = json{{"restarts", json::array({-2})}};
  EXPECT_EQ(Refusal(bad_value).rfind("sweep.json: parameters.restarts: ", 0), 0u)
      << Refusal(bad_value);

  json big_pool = BaseSpec();
  big_pool["pools"] = json::array({json{{"select", "random"}, {"size", 500}}});
  EXPECT_EQ(Refusal(big_pool).rfind("sweep.json: pools[0].size: 500 stones, but ", 0), 0u)
      << Refusal(big_pool);

  json unknown_stone = BaseSpec();
  unknown_stone["pools"] = json::array({json{{"ids", json::array({"no_such_stone"})}}});
  EXPECT_NE(Refusal(unknown_stone).find("no_such_stone"), std::string::npos);

  json bad_preset = BaseSpec();
  bad_preset["presets"] = json::array({"fast"});
  EXPECT_EQ(Refusal(bad_preset),
            "sweep.json: presets[0]: preset 'fast': unknown (use 'paper' or 'default')");

  json wrong_schema = BaseSpec();
  wrong_schema["schema"] = "cairn.plan/1";
  EXPECT_EQ(Refusal(wrong_schema), "sweep.json: schema: must be \"cairn.explore/1\"");
  EXPECT_EQ(Refusal(json::array()), "sweep.json: the spec: must be a JSON object");
}

TEST(SweepSpec, TheLibraryIsReadFromTheSpecsFolder) {
  json document = BaseSpec();
  document["library"] = "stones/default";
  const SweepSpec spec =
      SweepSpecFromJson(document, fs::path(CAIRN_SOURCE_DIR) / "assets/sweep.json");
  EXPECT_EQ(spec.library, fs::path(CAIRN_SOURCE_DIR) / "assets/stones/default");
}

TEST(ExpandTasks, TheProductInAFixedOrderWithFixedIds) {
  json document = BaseSpec();
  document["parameters"] = json{{"restarts", json{{"from", 2}, {"to", 6}, {"count", 3}}}};
  const SweepSpec spec = SweepSpecFromJson(document, "sweep.json");
  const std::vector<ExploreTask> tasks = ExpandTasks(spec);
  ASSERT_EQ(tasks.size(), 2u * 3u * 3u);  // presets × restarts × seeds
  EXPECT_EQ(tasks[0].id, "0000");
  EXPECT_EQ(tasks[17].id, "0017");
  // Seeds vary fastest, then the parameter, then the preset.
  EXPECT_EQ(tasks[0].preset, "default");
  EXPECT_EQ(tasks[0].sets, (std::vector<std::pair<std::string, std::string>>{{"restarts", "2"}}));
  EXPECT_EQ(tasks[1].seed, 2u);
  EXPECT_EQ(tasks[3].sets[0].second, "4");
  EXPECT_EQ(tasks[6].sets[0].second, "6");
  EXPECT_EQ(tasks[9].preset, "paper");
  EXPECT_EQ(tasks[9].Parameters().restarts, 2);
  EXPECT_EQ(tasks[9].Parameters().preset, "paper");
  // The same spec gives the same list.
  const std::vector<ExploreTask> again = ExpandTasks(SweepSpecFromJson(document, "sweep.json"));
  for (size_t i = 0; i < tasks.size(); ++i) EXPECT_EQ(tasks[i].ToJson(), again[i].ToJson());
}

TEST(Shard, ShardsPartitionTheTasks) {
  const std::vector<ExploreTask> tasks = ExpandTasks(SweepSpecFromJson(BaseSpec(), "sweep.json"));
  std::multiset<int> seen;
  for (int i = 0; i < 4; ++i) {
    const Shard shard = ParseShard(std::to_string(i) + "/4");
    for (const ExploreTask& task : tasks)
      if (shard.Contains(task)) seen.insert(task.index);
  }
  EXPECT_EQ(seen.size(), tasks.size());
  EXPECT_EQ(std::set<int>(seen.begin(), seen.end()).size(), tasks.size());
  for (const char* bad : {"4/4", "-1/4", "1", "a/b", "0/0", "1/2/3"}) {
    try {
      ParseShard(bad);
      ADD_FAILURE() << bad << " accepted";
    } catch (const InputError& error) {
      EXPECT_EQ(std::string(error.what()),
                std::string("--shard '") + bad + "': expected I/N with 0 <= I < N");
    }
  }
}

TaskOutcome Outcome(const std::string& id, bool complete, bool stands, double load, double cost) {
  TaskOutcome o;
  o.id = id;
  o.complete = complete;
  o.stands = stands;
  o.placed = complete ? 3 : 2;
  o.requested = 3;
  o.load_factor = load;
  o.total_cost = cost;
  o.outcome = complete ? "complete" : "no feasible pose at step 3";
  return o;
}

TEST(TaskOutcome, RanksStandingCompletePlansFirstThenTheTiltMargin) {
  const TaskOutcome standing_sturdy = Outcome("0003", true, true, 0.2, 0.9);
  const TaskOutcome standing_weak = Outcome("0001", true, true, 0.1, 0.1);
  const TaskOutcome falling = Outcome("0000", true, false, 0.5, 0.1);
  const TaskOutcome incomplete = Outcome("0002", false, true, 0.5, 0.1);
  EXPECT_TRUE(standing_sturdy.RanksBefore(standing_weak));
  EXPECT_TRUE(standing_weak.RanksBefore(falling));
  EXPECT_TRUE(standing_weak.RanksBefore(incomplete));
  EXPECT_FALSE(falling.RanksBefore(standing_weak));
  TaskOutcome twin_better = standing_weak;
  twin_better.id = "0009";
  twin_better.twin_runs = 2;
  twin_better.twin_complete = 2;
  EXPECT_TRUE(twin_better.RanksBefore(standing_sturdy));
}

class SweepFolder : public ::testing::Test {
 protected:
  void SetUp() override {
    out_ = fs::temp_directory_path() /
           ("cairn-explore-test-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(out_);
  }
  void TearDown() override { fs::remove_all(out_); }
  fs::path out_;
};

TEST_F(SweepFolder, ATaskIsDoneOnlyWithItsOwnReadableResult) {
  const SweepSpec spec = SweepSpecFromJson(BaseSpec(), "sweep.json");
  const std::vector<ExploreTask> tasks = ExpandTasks(spec);
  const ExploreTask& task = tasks[1];
  EXPECT_FALSE(TaskDone(out_, task));
  const stones::StoneLibrary library = OpenSweepLibrary(spec);
  const fs::path folder = TaskFolder(out_, task);
  const TaskOutcome outcome = RunTask(spec, task, library, folder, 2);
  ASSERT_FALSE(outcome.failed) << outcome.error;
  EXPECT_TRUE(fs::is_regular_file(folder / "plan.json"));
  EXPECT_FALSE(TaskDone(out_, task)) << "no result.json yet: the task is not done";
  WriteOutcome(folder, outcome);
  EXPECT_TRUE(TaskDone(out_, task));
  EXPECT_FALSE(TaskDone(out_, tasks[2])) << "another task's folder";

  // Another spec's task of the same id is not this one.
  ExploreTask other = task;
  other.seed = 99;
  EXPECT_FALSE(TaskDone(out_, other));
  // Half a file (a writer killed mid-write by another tool) is not done.
  { std::ofstream(folder / "result.json") << "{\"schema\": \"cairn.explore-task/1\", \"id\""; }
  EXPECT_FALSE(TaskDone(out_, task));
}

TEST_F(SweepFolder, ATaskIsAFunctionOfItsInputs) {
  const SweepSpec spec = SweepSpecFromJson(BaseSpec(), "sweep.json");
  const ExploreTask task = ExpandTasks(spec)[4];
  const stones::StoneLibrary library = OpenSweepLibrary(spec);
  TaskOutcome a = RunTask(spec, task, library, out_ / "a", 1);
  TaskOutcome b = RunTask(spec, task, library, out_ / "b", 2);
  a.timings = {};
  b.timings = {};
  EXPECT_EQ(OutcomeToJson(a), OutcomeToJson(b));
  EXPECT_EQ(cairn::ReadFile(out_ / "a/plan.json"), cairn::ReadFile(out_ / "b/plan.json"))
      << "the plan is written without timings, whatever the thread count";
}

TEST_F(SweepFolder, TheTwinBuildsThePlanWhenAsked) {
  json document = BaseSpec();
  document["twin"] = json{{"runs", 2}};
  const SweepSpec spec = SweepSpecFromJson(document, "sweep.json");
  const ExploreTask task = ExpandTasks(spec)[0];
  const stones::StoneLibrary library = OpenSweepLibrary(spec);
  const TaskOutcome outcome = RunTask(spec, task, library, out_, 2);
  ASSERT_FALSE(outcome.failed) << outcome.error;
  ASSERT_TRUE(outcome.complete);
  EXPECT_EQ(outcome.twin_runs, 2);
  EXPECT_GE(outcome.twin_complete, 0);
  EXPECT_LE(outcome.twin_complete, 2);
  EXPECT_GT(outcome.twin_mean_stacked, 0.0) << "the twin placed at least one stone";
  EXPECT_GT(outcome.timings.twin_s, 0.0);
  // Without the twin, none of it.
  const TaskOutcome plain =
      RunTask(SweepSpecFromJson(BaseSpec(), "sweep.json"), task, library, out_ / "plain", 2);
  EXPECT_EQ(plain.twin_runs, 0);
}

TEST(SweepSpec, AMergeNeedsNoLibrary) {
  json document = BaseSpec();
  document["library"] = "/moved/away";
  EXPECT_NO_THROW(SweepSpecFromJson(document, "OUT/spec.json"));
}

TEST_F(SweepFolder, CollectRanksWhatIsThereAndListsWhatIsNot) {
  const SweepSpec spec = SweepSpecFromJson(BaseSpec(), "sweep.json");
  const std::vector<ExploreTask> tasks = ExpandTasks(spec);
  for (int i : {0, 2, 5}) {
    TaskOutcome o = Outcome(tasks[static_cast<size_t>(i)].id, i != 2, true, 0.1 * i, 1.0);
    o.task = tasks[static_cast<size_t>(i)].ToJson();
    WriteTaskJson(TaskFolder(out_, tasks[static_cast<size_t>(i)]), tasks[static_cast<size_t>(i)]);
    WriteOutcome(TaskFolder(out_, tasks[static_cast<size_t>(i)]), o);
  }
  const SweepResults results = CollectResults(tasks, out_);
  EXPECT_EQ(results.total, 6);
  ASSERT_EQ(results.ranked.size(), 3u);
  EXPECT_EQ(results.ranked[0].id, "0005");
  EXPECT_EQ(results.ranked[1].id, "0000");
  EXPECT_EQ(results.ranked[2].id, "0002");
  EXPECT_EQ(results.missing, (std::vector<std::string>{"0001", "0003", "0004"}));
  const json document = ResultsToJson(spec, results);
  EXPECT_EQ(document["done"], 3);
  EXPECT_EQ(document["standing_complete"], 2);
  EXPECT_EQ(document["results"][0]["rank"], 1);

  const std::string csv = ResultsCsv(results);
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "rank,id,structure,pool,preset,parameters,seed,outcome,placed,requested,complete,"
            "stands,bullet,mujoco,equilibrium,load_factor,height_m,total_cost,twin_runs,"
            "twin_complete,plan_s,twin_s,render_s,error");
  EXPECT_NE(csv.find("\n1,0005,tower 2,all,paper,,3,complete,"), std::string::npos) << csv;

  const std::string html = GalleryHtml(spec, results, "gallery.png", "Sweep out");
  EXPECT_NE(html.find("<h1>Sweep out</h1>"), std::string::npos);
  EXPECT_NE(html.find("3 of 6 tasks done"), std::string::npos);
  EXPECT_NE(html.find("Not done yet (3): 0001, 0003, 0004"), std::string::npos);
  EXPECT_EQ(html.find("http"), std::string::npos) << "no external assets";
}

TEST(GalleryHtml, EscapesWhatItShows) {
  SweepSpec spec = SweepSpecFromJson(BaseSpec(), "sweep.json");
  SweepResults results;
  results.total = 1;
  TaskOutcome o = Outcome("0000", false, false, 0.0, 0.0);
  o.failed = true;
  o.error = "<script>alert(1)</script> & \"quotes\"";
  o.task = ExpandTasks(spec)[0].ToJson();
  results.ranked.push_back(o);
  const std::string html = GalleryHtml(spec, results, "", "Sweep <out>");
  EXPECT_EQ(html.find("<script>alert"), std::string::npos);
  EXPECT_NE(html.find("<h1>Sweep &lt;out&gt;</h1>"), std::string::npos);
  EXPECT_NE(html.find("&lt;script&gt;alert(1)&lt;/script&gt; &amp; &quot;quotes&quot;"),
            std::string::npos);
  EXPECT_NE(ResultsCsv(results).find("\"<script>alert(1)</script> & \"\"quotes\"\"\""),
            std::string::npos);
}

TEST(Slurm, TheArrayRunsEachShardAndTheMergeWaits) {
  SlurmOptions options;
  options.cairn = "/opt/cairn/bin/cairn";
  options.spec = "/home/ana/sweep's spec.json";
  options.out = "/shared/out";
  options.shards = 12;
  options.max_parallel = 4;
  options.cpus_per_task = 2;
  options.partition = "short";
  EXPECT_EQ(ArrayRange(options), "0-11%4");
  const std::string array = ArrayScript(options);
  EXPECT_NE(array.find("#SBATCH --array=0-11%4\n"), std::string::npos) << array;
  EXPECT_NE(array.find("#SBATCH --cpus-per-task=2\n"), std::string::npos);
  EXPECT_NE(array.find("#SBATCH --partition=short\n"), std::string::npos);
  EXPECT_NE(array.find("#SBATCH --output=/shared/out/slurm/shard-%a.out\n"), std::string::npos);
  EXPECT_NE(array.find("exec '/opt/cairn/bin/cairn' explore '/home/ana/sweep'\\''s spec.json' -o "
                       "'/shared/out' --shard \"$SLURM_ARRAY_TASK_ID/12\" --threads 2\n"),
            std::string::npos)
      << array;
  EXPECT_NE(MergeScript(options).find("exec '/opt/cairn/bin/cairn' explore merge '/shared/out'\n"),
            std::string::npos);
  options.only = {3, 7};
  EXPECT_EQ(ArrayRange(options), "3,7%4");
  options.max_parallel = 0;
  options.only.clear();
  options.shards = 1;
  EXPECT_EQ(ArrayRange(options), "0");
}

}  // namespace
}  // namespace cairn::explore
