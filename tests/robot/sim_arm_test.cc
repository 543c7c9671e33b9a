// The sim robot with the cell's arm (issue 17): the twin's loop with the arm
// planning in the measured cell and checked against the true one; the arm's
// links and gripper are bodies of the reality, so a sensor that swapped two
// stones makes the arm come down on the wrong one and push it there, until
// its protective stop trips; the wrist camera is moved to its views; the
// arm's state survives the process.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "engine/execution/measurement.h"
#include "engine/execution/twin_loop.h"
#include "engine/robot/cell.h"
#include "engine/robot/sim_arm_driver.h"
#include "tests/execution/test_cell.h"
#include "tests/robot/test_cell.h"

namespace cairn::robot {
namespace {

namespace fs = std::filesystem;
using execution::DriverStatus;
using execution::testing::FastSettings;
using execution::testing::Slabs;

fs::path TempDir() {
  auto dir = fs::path(CAIRN_BINARY_DIR) / "tmp" / "robot_sim_arm" /
             ::testing::UnitTest::GetInstance()->current_test_info()->name();
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

using cairn::testing::LookingDown;
using cairn::testing::ShippedCell;

// The twin's fast settings with the stones in the cell's tray, planned for a
// gripper from above.
execution::TwinSettings ArmSettings(int count) {
  execution::TwinSettings settings = FastSettings(count);
  LayStonesInTray(ShippedCell(), settings.reality);
  settings.planner.max_tray_tilt = 0.35;
  return settings;
}

TEST(SimArm, TheTwinStacksWithTheArmWithinOneOfTheKinematicCarryAndNeverTouchesTheTrueCell) {
  const Slabs slabs;
  const execution::TwinSettings settings = ArmSettings(3);
  SimArmOptions arm;
  arm.cell = ShippedCell();
  execution::TruthMeasurement sensor(execution::PoseNoise{0.001, 0.005});
  const execution::RunRecord with_arm =
      execution::RunTwin(slabs.all(), settings, sensor, 0, 7, {}, nullptr, &arm);
  execution::TruthMeasurement same_sensor(execution::PoseNoise{0.001, 0.005});
  const execution::RunRecord kinematic =
      execution::RunTwin(slabs.all(), settings, same_sensor, 0, 7, {}, nullptr, nullptr);

  EXPECT_GE(with_arm.stacked, 2) << with_arm.outcome;
  EXPECT_LE(std::abs(with_arm.stacked - kinematic.stacked), 1)
      << with_arm.outcome << " / " << kinematic.outcome;
  ASSERT_FALSE(with_arm.steps.empty());
  for (const execution::StepRecord& step : with_arm.steps) {
    if (!step.success) continue;
    // Every motion was checked against the truth and kept clear of it.
    EXPECT_TRUE(std::isfinite(step.arm_clearance)) << step.step;
    EXPECT_GT(step.arm_clearance, 0.0) << step.step;
    // The arm's motions are timed: two gripper actions alone take 2.4 s.
    EXPECT_GT(step.robot_time, 2.4) << step.step;
  }
  for (const execution::StepRecord& step : kinematic.steps) {
    EXPECT_FALSE(std::isfinite(step.arm_clearance));
  }
  const execution::TwinSummary summary = execution::Summarize({with_arm}, settings.count);
  EXPECT_EQ(summary.arm_contacts, 0);
  EXPECT_GE(summary.arm_placements, with_arm.stacked);
}

// The sim cell with the slabs in the tray, and the arm on it.
struct ArmCell {
  explicit ArmCell(const Slabs& slabs, fs::path folder = {}, double stop_force = 150.0)
      : settings(ArmSettings(2)),
        stones{&slabs.large, &slabs.small},
        cell(stones, settings.planner, settings.reality, settings.placement,
             folder.empty() ? fs::path() : folder / "cell.json", ArmParts(ShippedCell())) {
    SimArmOptions options;
    options.cell = ShippedCell();
    options.protective_stop_force = stop_force;
    if (!folder.empty()) options.state_file = folder / "arm.json";
    arm = std::make_unique<SimArmDriver>(options, cell, stones);
  }
  std::vector<Eigen::Isometry3d> Truth() const {
    return {cell.reality().TrueMeshPose(0), cell.reality().TrueMeshPose(1)};
  }
  // The small slab's target: at the stacking site, lying as it lies in the tray.
  Eigen::Isometry3d SiteTarget() const {
    Eigen::Isometry3d target = cell.reality().TrueMeshPose(1);
    target.translation().x() -= cell.reality().TableSlot(1).x();
    target.translation().y() -= cell.reality().TableSlot(1).y();
    return target;
  }
  execution::TwinSettings settings;
  std::vector<const stones::Stone*> stones;
  execution::SimDriver cell;
  std::unique_ptr<SimArmDriver> arm;
};

// Each slab believed to lie in the other's slot: in the measured cell the
// pick of the small one is clear; in the true one the large slab lies where
// the fingers come down.
std::vector<Eigen::Isometry3d> Swapped(const std::vector<Eigen::Isometry3d>& truth) {
  std::vector<Eigen::Isometry3d> measured = truth;
  measured[0].translation().head<2>() = truth[1].translation().head<2>();
  measured[1].translation().head<2>() = truth[0].translation().head<2>();
  return measured;
}

double Moved(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.translation() - b.translation()).norm();
}

TEST(SimArm, ASensorThatSwappedTwoStonesSendsTheArmOntoTheWrongOneWhichItPushesInTheReality) {
  const Slabs slabs;
  ArmCell c(slabs);
  ASSERT_TRUE(c.arm->Connect().ok());
  const std::vector<Eigen::Isometry3d> truth = c.Truth();
  const std::vector<Eigen::Isometry3d> measured = Swapped(truth);
  c.arm->BeginPlacement(0, 1);
  ASSERT_TRUE(c.arm->PrepareScene(1, c.SiteTarget(), measured, {false, false}).ok());
  const execution::DriverResult picked = c.arm->Pick(1, measured[1]);
  // The contact is caught: counted, and the least clearance is a contact.
  EXPECT_GE(c.arm->truth_hits(), 1);
  EXPECT_LE(c.arm->current_placement().nearest.distance, 0.0);
  // The large slab was pushed by the arm's bodies, as a real one would be.
  EXPECT_GT(Moved(c.cell.reality().TrueMeshPose(0), truth[0]), 0.001) << picked.reason;
  // The arm's parts stand where its joints put them.
  const std::vector<Eigen::Isometry3d> parts = c.arm->PartPoses(c.arm->joints(), c.arm->opening());
  ASSERT_EQ(static_cast<int>(parts.size()), c.cell.reality().robot_part_count());
  for (int p = 0; p < c.cell.reality().robot_part_count(); ++p) {
    EXPECT_TRUE(c.cell.reality().RobotPartPose(p).isApprox(parts[static_cast<size_t>(p)], 1e-9))
        << p;
  }
}

TEST(SimArm, AHitThatPassesTheStopForceProtectiveStopsTheArmWhereItIs) {
  const Slabs slabs;
  ArmCell c(slabs, {}, 1.0);  // any contact trips the stop
  ASSERT_TRUE(c.arm->Connect().ok());
  const std::vector<Eigen::Isometry3d> truth = c.Truth();
  const std::vector<Eigen::Isometry3d> measured = Swapped(truth);
  c.arm->BeginPlacement(0, 1);
  ASSERT_TRUE(c.arm->PrepareScene(1, c.SiteTarget(), measured, {false, false}).ok());
  const execution::DriverResult picked = c.arm->Pick(1, measured[1]);
  EXPECT_EQ(picked.status, DriverStatus::kFault);
  EXPECT_NE(picked.reason.find("hit the real cell"), std::string::npos) << picked.reason;
  EXPECT_NE(picked.reason.find("protective-stopped at"), std::string::npos) << picked.reason;
  EXPECT_NE(picked.reason.find("against large"), std::string::npos) << picked.reason;
  EXPECT_EQ(c.arm->truth_hits(), 1);
  // Nothing in the gripper; the arm stopped short of where the pick went
  // (the last motion's end), and the small slab was never touched (it only
  // rests through the physics steps of the sweep).
  EXPECT_EQ(c.arm->ReadState().held_stone, -1);
  const ArmMotion& pick = c.arm->last_motion();
  ASSERT_FALSE(pick.segments.empty());
  EXPECT_NE(c.arm->joints(), pick.Targets().back());
  EXPECT_LT(Moved(c.cell.reality().TrueMeshPose(1), truth[1]), 0.0005);
  // Stopped at the first push: the large slab moved less than a centimetre.
  EXPECT_LT(Moved(c.cell.reality().TrueMeshPose(0), truth[0]), 0.01);
}

TEST(SimArm, TheWristCameraIsMovedToEachViewAndTheNextMotionStartsThere) {
  const Slabs slabs;
  ArmCell c(slabs);
  ASSERT_TRUE(c.arm->Connect().ok());
  const std::vector<Eigen::Isometry3d> truth = c.Truth();
  const Eigen::Isometry3d over_site = LookingDown({0.0, -0.2, 0.6});
  const execution::SensorView view = c.arm->LookFrom(over_site, truth);
  ASSERT_TRUE(view.refused.empty()) << view.refused;
  ASSERT_EQ(view.joints.size(), 6u);
  EXPECT_EQ(std::vector<double>(c.arm->joints().begin(), c.arm->joints().end()), view.joints);
  EXPECT_GT(c.arm->current_placement().robot_time, 0.0);  // the move took time
  const Joints at_view = c.arm->joints();
  // The pick that follows starts from the view.
  c.arm->BeginPlacement(0, 1);
  ASSERT_TRUE(c.arm->PrepareScene(1, c.SiteTarget(), truth, {false, false}).ok());
  ASSERT_TRUE(c.arm->Pick(1, truth[1]).ok());
  ASSERT_FALSE(c.arm->last_motion().segments.empty());
  EXPECT_EQ(c.arm->last_motion().segments.front().joints.front(), at_view);
  // With a stone in the gripper the camera is not moved.
  const execution::SensorView holding = c.arm->LookFrom(over_site, truth);
  EXPECT_EQ(holding.refused, "the wrist camera's view: the arm holds a stone");
  // A view behind the robot's base is out of reach, and said so.
  const Eigen::Isometry3d behind = LookingDown({3.0, 0.0, 0.6});
  ArmCell fresh(slabs);
  ASSERT_TRUE(fresh.arm->Connect().ok());
  const execution::SensorView refused = fresh.arm->LookFrom(behind, truth);
  EXPECT_EQ(refused.refused.rfind("the wrist camera's view: no view within", 0), 0u)
      << refused.refused;
  EXPECT_EQ(fresh.arm->joints(), SimArmDriver::HomeJoints());
}

TEST(SimArm, ARealityWithoutTheArmsPartsIsRefusedAtConnect) {
  const Slabs slabs;
  const execution::TwinSettings settings = ArmSettings(2);
  const std::vector<const stones::Stone*> stones{&slabs.large, &slabs.small};
  const std::vector<execution::RobotPart> one = {ArmParts(ShippedCell()).front()};
  execution::SimDriver cell(stones, settings.planner, settings.reality, settings.placement, {},
                            one);
  SimArmOptions options;
  options.cell = ShippedCell();
  SimArmDriver arm(options, cell, stones);
  const execution::DriverResult refused = arm.Connect();
  EXPECT_EQ(refused.status, DriverStatus::kRefused);
  EXPECT_EQ(refused.reason, "the sim cell has 1 robot parts, the arm " +
                                std::to_string(ArmParts(ShippedCell()).size()));
}

TEST(SimArm, MeasuredRightThePickIsClearOfTheTruthAndTakesTheStone) {
  const Slabs slabs;
  const std::vector<Eigen::Isometry3d> truth = ArmCell(slabs).Truth();
  ArmCell again(slabs);
  ASSERT_TRUE(again.arm->Connect().ok());
  again.arm->BeginPlacement(0, 1);
  ASSERT_TRUE(again.arm->PrepareScene(1, again.SiteTarget(), truth, {false, false}).ok());
  const execution::DriverResult clear = again.arm->Pick(1, truth[1]);
  ASSERT_TRUE(clear.ok()) << clear.reason;
  EXPECT_EQ(again.arm->ReadState().held_stone, 1);
  EXPECT_TRUE(clear.grasp.has_value());
  EXPECT_GT(again.arm->current_placement().nearest.distance, 0.0);
}

TEST(SimArm, TheArmAndItsGraspSurviveTheProcessAndABadStateFileIsRefusedByName) {
  const Slabs slabs;
  const fs::path folder = TempDir();
  Joints after_pick{};
  {
    ArmCell c(slabs, folder);
    ASSERT_TRUE(c.arm->Connect().ok());
    c.arm->BeginPlacement(0, 1);
    ASSERT_TRUE(c.arm->PrepareScene(1, c.SiteTarget(), c.Truth(), {false, false}).ok());
    ASSERT_TRUE(c.arm->Pick(1, c.Truth()[1]).ok());
    after_pick = c.arm->joints();
  }
  {
    ArmCell resumed(slabs, folder);  // a new process on the same files
    ASSERT_TRUE(resumed.cell.restored());
    ASSERT_TRUE(resumed.arm->Connect().ok());
    EXPECT_EQ(resumed.arm->joints(), after_pick);
    EXPECT_EQ(resumed.arm->ReadState().held_stone, 1);
    // The held stone is planned from the grasp it was picked with, and carried.
    resumed.arm->BeginPlacement(0, 1);
    const execution::DriverResult prepared =
        resumed.arm->PrepareScene(1, resumed.SiteTarget(), resumed.Truth(), {false, false});
    ASSERT_TRUE(prepared.ok()) << prepared.reason;
    const execution::DriverResult carried = resumed.arm->Carry(resumed.SiteTarget());
    EXPECT_TRUE(carried.ok()) << carried.reason;
  }
  std::ofstream(folder / "arm.json") << "{\"schema\": \"cairn.sim-arm/1\", \"stones\": [\"x\"]}";
  ArmCell bad(slabs, folder);
  const execution::DriverResult refused = bad.arm->Connect();
  EXPECT_EQ(refused.status, DriverStatus::kRefused);
  EXPECT_EQ(refused.reason, (folder / "arm.json").string() +
                                ": the sim arm worked with other stones than this execution");
}

}  // namespace
}  // namespace cairn::robot
