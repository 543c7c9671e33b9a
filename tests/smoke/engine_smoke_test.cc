// The engine links Bullet (double precision) and really simulates.
#include <LinearMath/btScalar.h>
#include <gtest/gtest.h>

#include "engine/physics/world.h"

namespace cairn::physics {
namespace {

TEST(EngineSmoke, BulletIsDoublePrecision) {
  EXPECT_EQ(sizeof(btScalar), sizeof(double));
}

TEST(EngineSmoke, DroppedBoxFallsThenRestsOnTheGround) {
  World world;
  Eigen::Isometry3d start = Eigen::Isometry3d::Identity();
  start.translation() = Eigen::Vector3d(0.0, 0.0, 0.5);
  const Eigen::Vector3d half_extents(0.05, 0.04, 0.03);  // a 10 x 8 x 6 cm stone-sized box
  const BodyId box = world.AddBox(half_extents, 2.0, start);

  world.Step(24);  // 0.1 s
  const double z_after_fall = world.Pose(box).translation().z();
  EXPECT_LT(z_after_fall, 0.5 - 0.03) << "the box did not fall under gravity";
  EXPECT_LT(world.LinearVelocity(box).z(), -0.5);

  world.Step(2 * 240);  // 2 s more: it lands and comes to rest
  const Eigen::Isometry3d rest = world.Pose(box);
  EXPECT_NEAR(rest.translation().z(), half_extents.z(), 0.002)
      << "the box should lie on its largest face on the ground plane z = 0";
  EXPECT_LT(world.KineticEnergy(), 1e-6);
}

TEST(EngineSmoke, InvalidBoxIsRefused) {
  World world;
  EXPECT_THROW(world.AddBox({0.0, 0.1, 0.1}, 1.0, Eigen::Isometry3d::Identity()),
               std::invalid_argument);
  EXPECT_THROW(world.Pose(7), std::out_of_range);
}

}  // namespace
}  // namespace cairn::physics
