// `cairn plan` as a user runs it: bad input gives one line and a non-zero exit.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "tests/cli_run.h"

namespace {

namespace fs = std::filesystem;

using cairn::testing::Cairn;
using cairn::testing::CliRun;

const std::string kClean = std::string(CAIRN_SHARED_DIR) + "/stones/scanned/clean";
// Ten scanned stones a 40 cm wall of two courses is planned from.
const std::string kWallPool =
    "stone_001,stone_008,stone_014,stone_017,stone_020,stone_032,stone_051,stone_059,stone_003,"
    "stone_040";

fs::path Temp(const std::string& name) {
  const fs::path dir = fs::path(CAIRN_BINARY_DIR) / "tests" / "planning" / "tmp";
  fs::create_directories(dir);
  return dir / name;
}

TEST(CairnPlan, MissingLibraryIsOneLineAndExitOne) {
  const CliRun run =
      Cairn("plan --library /no/such/library --count 2 -o " + Temp("never.json").string());
  EXPECT_EQ(run.code, 1);
  EXPECT_EQ(run.output, "cairn: library '/no/such/library': no such folder\n");
}

TEST(CairnPlan, UnknownStoneIdIsOneLineAndExitOne) {
  const CliRun run =
      Cairn("plan --library " + kClean + " --pool stone_000,stone_999 --count 1 -o " +
            Temp("never.json").string());
  EXPECT_EQ(run.code, 1);
  EXPECT_EQ(run.output, "cairn: unknown stone id 'stone_999' in library " + kClean + "\n");
}

TEST(CairnPlan, CountLargerThanThePoolIsOneLineAndExitOne) {
  const CliRun run =
      Cairn("plan --library " + kClean + " --pool stone_000,stone_001 --count 3 -o " +
            Temp("never.json").string());
  EXPECT_EQ(run.code, 1);
  EXPECT_EQ(run.output, "cairn: --count 3: larger than the pool of 2 stones\n");
}

TEST(CairnPlan, MalformedParameterFileIsOneLineAndExitOne) {
  const fs::path params = Temp("malformed_params.json");
  std::ofstream(params) << "{\"w1\": 0.2,,}";
  const CliRun run = Cairn("plan --library " + kClean + " --pool stone_000 --count 1 --params " +
                           params.string() + " -o " + Temp("never.json").string());
  EXPECT_EQ(run.code, 1);
  EXPECT_EQ(run.output.rfind("cairn: " + params.string() + ": not valid JSON (", 0), 0u)
      << run.output;
  EXPECT_EQ(run.output.find('\n'), run.output.size() - 1) << run.output;
}

TEST(CairnPlan, UnknownParameterIsOneLineAndExitOne) {
  const CliRun run =
      Cairn("plan --library " + kClean + " --pool stone_000 --count 1 --set w9=1 -o " +
            Temp("never.json").string());
  EXPECT_EQ(run.code, 1);
  EXPECT_EQ(run.output, "cairn: parameter 'w9': unknown\n");
}

TEST(CairnPlan, PlansAndWritesThePlan) {
  const fs::path out = Temp("cli_plan.json");
  fs::remove(out);
  const CliRun run =
      Cairn("plan --library " + kClean + " --pool stone_012,stone_013 --count 1 -o " +
            out.string() + " --no-timing --set restarts=2");
  EXPECT_EQ(run.code, 0) << run.output;
  EXPECT_NE(run.output.find("Plan written to " + out.string()), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("Verdict: stands"), std::string::npos) << run.output;
  EXPECT_TRUE(fs::exists(out));
}

TEST(CairnPlan, VariantsAreWrittenBesideThePlanBestFirst) {
  const fs::path out = Temp("variants.json");
  for (const char* name :
       {"variants.json", "variants-2.json", "variants-3.json", "variants-variants.png"}) {
    fs::remove(Temp(name));
  }
  const CliRun run = Cairn("plan --library " + kClean +
                           " --pool stone_012,stone_013,stone_020 --count 1 --variants 2 -o " +
                           out.string() + " --no-timing --set restarts=2");
  EXPECT_EQ(run.code, 0) << run.output;
  EXPECT_NE(run.output.find("Planning 2 variants of a tower of 1 from 3 stones"), std::string::npos)
      << run.output;
  EXPECT_NE(run.output.find("kept: "), std::string::npos) << run.output;
  EXPECT_TRUE(fs::exists(out));
  EXPECT_TRUE(fs::exists(Temp("variants-2.json")));
  EXPECT_FALSE(fs::exists(Temp("variants-3.json")));
  // Side by side, rendered headless (EGL).
  EXPECT_NE(run.output.find("Side by side: " + Temp("variants-variants.png").string()),
            std::string::npos)
      << run.output;
  EXPECT_GT(fs::file_size(Temp("variants-variants.png")), 10000u);
}

TEST(CairnPlan, TooFewVariantsWithinTheAttemptsIsExitTwoWithTheCounts) {
  const fs::path out = Temp("few_variants.json");
  const CliRun run = Cairn("plan --library " + kClean +
                           " --pool stone_012,stone_013 --count 1 --variants 3 "
                           "--variant-attempts 1 -q -o " +
                           out.string() + " --no-timing --set restarts=2");
  EXPECT_EQ(run.code, 2) << run.output;
  EXPECT_EQ(run.output,
            "cairn: found 1 of 3 variants in 1 tower (0 incomplete, 0 falling, 0 too close to "
            "another)\n");
  EXPECT_TRUE(fs::exists(out));
}

TEST(CairnPlan, AWallIsPlannedCourseByCourse) {
  const fs::path out = Temp("wall.json");
  fs::remove(out);
  const CliRun run =
      Cairn("plan --library " + kClean + " --pool " + kWallPool +
            " --structure wall --length 0.4 --courses 2 -o " + out.string() + " --no-timing");
  EXPECT_EQ(run.code, 0) << run.output;
  EXPECT_NE(run.output.find("Planning a wall 40 cm long, 16 cm thick, 2 courses"),
            std::string::npos)
      << run.output;
  EXPECT_NE(run.output.find("course 0, on ground"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("course 1, on stone_"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("Verdict: stands"), std::string::npos) << run.output;
  std::ifstream in(out);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("\"kind\": \"wall\""), std::string::npos);
  EXPECT_NE(text.find("\"rests_on\""), std::string::npos);
}

TEST(CairnPlan, ACairnIsARingThenOneFewerACourse) {
  const fs::path out = Temp("cairn.json");
  fs::remove(out);
  const CliRun run =
      Cairn("plan --library " + kClean + " --pool " + kWallPool +
            " --structure cairn --base 3 --count 6 -o " + out.string() + " --no-timing");
  EXPECT_EQ(run.code, 0) << run.output;
  EXPECT_NE(run.output.find("Planning a cairn of 6 on a base of 3"), std::string::npos)
      << run.output;
  EXPECT_NE(run.output.find("course 2, on stone_"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("Verdict: stands (6 stones"), std::string::npos) << run.output;
  const CliRun bad = Cairn("plan --library " + kClean + " --pool " + kWallPool +
                           " --structure cairn --base 3 --count 7 -o " + out.string());
  EXPECT_EQ(bad.code, 1);
  EXPECT_EQ(bad.output, "cairn: cairn: a base of 3 carries 3 to 6 stones in all, not 7\n");
}

TEST(CairnPlan, AnUnknownStructureOrAWallWithVariantsIsOneLineAndExitOne) {
  const std::string out = Temp("never.json").string();
  CliRun run = Cairn("plan --library " + kClean + " --structure dome -o " + out);
  EXPECT_EQ(run.code, 1);
  EXPECT_EQ(run.output, "cairn: --structure: structure 'dome' is not one of tower, wall, cairn\n");
  run = Cairn("plan --library " + kClean + " --pool " + kWallPool +
              " --structure wall --variants 2 -o " + out);
  EXPECT_EQ(run.code, 1);
  EXPECT_EQ(run.output, "cairn: --variants: only towers have variants so far\n");
  run = Cairn("plan --library " + kClean + " --pool " + kWallPool +
              " --structure wall --length -1 -o " + out);
  EXPECT_EQ(run.code, 1);
  EXPECT_EQ(run.output, "cairn: wall: length must be a positive number of metres\n");
}

}  // namespace
