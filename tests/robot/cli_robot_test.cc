// `cairn robot fk|ik` as a user runs them: a pose from fk is solved back by
// ik, and bad input is one line.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <string>

#include "tests/cli_run.h"

namespace {

using cairn::testing::Cairn;
using cairn::testing::CliRun;

TEST(CairnRobot, IkSolvesWhatFkPrintsAndNamesTheNearestSolution) {
  const CliRun fk = Cairn("robot fk --model ur10 --joints 10,-80,70,-60,-95,20 --json", false);
  ASSERT_EQ(fk.code, 0) << fk.output;
  const nlohmann::json pose = nlohmann::json::parse(fk.output)["flange_pose"];
  char text[256];
  std::snprintf(text, sizeof text, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g", pose[0].get<double>(),
                pose[1].get<double>(), pose[2].get<double>(), pose[3].get<double>(),
                pose[4].get<double>(), pose[5].get<double>());
  const CliRun ik = Cairn(std::string("robot ik --model ur10 --pose ") + text +
                              " --current 12,-78,72,-58,-93,22 --json",
                          false);
  ASSERT_EQ(ik.code, 0) << ik.output;
  const nlohmann::json result = nlohmann::json::parse(ik.output);
  ASSERT_GE(result["solutions"].size(), 2u);
  int nearest = 0;
  for (const nlohmann::json& s : result["solutions"]) {
    EXPECT_LT(s["position_error_m"].get<double>(), 1e-9);
    EXPECT_LT(s["rotation_error_rad"].get<double>(), 1e-9);
    if (!s["nearest"].get<bool>()) continue;
    ++nearest;
    const double expected[6] = {10, -80, 70, -60, -95, 20};
    for (int j = 0; j < 6; ++j) {
      EXPECT_NEAR(s["joints_rad"][j].get<double>(), expected[j] * M_PI / 180.0, 1e-7) << j;
    }
  }
  EXPECT_EQ(nearest, 1);
}

TEST(CairnRobot, AnUnreachablePoseExitsTwoWithTheReason) {
  const CliRun run = Cairn("robot ik --model ur10 --pose 5,0,0,0,0,0");
  EXPECT_EQ(run.code, 2);
  EXPECT_NE(run.output.find("cairn: --pose '5,0,0,0,0,0': unreachable: "), std::string::npos)
      << run.output;
}

TEST(CairnRobot, BadInputIsOneLine) {
  CliRun run = Cairn("robot fk --joints 1,2");
  EXPECT_EQ(run.code, 1);
  EXPECT_EQ(run.output, "cairn: --joints '1,2': expected 6 comma-separated numbers\n");
  run = Cairn("robot fk --model ur3 --joints 0,0,0,0,0,0");
  EXPECT_EQ(run.code, 1);
  EXPECT_EQ(run.output, "cairn: unknown robot model 'ur3' (ur10 or ur5e)\n");
  run = Cairn("robot fk --joints 0,0,0,0,0,0 --unit grad");
  EXPECT_EQ(run.code, 1);
  EXPECT_EQ(run.output, "cairn: --unit 'grad': deg or rad\n");
}

TEST(CairnRobot, FkWithTheCellGivesTheTcpInTheCell) {
  const CliRun run = Cairn("robot fk --joints 0,-90,90,-90,-90,0 --json --cell " +
                               std::string(CAIRN_SOURCE_DIR) + "/assets/cells/ur10_table.json",
                           false);
  ASSERT_EQ(run.code, 0) << run.output;
  const nlohmann::json json = nlohmann::json::parse(run.output);
  // The shipped cell: base at (0, -0.75, 0), a 0.20 m tool along the flange z.
  EXPECT_NEAR(json["tcp_pose_in_cell"][1].get<double>(),
              json["flange_pose"][1].get<double>() - 0.75, 1e-9);
  EXPECT_EQ(json["model"], "ur10");
}

}  // namespace
