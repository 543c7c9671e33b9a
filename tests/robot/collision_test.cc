#include "engine/robot/collision.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace cairn::robot {
namespace {

// GJK stops within 1e-6 m (collision.cc); the closed-form pairs are exact.
constexpr double kDistanceTolerance = 2e-6;

Eigen::Isometry3d At(double x, double y, double z) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(x, y, z);
  return pose;
}

PlacedSolid UnitBox(const std::string& name, const Eigen::Isometry3d& pose) {
  return {name, Solid::Box(Eigen::Vector3d(1, 1, 1)), pose};
}

std::vector<Eigen::Vector3d> CubePoints(double side) {
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 8; ++i) {
    points.emplace_back((i & 1 ? 0.5 : -0.5) * side, (i & 2 ? 0.5 : -0.5) * side,
                        (i & 4 ? 0.5 : -0.5) * side);
  }
  points.emplace_back(0, 0, 0);  // an interior point: the hull drops it
  return points;
}

TEST(CollisionScene, BoxBoxDistanceAndNames) {
  CollisionScene scene;
  EXPECT_EQ(scene.Add(UnitBox("table", At(0, 0, 0))), 0);
  const std::vector<PlacedSolid> moving = {UnitBox("gripper", At(1.5, 0, 0))};
  const CollisionHit nearest = scene.Nearest(moving);
  EXPECT_EQ(nearest.moving, "gripper");
  EXPECT_EQ(nearest.obstacle, "table");
  EXPECT_NEAR(nearest.distance, 0.5, kDistanceTolerance);
  EXPECT_FALSE(scene.FirstHit(moving, 0.49).has_value());
  const auto hit = scene.FirstHit(moving, 0.51);
  ASSERT_TRUE(hit.has_value());
  EXPECT_EQ(hit->moving, "gripper");
  EXPECT_EQ(hit->obstacle, "table");
  EXPECT_NEAR(hit->distance, 0.5, kDistanceTolerance);
}

TEST(CollisionScene, RotatedBoxCornerDistance) {
  CollisionScene scene;
  scene.Add(UnitBox("wall", At(1.5, 0, 0)));  // its face at x = 1
  Eigen::Isometry3d turned = Eigen::Isometry3d::Identity();
  turned.rotate(Eigen::AngleAxisd(M_PI / 4, Eigen::Vector3d::UnitZ()));
  // The turned unit box reaches x = sqrt(2) / 2 with its vertical edge.
  const CollisionHit nearest = scene.Nearest({UnitBox("stone", turned)});
  EXPECT_NEAR(nearest.distance, 1.0 - std::sqrt(0.5), kDistanceTolerance);
}

TEST(CollisionScene, PenetrationIsNegativeAndAHit) {
  CollisionScene scene;
  scene.Add(UnitBox("table", At(0, 0, 0)));
  // Overlap 0.1 m along x: the signed distance is the penetration depth.
  const std::vector<PlacedSolid> moving = {UnitBox("forearm", At(0.9, 0, 0))};
  const auto hit = scene.FirstHit(moving);
  ASSERT_TRUE(hit.has_value());
  EXPECT_EQ(hit->moving, "forearm");
  EXPECT_EQ(hit->obstacle, "table");
  EXPECT_NEAR(hit->distance, -0.1, 1e-4);
  EXPECT_NEAR(scene.Nearest(moving).distance, -0.1, 1e-4);
}

TEST(CollisionScene, CapsuleAgainstBoxAndCapsule) {
  CollisionScene scene;
  scene.Add(UnitBox("table", At(0, 0, 0)));  // top face z = 0.5
  // A vertical capsule r = 0.1, axis length 0.4, centre 1 m above the box
  // centre: its lowest point is 1 - 0.2 - 0.1 = 0.7, 0.2 above the top.
  const std::vector<PlacedSolid> vertical = {{"upper_arm", Solid::Capsule(0.1, 0.4), At(0, 0, 1)}};
  EXPECT_NEAR(scene.Nearest(vertical).distance, 0.2, kDistanceTolerance);
  EXPECT_FALSE(scene.FirstHit(vertical, 0.19).has_value());
  EXPECT_TRUE(scene.FirstHit(vertical, 0.21).has_value());

  // Two parallel capsules 0.5 apart, radii 0.1 and 0.05: 0.35 between skins.
  CollisionScene pillars;
  pillars.Add({"pillar", Solid::Capsule(0.05, 1.0), At(0.5, 0, 0)});
  const std::vector<PlacedSolid> link = {{"wrist_1", Solid::Capsule(0.1, 0.3), At(0, 0, 0)}};
  const CollisionHit nearest = pillars.Nearest(link);
  EXPECT_EQ(nearest.moving, "wrist_1");
  EXPECT_EQ(nearest.obstacle, "pillar");
  EXPECT_NEAR(nearest.distance, 0.35, kDistanceTolerance);
}

