// Grasps (issue 17): the gripper's solids, candidates on textbook shapes
// (a box across its narrow width, a too-wide box, a wedge steeper than the
// friction angle), the reach check at the tray and the tower, the cache, and
// the acceptance run over the 66 clean scanned stones.
#include "engine/robot/grasp.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>

#include "engine/core/error.h"
#include "engine/geometry/triangle_mesh.h"
#include "engine/robot/cell.h"
#include "engine/robot/grasp_cache.h"
#include "engine/robot/grasp_trial.h"
#include "engine/robot/gripper.h"
#include "engine/stones/stone_library.h"
#include "tests/robot/test_cell.h"

namespace cairn::robot {
namespace {

namespace fs = std::filesystem;

fs::path TempDir() {
  auto dir = fs::path(CAIRN_BINARY_DIR) / "tmp" / "robot_grasp" /
             ::testing::UnitTest::GetInstance()->current_test_info()->name();
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

using cairn::testing::ShippedCell;

// A Robotiq 2F-85-like parallel gripper (85 mm stroke).
Gripper Parallel(double friction = 0.5) {
  Gripper g;
  g.kind = Gripper::Kind::kParallel;
  g.stroke = 0.085;
  g.finger_width = 0.022;
  g.finger_thickness = 0.01;
  g.finger_depth = 0.05;
  g.palm_size = Eigen::Vector3d(0.12, 0.07, 0.08);
  g.friction = friction;
  g.max_grip_force = 100;
  g.max_payload = 5;
  return g;
}

stones::Stone StoneOf(const std::string& id, geometry::TriangleMesh mesh) {
  return stones::BuildStone(id, id + ".obj", std::move(mesh), stones::ImportOptions{});
}

// An equilateral triangular prism: side `side` in x-z, `length` along y.
geometry::TriangleMesh Prism(double side, double length) {
  geometry::TriangleMesh mesh;
  const double h = side * std::sqrt(3.0) / 2;
  for (double y : {-length / 2, length / 2}) {
    mesh.vertices.emplace_back(-side / 2, y, 0);
    mesh.vertices.emplace_back(side / 2, y, 0);
    mesh.vertices.emplace_back(0, y, h);
  }
  // Outward: the y = -L/2 end (0, 1, 2) seen from -y is clockwise -> (0, 2, 1).
  mesh.faces = {{0, 2, 1}, {3, 4, 5}, {0, 1, 4}, {0, 4, 3},
                {1, 2, 5}, {1, 5, 4}, {2, 0, 3}, {2, 3, 5}};
  return mesh;
}

// ---- the gripper's solids ----

TEST(Gripper, SolidsSitInTheTcpFrame) {
  const Gripper g = ShippedCell().gripper;
  const std::vector<PlacedSolid> solids = GripperSolids(g, 0.08);
  ASSERT_EQ(solids.size(), 4u);
  EXPECT_EQ(solids[0].name, "palm");
  EXPECT_EQ(solids[0].solid.box_size, g.palm_size);
  // The palm's face towards the fingers lies at z = -finger_depth.
  EXPECT_NEAR(solids[0].pose.translation().z() + g.palm_size.z() / 2, -g.finger_depth, 1e-15);
  const char* names[] = {"finger A", "finger B", "finger C"};
  for (int i = 1; i <= 3; ++i) {
    const PlacedSolid& finger = solids[static_cast<size_t>(i)];
    EXPECT_EQ(finger.name, names[i - 1]);
    const double side = i == 1 ? 1.0 : -1.0;
    // Inner face at x = side * opening / 2, tip at z = 0.
    EXPECT_NEAR(finger.pose.translation().x() - side * g.finger_thickness / 2, side * 0.04, 1e-15);
    EXPECT_NEAR(finger.pose.translation().z() + g.finger_depth / 2, 0.0, 1e-15);
  }
  EXPECT_NEAR(solids[2].pose.translation().y(), g.finger_spacing / 2, 1e-15);
  EXPECT_NEAR(solids[3].pose.translation().y(), -g.finger_spacing / 2, 1e-15);
  // Placed by a TCP pose.
  Eigen::Isometry3d tcp = Eigen::Isometry3d::Identity();
  tcp.translation() = Eigen::Vector3d(0.1, 0.2, 0.3);
  EXPECT_TRUE(PlaceSolids(solids, tcp)[0].pose.isApprox(tcp * solids[0].pose));
  try {
    GripperSolids(g, 0.2);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& error) {
    EXPECT_STREQ(error.what(), "gripper opening 0.2 m is outside [0, 0.155]");
  }
}

// ---- candidates on textbook shapes ----

TEST(Grasp, BoxIsGraspedAcrossItsNarrowWidthExactly) {
  const stones::Stone box = StoneOf("box", geometry::MakeBox({0.05, 0.12, 0.08}));
  const GraspSet set = ComputeGraspCandidates(box, Parallel());
  ASSERT_FALSE(set.candidates.empty()) << set.reason;
  EXPECT_EQ(set.reason, "");
  double narrowest = 1.0;
  const GraspCandidate* across = nullptr;
  for (const GraspCandidate& c : set.candidates) {
    EXPECT_LE(c.width, 0.085);
    EXPECT_GE(c.quality.friction_margin, 0.0);
    EXPECT_GE(c.quality.hold_margin, 1.0);
    if (c.width < narrowest) {
      narrowest = c.width;
      across = &c;
    }
  }
  ASSERT_NE(across, nullptr);
  EXPECT_NEAR(across->width, 0.05, 1e-9);
  // Closing along x, contacts on the faces x = +-0.025, normals exactly along
  // the closing line: the whole friction angle is margin.
  EXPECT_NEAR(std::abs(across->stone_to_tcp.linear().col(0).x()), 1.0, 1e-9);
  ASSERT_EQ(across->contacts.size(), 2u);
  EXPECT_NEAR(std::abs(across->contacts[0].x()), 0.025, 1e-9);
  EXPECT_NEAR(std::abs(across->contacts[1].x()), 0.025, 1e-9);
  EXPECT_NEAR(across->quality.friction_margin, std::atan(0.5), 1e-6);
  // The TCP is centred between the contacts.
  EXPECT_NEAR(across->stone_to_tcp.translation().x(), 0.0, 1e-9);
  // Best first.
  for (size_t i = 1; i < set.candidates.size(); ++i) {
    EXPECT_GE(set.candidates[i - 1].quality.score, set.candidates[i].quality.score);
  }
}

TEST(Grasp, TooWideBoxHasNoPairWithinTheStroke) {
  const stones::Stone box = StoneOf("wide", geometry::MakeBox({0.10, 0.12, 0.14}));
  const GraspSet set = ComputeGraspCandidates(box, Parallel());
  EXPECT_TRUE(set.candidates.empty());
  EXPECT_EQ(set.reason, "no antipodal pair within the 0.085 m stroke");
}

TEST(Grasp, WedgeSteeperThanTheFrictionAngleIsRefused) {
  // Every two faces of an equilateral prism meet at 60°, so any closing line
  // is at least 30° off one contact normal: beyond atan(0.5) = 26.6°, within
  // atan(0.7) = 35°. The ends (0.2 m apart) are beyond the stroke.
  const stones::Stone wedge = StoneOf("wedge", Prism(0.06, 0.20));
  const GraspSet slippery = ComputeGraspCandidates(wedge, Parallel(0.5));
  EXPECT_TRUE(slippery.candidates.empty());
  EXPECT_EQ(slippery.reason, "no antipodal pair inside the friction cone (mu 0.5, 26.6°)");
  const GraspSet grippy = ComputeGraspCandidates(wedge, Parallel(0.7));
  ASSERT_FALSE(grippy.candidates.empty()) << grippy.reason;
  for (const GraspCandidate& c : grippy.candidates) {
    // The margin left: 35° less at least 30°.
    EXPECT_LE(c.quality.friction_margin, std::atan(0.7) - M_PI / 6 + 1e-6);
  }
}

TEST(Grasp, TooHeavyStoneIsRefusedByPayload) {
  stones::ImportOptions options;
  options.density = 20000;  // 0.05 x 0.12 x 0.08 m: 9.6 kg
  const stones::Stone heavy =
      stones::BuildStone("heavy", "heavy.obj", geometry::MakeBox({0.05, 0.12, 0.08}), options);
  const GraspSet set = ComputeGraspCandidates(heavy, ShippedCell().gripper);
  EXPECT_EQ(set.reason, "stone 9.6 kg is heavier than the payload 7.7 kg");
}

TEST(Grasp, ThreeFingersTouchWithBAndCSideBySide) {
  const Gripper g = ShippedCell().gripper;
  const stones::Stone box = StoneOf("box", geometry::MakeBox({0.06, 0.14, 0.05}));
  const GraspSet set = ComputeGraspCandidates(box, g);
  ASSERT_FALSE(set.candidates.empty()) << set.reason;
  for (const GraspCandidate& c : set.candidates) {
    ASSERT_EQ(c.contacts.size(), 3u);
    // B and C stand finger_spacing apart across the closing direction.
    const Eigen::Vector3d y = c.stone_to_tcp.linear().col(1);
    EXPECT_GT(std::abs((c.contacts[1] - c.contacts[2]).dot(y)),
              g.finger_spacing - g.finger_width - 1e-9);
    EXPECT_LE(c.width, g.stroke);
  }
}

// ---- the reach check ----

// A stone's mesh pose resting on the table at (x, y): mesh frame axis-aligned,
// its lowest point at z = 0.
Eigen::Isometry3d RestingAt(const stones::Stone& stone, double x, double y) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  const Eigen::AlignedBox3d bounds = stone.mesh.Bounds();
  pose.translation() = Eigen::Vector3d(x, y, -bounds.min().z());
  return pose;
}

TEST(GraspReach, BoxOnTheTrayReachesATowerTop) {
  const Cell cell = ShippedCell();
  const stones::Stone box = StoneOf("box", geometry::MakeBox({0.06, 0.14, 0.05}));
  const stones::Stone base = StoneOf("base", geometry::MakeBox({0.2, 0.2, 0.1}));
  const GraspSet set = ComputeGraspCandidates(box, cell.gripper);
  const Eigen::Vector2d tray = cell.tray_area.Centre();
  const Eigen::Isometry3d table_pose = RestingAt(box, tray.x(), tray.y());
  const Eigen::Isometry3d base_pose = RestingAt(base, 0, 0);
  Eigen::Isometry3d tower_pose = RestingAt(box, 0, 0);
  tower_pose.translation().z() += 0.1;
  const GraspAnswer answer =
      GraspableAndReachable(cell, box, set, table_pose, {}, tower_pose, {{&base, base_pose}});
  ASSERT_TRUE(answer.grasp.has_value()) << answer.reason;
  EXPECT_EQ(answer.reason, "");
  // The joints put the TCP on the grasp at both poses, from above.
  const Eigen::Isometry3d at_tray = table_pose * answer.grasp->stone_to_tcp;
  const Eigen::Isometry3d at_tower = tower_pose * answer.grasp->stone_to_tcp;
  EXPECT_LE(PoseDifference(TcpPose(cell.model, cell.mount, answer.reach.tray), at_tray).position,
            1e-9);
  EXPECT_LE(PoseDifference(TcpPose(cell.model, cell.mount, answer.reach.tower), at_tower).position,
            1e-9);
  EXPECT_LT(at_tray.linear().col(2).z(), -std::cos(35 * M_PI / 180) + 1e-9);
  // The fingertips stay above the stone's bottom (which is on the base).
  EXPECT_GT(at_tower.translation().z(), 0.1);
}

TEST(GraspReach, SunkenStoneMakesTheGripperHitTheTable) {
  Cell cell = ShippedCell();
  // The shipped workspace box ends at the table top and would refuse first.
  EXPECT_EQ(cell.workspace_min.z(), 0.0);
  cell.workspace_min.z() = -0.1;
  const stones::Stone box = StoneOf("box", geometry::MakeBox({0.06, 0.14, 0.03}));
  const GraspSet set = ComputeGraspCandidates(box, cell.gripper);
  const Eigen::Vector2d tray = cell.tray_area.Centre();
  Eigen::Isometry3d sunk = RestingAt(box, tray.x(), tray.y());
  sunk.translation().z() -= 0.025;  // 5 mm of it above the table top
  const GraspAnswer answer =
      GraspableAndReachable(cell, box, set, sunk, {}, RestingAt(box, 0, 0), {});
  EXPECT_FALSE(answer.grasp.has_value());
  EXPECT_EQ(answer.reason.rfind("gripper hits table at the tray pose (finger ", 0), 0u)
      << answer.reason;
  EXPECT_EQ(answer.checked, static_cast<int>(set.candidates.size()));
}

TEST(GraspReach, FarTowerIsUnreachable) {
  const Cell cell = ShippedCell();
  const stones::Stone box = StoneOf("box", geometry::MakeBox({0.06, 0.14, 0.05}));
  const GraspSet set = ComputeGraspCandidates(box, cell.gripper);
  const Eigen::Vector2d tray = cell.tray_area.Centre();
  const GraspAnswer answer = GraspableAndReachable(
      cell, box, set, RestingAt(box, tray.x(), tray.y()), {}, RestingAt(box, 3.0, 0.0), {});
  EXPECT_FALSE(answer.grasp.has_value());
  EXPECT_EQ(answer.reason.rfind("unreachable at the tower pose: unreachable", 0), 0u)
      << answer.reason;
}

TEST(GraspReach, NeighbourCloseAlongEveryClosingLineIsHit) {
  const Cell cell = ShippedCell();
  const stones::Stone box = StoneOf("box", geometry::MakeBox({0.06, 0.06, 0.05}));
  const stones::Stone wall = StoneOf("wall", geometry::MakeBox({0.3, 0.3, 0.1}));
  const GraspSet set = ComputeGraspCandidates(box, cell.gripper);
  ASSERT_FALSE(set.candidates.empty()) << set.reason;
  const Eigen::Vector2d tray = cell.tray_area.Centre();
  // Four walls 5 mm from the box's sides: no finger fits beside it.
  std::vector<PlacedStone> walls;
  for (const Eigen::Vector2d& d : {Eigen::Vector2d(1, 0), Eigen::Vector2d(-1, 0),
                                   Eigen::Vector2d(0, 1), Eigen::Vector2d(0, -1)}) {
    const Eigen::Vector2d at = tray + d * (0.03 + 0.005 + 0.15);
    walls.push_back({&wall, RestingAt(wall, at.x(), at.y())});
  }
  const GraspAnswer answer = GraspableAndReachable(
      cell, box, set, RestingAt(box, tray.x(), tray.y()), walls, RestingAt(box, 0, 0), {});
  EXPECT_FALSE(answer.grasp.has_value());
  EXPECT_EQ(answer.reason.rfind("gripper hits wall at the tray", 0), 0u) << answer.reason;
}

// ---- the cache ----

stones::StoneLibrary TwoBoxes() {
  std::vector<stones::Stone> stones;
  stones.push_back(StoneOf("a", geometry::MakeBox({0.05, 0.12, 0.08})));
  stones.push_back(StoneOf("b", geometry::MakeBox({0.06, 0.10, 0.04})));
  return stones::StoneLibrary::FromStones(std::move(stones));
}

GraspOptions Quick() {
  GraspOptions options;
  options.closing_directions = 40;
  options.approach_angles = 6;
  return options;
}

TEST(GraspCache, SecondCallLoadsWhatTheFirstComputed) {
  const fs::path cache = TempDir() / "cache" / "grasps.json";
  const stones::StoneLibrary library = TwoBoxes();
  const Gripper g = Parallel();
  const LibraryGrasps first = LoadOrComputeGrasps(library, g, Quick(), cache);
  EXPECT_EQ(first.computed, 2);
  EXPECT_EQ(first.loaded, 0);
  EXPECT_TRUE(first.written);
  EXPECT_TRUE(first.warnings.empty());
  ASSERT_TRUE(fs::is_regular_file(cache));
  const LibraryGrasps second = LoadOrComputeGrasps(library, g, Quick(), cache);
  EXPECT_EQ(second.computed, 0);
  EXPECT_EQ(second.loaded, 2);
  EXPECT_FALSE(second.written);
  for (const char* id : {"a", "b"}) {
    ASSERT_FALSE(first.Get(id).candidates.empty());
    EXPECT_EQ(second.Get(id).candidates, first.Get(id).candidates) << id;
    EXPECT_EQ(second.Get(id).reason, first.Get(id).reason);
  }
  // A changed gripper rebuilds, silently.
  Gripper wider = g;
  wider.stroke = 0.10;
  const LibraryGrasps third = LoadOrComputeGrasps(library, wider, Quick(), cache);
  EXPECT_EQ(third.computed, 2);
  EXPECT_TRUE(third.warnings.empty());
  // An edited stone rebuilds only that one.
  std::vector<stones::Stone> edited = library.stones();
  edited[1] = StoneOf("b", geometry::MakeBox({0.06, 0.10, 0.05}));
  const LibraryGrasps fourth = LoadOrComputeGrasps(
      stones::StoneLibrary::FromStones(std::move(edited)), wider, Quick(), cache);
  EXPECT_EQ(fourth.loaded, 1);
  EXPECT_EQ(fourth.computed, 1);
  EXPECT_THROW(fourth.Get("zz"), InputError);
}

TEST(GraspCache, CorruptOrForeignFileIsRebuiltWithAWarning) {
  const fs::path cache = TempDir() / "grasps.json";
  const stones::StoneLibrary library = TwoBoxes();
  std::ofstream(cache) << "{\"schema\": \"cairn.grasps/1\", \"stones\": {";
  const LibraryGrasps corrupt = LoadOrComputeGrasps(library, Parallel(), Quick(), cache);
  ASSERT_EQ(corrupt.warnings.size(), 1u);
  const std::string& warning = corrupt.warnings[0];
  const std::string prefix = "grasp cache '" + cache.string() + "': not valid JSON (";
  EXPECT_EQ(warning.rfind(prefix, 0), 0u) << warning;
  const std::string suffix = "); rebuilding it";
  EXPECT_EQ(warning.substr(warning.size() - suffix.size()), suffix);
  EXPECT_EQ(corrupt.computed, 2);
  EXPECT_TRUE(corrupt.written);
  // Rebuilt: it now loads.
  EXPECT_EQ(LoadOrComputeGrasps(library, Parallel(), Quick(), cache).loaded, 2);

  std::ofstream(cache) << "{\"schema\": \"cairn.stones/1\", \"stones\": []}";
  const LibraryGrasps foreign = LoadOrComputeGrasps(library, Parallel(), Quick(), cache);
  ASSERT_EQ(foreign.warnings.size(), 1u);
  EXPECT_EQ(foreign.warnings[0],
            "grasp cache '" + cache.string() + "' is not a cairn.grasps/1 file; rebuilding it");
  EXPECT_EQ(foreign.computed, 2);
}

// ---- acceptance: the 66 clean scanned stones ----

const fs::path kClean = fs::path(CAIRN_SHARED_DIR) / "stones" / "scanned" / "clean";

TEST(GraspScanned, AtLeast60Of66CleanStonesHaveAReachableCollisionFreeGrasp) {
  const Cell cell = ShippedCell();
  std::vector<stones::Stone> scanned;
  for (int i = 0; i < 66; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "stone_%03d.obj", i);
    stones::ImportOptions options;
    options.unit = "cm";
    scanned.push_back(stones::ImportStone(kClean / name, options));
    ASSERT_EQ(scanned.back().status, stones::StoneStatus::kOk) << name;
  }
  std::vector<const stones::Stone*> pointers;
  std::vector<Eigen::Isometry3d> rests;
  std::vector<GraspSet> sets;
  std::vector<double> candidate_seconds;
  for (const stones::Stone& stone : scanned) {
    pointers.push_back(&stone);
    rests.push_back(SettleOnTable(stone));
    sets.push_back(ComputeGraspCandidates(stone, cell.gripper));
    candidate_seconds.push_back(sets.back().seconds);
  }
  std::vector<const GraspSet*> grasps;
  for (const GraspSet& set : sets) grasps.push_back(&set);
  int graspable = 0;
  std::vector<double> seconds;
  std::map<std::string, int> reasons;
  for (int i = 0; i < 66; ++i) {
    const GraspTrial trial = RunGraspTrial(cell, pointers, rests, grasps, i);
    // Per stone: its candidates (computed once, cached) and the check.
    seconds.push_back(candidate_seconds[static_cast<size_t>(i)] + trial.seconds);
    EXPECT_GT(trial.tower_top, 0.1) << trial.id;  // three stones stand taller than 10 cm
    if (trial.answer.grasp) {
      ++graspable;
    } else {
      ++reasons[trial.answer.reason.substr(0, trial.answer.reason.find(" ("))];
      std::printf("%s: %s (%d candidates)\n", trial.id.c_str(), trial.answer.reason.c_str(),
                  trial.candidates);
    }
  }
  std::vector<double> sorted = seconds;
  std::sort(sorted.begin(), sorted.end());
  std::printf(
      "scanned stones with a reachable, collision-free grasp: %d of 66; per stone median "
      "%.3f s, max %.3f s\n",
      graspable, sorted[sorted.size() / 2], sorted.back());
  for (const auto& [reason, count] : reasons) std::printf("  %2d x %s\n", count, reason.c_str());
  EXPECT_GE(graspable, 60);
}

}  // namespace
}  // namespace cairn::robot
