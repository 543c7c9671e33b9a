// PlacementMotion's transits: when the sampler finds no joint path, the arm
// rises straight up first and comes straight down onto the goal; the TCP
// path of a motion follows its segments.
#include "engine/robot/placement_motion.h"

#include <gtest/gtest.h>

#include "tests/execution/test_cell.h"
#include "tests/robot/test_cell.h"

namespace cairn::robot {
namespace {

using cairn::testing::ShippedCell;

// The joints that put the TCP at `position`, tool pointing down.
Joints ToolDownAt(const Cell& cell, const Eigen::Vector3d& position) {
  Eigen::Isometry3d tcp = Eigen::Isometry3d::Identity();
  tcp.linear() = Eigen::Vector3d(1, -1, -1).asDiagonal();
  tcp.translation() = position;
  const IkResult ik = JointsForTcp(cell.model, cell.mount, tcp, ReachOptions{}.home);
  EXPECT_FALSE(ik.solutions.empty()) << ik.reason;
  return ik.solutions.empty() ? Joints{} : ik.solutions.front();
}

struct SlabInTheWay {
  const Cell cell = ShippedCell();
  const execution::testing::Slabs slabs{};
  // The large slab (16 x 12 x 5 cm) lying in the tray between the two ends.
  Eigen::Isometry3d slab_pose = [] {
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.translation() = Eigen::Vector3d(0.6, -0.6, 0.025);
    return pose;
  }();
  // Fingertips 4 cm above the table, 5 cm from the slab's ends along x.
  Joints start = ToolDownAt(cell, {0.6 - 0.08 - 0.05 - 0.075, -0.6, 0.04});
  Joints goal = ToolDownAt(cell, {0.6 + 0.08 + 0.05 + 0.075, -0.6, 0.04});

  PlacementMotion Motion(long long max_state_checks) const {
    PlacementMotionOptions options;
    options.motion.max_state_checks = max_state_checks;
    PlacementMotion motion(cell, {&slabs.large, &slabs.small}, options);
    // Prepare records the measured cell (the large slab where it lies; the
    // small one, prepared, is out of the scene), whatever it answers.
    Eigen::Isometry3d elsewhere = Eigen::Isometry3d::Identity();
    elsewhere.translation() = Eigen::Vector3d(0.9, -1.0, 0.02);
    motion.Prepare(1, elsewhere, {slab_pose, elsewhere}, {false, false});
    return motion;
  }
};

TEST(PlacementMotionTransit, WhenTheSamplerGivesUpTheArmRisesAndComesDownStraight) {
  const SlabInTheWay cell;
  // One state check: RRT-Connect can only try the straight joint path, which
  // sweeps the open gripper through the slab.
  const ArmMotion home = cell.Motion(1).Home(cell.start, cell.goal, false);
  ASSERT_TRUE(home.ok()) << home.reason;
  ASSERT_EQ(home.segments.size(), 3u);
  EXPECT_EQ(home.segments[0].kind, MotionSegment::Kind::kLine);
  EXPECT_EQ(home.segments[1].kind, MotionSegment::Kind::kJointPath);
  EXPECT_EQ(home.segments[2].kind, MotionSegment::Kind::kLine);
  // Up 10 cm (transfer_lift), across, and down onto the goal.
  const Eigen::Vector3d risen =
      TcpPose(cell.cell.model, cell.cell.mount, home.segments[0].joints.back()).translation();
  EXPECT_NEAR(risen.z(), 0.14, 1e-6);
  const Eigen::Isometry3d end = TcpPose(cell.cell.model, cell.cell.mount, home.Targets().back());
  EXPECT_LT((end.translation() - TcpPose(cell.cell.model, cell.cell.mount, cell.goal).translation())
                .norm(),
            1e-6);

  // The TCP's path: from the start, up, across and down to the goal.
  const std::vector<Eigen::Vector3d> path = home.TcpPath(cell.cell.model, cell.cell.mount);
  ASSERT_GE(path.size(), 4u);
  EXPECT_LT(
      (path.front() - TcpPose(cell.cell.model, cell.cell.mount, cell.start).translation()).norm(),
      1e-9);
  EXPECT_LT((path.back() - end.translation()).norm(), 1e-9);
  double highest = 0.0;
  for (const Eigen::Vector3d& p : path) highest = std::max(highest, p.z());
  EXPECT_GT(highest, 0.13);
}

TEST(PlacementMotionTransit, WithTheFullBudgetTheSamplerFindsItsOwnWayRound) {
  const SlabInTheWay cell;
  const ArmMotion home = cell.Motion(PlacementMotionOptions{}.motion.max_state_checks)
                             .Home(cell.start, cell.goal, false);
  ASSERT_TRUE(home.ok()) << home.reason;
  ASSERT_EQ(home.segments.size(), 1u);
  EXPECT_EQ(home.segments[0].kind, MotionSegment::Kind::kJointPath);
}

}  // namespace
}  // namespace cairn::robot