TEST(CollisionScene, ConvexHullOfPoints) {
  CollisionScene scene;
  scene.Add({"stone-07", Solid::Convex(CubePoints(0.2)), At(0, 0, 0)});
  // A unit box whose face is at x = 0.3: 0.2 from the cube's face at x = 0.1.
  const std::vector<PlacedSolid> gripper = {UnitBox("gripper", At(0.8, 0, 0))};
  const CollisionHit nearest = scene.Nearest(gripper);
  EXPECT_EQ(nearest.obstacle, "stone-07");
  EXPECT_NEAR(nearest.distance, 0.2, kDistanceTolerance);
  // Pushed 5 cm into the cube: a hit, about -0.05.
  const auto hit = scene.FirstHit({UnitBox("gripper", At(0.55, 0, 0))});
  ASSERT_TRUE(hit.has_value());
  EXPECT_EQ(hit->obstacle, "stone-07");
  EXPECT_NEAR(hit->distance, -0.05, 1e-4);
}

TEST(CollisionScene, FirstHitNamesTheFirstObstacleInOrderAndSkipsDisabled) {
  CollisionScene scene;
  const int a = scene.Add(UnitBox("stone-01", At(0, 0, 0)));
  scene.Add(UnitBox("stone-02", At(0.2, 0, 0)));
  const std::vector<PlacedSolid> moving = {UnitBox("gripper", At(0.1, 0, 0))};
  EXPECT_EQ(scene.FirstHit(moving)->obstacle, "stone-01");
  scene.SetEnabled(a, false);
  EXPECT_FALSE(scene.enabled(a));
  EXPECT_EQ(scene.FirstHit(moving)->obstacle, "stone-02");
  scene.SetPose(1, At(5, 0, 0));
  EXPECT_FALSE(scene.FirstHit(moving).has_value());
  EXPECT_NEAR(scene.Nearest(moving).distance, 3.9, kDistanceTolerance);
  EXPECT_EQ(scene.size(), 2);
  EXPECT_EQ(scene.name(1), "stone-02");
}

TEST(CollisionScene, NothingEnabledIsInfinitelyFar) {
  CollisionScene scene;
  const CollisionHit nearest = scene.Nearest({UnitBox("gripper", At(0, 0, 0))});
  EXPECT_EQ(nearest.distance, std::numeric_limits<double>::infinity());
  EXPECT_TRUE(nearest.obstacle.empty());
}

TEST(CollisionScene, BadInputsThrow) {
  CollisionScene scene;
  EXPECT_THROW(scene.Add({"flat", Solid::Box(Eigen::Vector3d(1, 0, 1)), At(0, 0, 0)}),
               std::invalid_argument);
  EXPECT_THROW(scene.Add({"thin", Solid::Capsule(0, 1), At(0, 0, 0)}), std::invalid_argument);
  const std::vector<Eigen::Vector3d> coplanar = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}};
  EXPECT_THROW(scene.Add({"sheet", Solid::Convex(coplanar), At(0, 0, 0)}), std::invalid_argument);
  Eigen::Isometry3d bad = At(0, 0, 0);
  bad.translation().x() = std::nan("");
  EXPECT_THROW(scene.Add(UnitBox("nan", bad)), std::invalid_argument);
  scene.Add(UnitBox("table", At(0, 0, 0)));
  EXPECT_THROW(scene.FirstHit({UnitBox("g", At(3, 0, 0))}, -0.1), std::invalid_argument);
  EXPECT_THROW(scene.SetPose(0, bad), std::invalid_argument);
  EXPECT_THROW(scene.SetPose(7, At(0, 0, 0)), std::out_of_range);
  EXPECT_EQ(scene.size(), 1);  // the failed Adds added nothing
}

