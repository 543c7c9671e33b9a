// The wrist camera (eye-in-hand): a wanted view becomes the one the arm
// reaches, the camera where FK and the hand-eye transform put it; a view out
// of reach is refused with the reason, never faked.
#include "engine/robot/camera_view.h"

#include <gtest/gtest.h>

#include "engine/robot/grasp.h"
#include "tests/execution/test_cell.h"
#include "tests/robot/test_cell.h"

namespace cairn::robot {
namespace {

using cairn::testing::LookingDown;
using cairn::testing::ShippedCell;

TEST(CameraView, AViewOverTheSiteIsReachedExactlyAndTheCameraIsWhereFkPutsIt) {
  const Cell cell = ShippedCell();
  const Eigen::Isometry3d wanted = LookingDown({0.0, -0.2, 0.6});
  const CameraView view = ReachCameraView(cell, wanted, CellScene(cell, {}));
  ASSERT_TRUE(view.reached) << view.reason;
  EXPECT_EQ(view.roll, 0.0);
  EXPECT_EQ(view.back, 0.0);
  EXPECT_LT((view.camera.translation() - wanted.translation()).norm(), 1e-9);
  EXPECT_LT((view.camera.linear() - wanted.linear()).norm(), 1e-9);
  const Eigen::Isometry3d flange =
      TcpPose(cell.model, cell.mount, view.joints) * cell.mount.flange_to_tcp.inverse();
  EXPECT_LT(((flange * cell.flange_to_camera).translation() - view.camera.translation()).norm(),
            1e-12);
}

TEST(CameraView, AViewOutOfReachIsRefusedWithTheReason) {
  const Cell cell = ShippedCell();
  const CameraView view = ReachCameraView(cell, LookingDown({3.0, 0.0, 0.6}), CellScene(cell, {}));
  EXPECT_FALSE(view.reached);
  EXPECT_EQ(view.reason.rfind("no view within 15 cm and 180° of roll is reachable (the wanted one: "
                              "unreachable",
                              0),
            0u)
      << view.reason;
}

TEST(CameraView, AViewThatPutsTheGripperInAStoneTurnsAboutTheOpticalAxisOrBacksOff) {
  const Cell cell = ShippedCell();
  const execution::testing::Slabs slabs;
  // Looking down, the TCP is 0.14 m ahead of the camera and 0.09 m beside its
  // optical axis (the cell's hand-eye and tool transforms). From 0.16 m the
  // fingertips would be 3 cm inside the 5 cm slab lying under them.
  const Eigen::Isometry3d wanted = LookingDown({0.0, -0.2, 0.16});
  Eigen::Isometry3d slab_pose = Eigen::Isometry3d::Identity();
  slab_pose.translation() = Eigen::Vector3d(0.0, -0.11, 0.025) - slabs.large.mass.center_of_mass;
  const CameraView clear = ReachCameraView(cell, wanted, CellScene(cell, {}));
  ASSERT_TRUE(clear.reached) << clear.reason;
  EXPECT_EQ(clear.roll, 0.0);
  const CameraView turned =
      ReachCameraView(cell, wanted, CellScene(cell, {{&slabs.large, slab_pose}}));
  ASSERT_TRUE(turned.reached) << turned.reason;
  EXPECT_TRUE(turned.roll != 0.0 || turned.back != 0.0);
  // It still looks the same way, from the same axis.
  EXPECT_LT((turned.camera.linear().col(2) - wanted.linear().col(2)).norm(), 1e-9);
  EXPECT_LT(
      (turned.camera.translation() - wanted.translation()).cross(wanted.linear().col(2)).norm(),
      1e-9);
}

TEST(CameraView, TheDetectorHookGivesTheJointsOrTheRefusal) {
  const Cell cell = ShippedCell();
  const execution::testing::Slabs slabs;
  std::vector<Eigen::Isometry3d> priors;
  for (int i = 0; i < 3; ++i) {
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.translation() = Eigen::Vector3d(0.4 + 0.25 * i, -0.6, 0.0);
    priors.push_back(pose);
  }
  const auto hook = WristCamera(cell, slabs.all());
  const execution::SensorView reached = hook(LookingDown({0.4, -0.9, 0.7}), priors);
  EXPECT_EQ(reached.refused, "");
  EXPECT_EQ(reached.joints.size(), 6u);
  const execution::SensorView far = hook(LookingDown({3.0, 0.0, 0.6}), priors);
  EXPECT_TRUE(far.joints.empty());
  EXPECT_EQ(far.refused.rfind("the wrist camera's view: no view within", 0), 0u) << far.refused;
}

}  // namespace
}  // namespace cairn::robot
