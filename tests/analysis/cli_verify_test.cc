// `cairn verify` as a user runs it: a planned tower judged by the
// equilibrium analysis, Bullet and MuJoCo; bad input gives one line and exit 1.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "tests/cli_run.h"

namespace {

namespace fs = std::filesystem;

using cairn::testing::Cairn;
using cairn::testing::CliRun;

const std::string kLibrary = std::string(CAIRN_SOURCE_DIR) + "/assets/stones/default";

fs::path Temp(const std::string& name) {
  const fs::path dir = fs::path(CAIRN_BINARY_DIR) / "tests" / "analysis" / "tmp";
  fs::create_directories(dir);
  return dir / name;
}

// A 2-stone tower on the default library, planned once for all tests.
const fs::path& PlannedTower() {
  static const fs::path path = [] {
    const fs::path plan = Temp("tower.json");
    const CliRun run = Cairn("plan --library " + kLibrary +
                             " --count 2 --seed 1 --no-timing -q -o " + plan.string());
    EXPECT_EQ(run.code, 0) << run.output;
    return plan;
  }();
  return path;
}

nlohmann::json ReadJson(const fs::path& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

void WriteJson(const nlohmann::json& json, const fs::path& path) {
  std::ofstream(path) << json.dump(2);
}

TEST(CairnVerify, EquilibriumPrintsOneTableAndTheLoadFactor) {
  const CliRun run = Cairn("verify " + PlannedTower().string() + " --library " + kLibrary);
  ASSERT_TRUE(run.code == 0 || run.code == 2) << run.output;
  EXPECT_NE(run.output.find("CoM margin mm"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("\n0    "), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("\n1    "), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("Equilibrium: "), std::string::npos) << run.output;
  if (run.code == 0) {
    EXPECT_NE(run.output.find("load factor min "), std::string::npos) << run.output;
    EXPECT_NE(run.output.find(" deg (tilt "), std::string::npos) << run.output;
  }
  EXPECT_EQ(run.output.find("Bullet: "), std::string::npos) << "only the engine asked";
}

TEST(CairnVerify, AllRunsEveryEngineInOneTable) {
  const CliRun run =
      Cairn("verify " + PlannedTower().string() + " --library " + kLibrary + " --engine all");
  ASSERT_TRUE(run.code == 0 || run.code == 2) << run.output;
  EXPECT_NE(run.output.find("Equilibrium: "), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("Bullet: "), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("MuJoCo: "), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("bullet mm"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("mujoco mm"), std::string::npos) << run.output;
}

TEST(CairnVerify, JsonCarriesEveryEnginesVerdict) {
  const CliRun run =
      Cairn("verify " + PlannedTower().string() + " --library " + kLibrary + " --engine all --json",
            false);
  ASSERT_TRUE(run.code == 0 || run.code == 2) << run.output;
  const nlohmann::json json = nlohmann::json::parse(run.output);
  ASSERT_TRUE(json.contains("equilibrium"));
  EXPECT_EQ(json["equilibrium"]["load_factors"].size(), 16u);
  EXPECT_EQ(json["equilibrium"]["blocks"].size(), 2u);
  ASSERT_TRUE(json.contains("bullet"));
  EXPECT_EQ(json["bullet"]["stones"].size(), 2u);
  ASSERT_TRUE(json.contains("mujoco"));
  EXPECT_EQ(json["mujoco"]["stones"].size(), 2u);
  EXPECT_GT(json["mujoco"]["time_s"].get<double>(), 0.0);
  const bool stands = json["equilibrium"]["feasible"].get<bool>() &&
                      json["bullet"]["stands"].get<bool>() && json["mujoco"]["stands"].get<bool>();
  EXPECT_EQ(run.code, stands ? 0 : 2);
}

TEST(CairnVerify, MujocoAloneJudgesOnlyByMujoco) {
  const CliRun run =
      Cairn("verify " + PlannedTower().string() + " --library " + kLibrary + " --engine mujoco");
  ASSERT_TRUE(run.code == 0 || run.code == 2) << run.output;
  EXPECT_NE(run.output.find("MuJoCo: "), std::string::npos) << run.output;
  EXPECT_EQ(run.output.find("Bullet: "), std::string::npos) << run.output;
  EXPECT_EQ(run.output.find("Equilibrium: "), std::string::npos) << run.output;
}

TEST(CairnVerify, UnknownEngineIsOneLine) {
  const CliRun run = Cairn("verify plan.json --library " + kLibrary + " --engine ode");
  EXPECT_EQ(run.code, 1);
  EXPECT_EQ(run.output,
            "cairn: --engine 'ode': unknown engine (equilibrium, bullet, mujoco or all)\n");
}

TEST(CairnVerify, InterpenetratingStonesAreOneLine) {
  nlohmann::json plan = ReadJson(PlannedTower());
  // Sink the second stone 1 cm into the first.
  plan["placements"][1]["settled_pose"]["position"][2] =
      plan["placements"][1]["settled_pose"]["position"][2].get<double>() - 0.01;
  const fs::path path = Temp("sunk.json");
  WriteJson(plan, path);
  const CliRun run = Cairn("verify " + path.string() + " --library " + kLibrary);
  EXPECT_EQ(run.code, 1);
  const std::string first = plan["placements"][0]["stone_id"];
  const std::string second = plan["placements"][1]["stone_id"];
  const std::string prefix = "cairn: " + path.string() + ": blocks '" + first + "' and '" + second +
                             "' interpenetrate by ";
  EXPECT_EQ(run.output.rfind(prefix, 0), 0u) << run.output;
  EXPECT_NE(run.output.find(" mm (more than 2.0 mm)\n"), std::string::npos) << run.output;
  EXPECT_EQ(run.output.find('\n'), run.output.size() - 1) << "one line";
}

TEST(CairnVerify, PlanWithoutSettledPosesIsOneLine) {
  nlohmann::json plan = ReadJson(PlannedTower());
  plan["placements"][0].erase("settled_pose");
  const fs::path path = Temp("unsettled.json");
  WriteJson(plan, path);
  const CliRun run = Cairn("verify " + path.string() + " --library " + kLibrary);
  EXPECT_EQ(run.code, 1);
  EXPECT_EQ(run.output.rfind("cairn: " + path.string(), 0), 0u) << run.output;
  EXPECT_NE(run.output.find("settled_pose"), std::string::npos) << run.output;
  EXPECT_EQ(run.output.find('\n'), run.output.size() - 1) << "one line";
}

TEST(CairnVerify, EveryEngineRefusesAnUnsettledOrInterpenetratingPlan) {
  nlohmann::json unsettled = ReadJson(PlannedTower());
  unsettled["placements"][1]["settled_pose"] = {{"position", {0, 0, 0}},
                                                {"quaternion", {1, 0, 0, 0}}};
  const fs::path unsettled_path = Temp("identity-settled.json");
  WriteJson(unsettled, unsettled_path);
  nlohmann::json sunk = ReadJson(PlannedTower());
  sunk["placements"][1]["settled_pose"]["position"][2] =
      sunk["placements"][1]["settled_pose"]["position"][2].get<double>() - 0.01;
  const fs::path sunk_path = Temp("sunk-engines.json");
  WriteJson(sunk, sunk_path);
  const std::string second = unsettled["placements"][1]["stone_id"];
  for (const std::string engine : {"bullet", "mujoco"}) {
    const CliRun run = Cairn("verify " + unsettled_path.string() + " --library " + kLibrary +
                             " --engine " + engine);
    EXPECT_EQ(run.code, 1) << engine;
    EXPECT_EQ(run.output, "cairn: " + unsettled_path.string() + ": placement 1 (stone '" + second +
                              "') has no settled pose\n")
        << engine;
    const CliRun sunk_run =
        Cairn("verify " + sunk_path.string() + " --library " + kLibrary + " --engine " + engine);
    EXPECT_EQ(sunk_run.code, 1) << engine;
    EXPECT_NE(sunk_run.output.find("interpenetrate by "), std::string::npos) << sunk_run.output;
    EXPECT_EQ(sunk_run.output.find('\n'), sunk_run.output.size() - 1) << "one line";
  }
}

TEST(CairnVerify, PlanWithoutPlacementsIsOneLine) {
  nlohmann::json plan = ReadJson(PlannedTower());
  plan["placements"] = nlohmann::json::array();
  plan["stability"].erase("equilibrium");  // its levels would not match
  const fs::path path = Temp("empty.json");
  WriteJson(plan, path);
  const CliRun run = Cairn("verify " + path.string() + " --library " + kLibrary);
  EXPECT_EQ(run.code, 1);
  EXPECT_EQ(run.output, "cairn: " + path.string() + ": no placements\n");
}

}  // namespace
