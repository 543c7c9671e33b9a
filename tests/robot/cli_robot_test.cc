// `cairn robot fk|ik` as a user runs them: a pose from fk is solved back by
// ik, and bad input is one line; `cairn simulate --cell` draws its pool from
// the stones the cell's gripper can hold; `cairn plan --cell` proposes only
// poses the arm can place.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "tests/cli_run.h"
#include "tests/robot/test_cell.h"

namespace {

using cairn::testing::Cairn;
using cairn::testing::CliRun;

namespace fs = std::filesystem;

// A library folder `dir`/library of the scanned `stones` (copied from
// ../shared) and boxes named by their size in cm (x, y, z; the scanned
// stones' unit), each an OBJ with one corner at the origin.
fs::path TestLibrary(const fs::path& dir, const std::vector<std::string>& stones,
                     const std::vector<std::pair<std::string, Eigen::Vector3d>>& boxes) {
  fs::remove_all(dir);
  fs::create_directories(dir / "library");
  for (const std::string& id : stones) {
    fs::copy_file(fs::path(CAIRN_SHARED_DIR) / "stones" / "scanned" / "clean" / (id + ".obj"),
                  dir / "library" / (id + ".obj"));
  }
  for (const auto& [name, size] : boxes) {
    std::ofstream obj(dir / "library" / (name + ".obj"));
    for (int corner = 0; corner < 8; ++corner) {
      // The corners in the order the faces below use: bottom ring, top ring.
      const int ring = corner % 4;
      obj << "v " << ((ring == 1 || ring == 2) ? size.x() : 0.0) << " "
          << (ring >= 2 ? size.y() : 0.0) << " " << (corner >= 4 ? size.z() : 0.0) << "\n";
    }
    obj << "f 1 3 2\nf 1 4 3\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\nf 2 3 7\nf 2 7 6\n"
           "f 3 4 8\nf 3 8 7\nf 4 1 5\nf 4 5 8\n";
  }
  return dir / "library";
}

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

TEST(CairnSimulateCell, ThePoolLeavesOutStonesTheGripperCannotHoldOrTakeFromTheTray) {
  const fs::path dir = fs::path(CAIRN_BINARY_DIR) / "tmp" / "robot_cli" / "simulate_pool";
  // A 30 cm cube: the most stackable stone of the library, and wider than
  // the gripper's 15.5 cm stroke every way. A 17 x 17 x 3 cm slab, wider
  // than the stroke across its broad faces: the gripper holds it only
  // pinched across its thickness, from the side, which it cannot do lying in
  // the tray on its broad face.
  TestLibrary(dir, {"stone_001", "stone_002"},
              {{"cube", Eigen::Vector3d(30, 30, 30)}, {"slab", Eigen::Vector3d(17, 17, 3)}});
  const CliRun run = Cairn("simulate --library " + (dir / "library").string() +
                           " --unit cm --cell " + cairn::testing::ShippedCellPath().string() +
                           " --pool 2 --stones 1 --runs 1 --measure truth --no-render -o " +
                           (dir / "out").string());
  ASSERT_EQ(run.code, 0) << run.output;
  EXPECT_NE(run.output.find("leaving out cube, which the gripper cannot hold: "), std::string::npos)
      << run.output;
  const size_t slab_line = run.output.find(
      "leaving out slab, which the gripper cannot take from the tray (on its broad face): its best "
      "approach is ");
  ASSERT_NE(slab_line, std::string::npos) << run.output;
  const std::string slab_reason = run.output.substr(slab_line, run.output.find('\n', slab_line));
  EXPECT_NE(slab_reason.find("° from vertical as it lies (at most 30°)"), std::string::npos)
      << slab_reason;
  const nlohmann::json results = nlohmann::json::parse(std::ifstream(dir / "out" / "results.json"));
  EXPECT_EQ(results["pool"], nlohmann::json::array({"stone_001", "stone_002"})) << results["pool"];
  // Without the cell the cube is the first of the pool.
  const CliRun plain =
      Cairn("simulate --library " + (dir / "library").string() +
            " --unit cm --pool 2 --stones 1 --runs 1 --measure truth --no-render -o " +
            (dir / "plain").string());
  ASSERT_EQ(plain.code, 0) << plain.output;
  EXPECT_NE(plain.output.find("pool cube, slab"), std::string::npos) << plain.output;
}

TEST(CairnPlanCell, ProposesOnlyPosesTheArmCanPlace) {
  const fs::path dir = fs::path(CAIRN_BINARY_DIR) / "tmp" / "robot_cli" / "plan_cell";
  // The flat slab a planner likes best as a base, which the gripper can pinch
  // only across its thickness, from the side: no arm can take it from the
  // tray, so no pose of it is placeable.
  TestLibrary(dir, {"stone_001", "stone_002", "stone_003"}, {{"slab", Eigen::Vector3d(17, 17, 3)}});
  const auto stones_of = [](const fs::path& plan) {
    std::vector<std::string> ids;
    const nlohmann::json document = nlohmann::json::parse(std::ifstream(plan));
    for (const auto& p : document["placements"]) {
      ids.push_back(p["stone_id"].get<std::string>());
    }
    return ids;
  };
  const std::string common = "plan --library " + (dir / "library").string() +
                             " --count 2 --seed 1 --threads 2 --no-timing --set max_tray_tilt=0.35";
  const CliRun plain = Cairn(common + " -o " + (dir / "plain.json").string());
  ASSERT_EQ(plain.code, 0) << plain.output;
  const std::vector<std::string> planned = stones_of(dir / "plain.json");
  ASSERT_FALSE(planned.empty());
  EXPECT_EQ(planned.front(), "slab") << plain.output;

  const CliRun with_cell = Cairn(common + " --cell " + cairn::testing::ShippedCellPath().string() +
                                 " -o " + (dir / "cell.json").string());
  ASSERT_EQ(with_cell.code, 0) << with_cell.output;
  EXPECT_NE(with_cell.output.find(
                "only poses the ur10 arm can grasp and set down (within 20 deg of how each stone "
                "lies in the tray)"),
            std::string::npos)
      << with_cell.output;
  const std::vector<std::string> reachable = stones_of(dir / "cell.json");
  EXPECT_EQ(reachable.size(), 2u) << with_cell.output;
  for (const std::string& id : reachable) EXPECT_NE(id, "slab") << with_cell.output;
}

}  // namespace