TEST(PreparedSolids, AgreesWithUnpreparedQueriesAndChecksPairs) {
  CollisionScene scene;
  scene.Add(UnitBox("table", At(0, 0, -0.5)));  // top at z = 0
  std::vector<PlacedSolid> solids = {
      {"forearm", Solid::Capsule(0.05, 0.5), At(0, 0, 0.3)},
      {"stone", Solid::Convex(CubePoints(0.1)), At(1, 0, 0.2)},
  };
  PreparedSolids prepared(solids);
  EXPECT_EQ(prepared.size(), 2);
  EXPECT_EQ(prepared.name(1), "stone");
  for (double z : {0.3, 0.1, 0.0}) {
    solids[0].pose = At(0, 0, z);
    prepared.SetPose(0, solids[0].pose);
    const CollisionHit a = scene.Nearest(solids);
    const CollisionHit b = scene.Nearest(prepared);
    EXPECT_EQ(a.moving, b.moving);
    EXPECT_NEAR(a.distance, b.distance, 1e-12);
    EXPECT_EQ(scene.FirstHit(solids, 0.02).has_value(), scene.FirstHit(prepared, 0.02).has_value());
  }
  // At z = 0 the capsule's lowest point is 0.3 below the table top.
  EXPECT_EQ(scene.FirstHit(prepared)->moving, "forearm");
  EXPECT_NEAR(scene.Nearest(prepared).distance, -0.3, 1e-4);

  // Pairs among the set: the capsule (x = 0, radius 0.05) and the cube
  // (faces at x = 1 -+ 0.05): 0.9 between them.
  const std::vector<std::pair<int, int>> pairs = {{0, 1}};
  EXPECT_NEAR(prepared.NearestBetween(pairs).distance, 0.9, kDistanceTolerance);
  EXPECT_FALSE(prepared.FirstHitBetween(pairs, 0.89).has_value());
  const auto self = prepared.FirstHitBetween(pairs, 0.91);
  ASSERT_TRUE(self.has_value());
  EXPECT_EQ(self->moving, "forearm");
  EXPECT_EQ(self->obstacle, "stone");
  EXPECT_EQ(prepared.NearestBetween({}).distance, std::numeric_limits<double>::infinity());
}

// An arm-sized query (8 capsules against a table and 20 stones) swept over
// the tray and above it: some poses hit, others do not. Its speed (the
// planner needs thousands of checks a plan) is a benchmark's to measure
// (`cairn bench grasps`), not a test's: under ASan this sweep runs 10 times
// slower and is still correct.
TEST(PreparedSolids, AnArmSweptOverTheTrayHitsInSomePosesOnly) {
  CollisionScene scene;
  scene.Add(UnitBox("table", At(0, 0, -0.5)));
  for (int i = 0; i < 20; ++i) {
    scene.Add({"stone-" + std::to_string(i), Solid::Convex(CubePoints(0.1)),
               At(0.3 + 0.12 * (i % 4), -0.3 + 0.12 * (i / 4), 0.05)});
  }
  std::vector<PlacedSolid> links;
  for (int i = 0; i < 8; ++i) {
    links.push_back({"link-" + std::to_string(i), Solid::Capsule(0.05, 0.3), At(0, 0, 0)});
  }
  PreparedSolids arm(links);
  const int kChecks = 5000;
  int hits = 0;
  const auto start = std::chrono::steady_clock::now();
  for (int c = 0; c < kChecks; ++c) {
    for (int i = 0; i < 8; ++i) {
      // A deterministic sweep over the tray and above it.
      const double s = 0.001 * c + 0.1 * i;
      arm.SetPose(i,
                  At(0.3 + 0.5 * std::sin(s), 0.4 * std::cos(1.3 * s), 0.25 + 0.2 * std::sin(s)));
    }
    hits += scene.FirstHit(arm, 0.01).has_value();
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::cout << "validity checks per second: " << kChecks / seconds << " (" << hits << " hits)\n";
  EXPECT_GT(hits, 0);
  EXPECT_LT(hits, kChecks);
}

}  // namespace
}  // namespace cairn::robot
