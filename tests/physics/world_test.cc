// physics::World: stone bodies, mobility, forces, contacts, energy, save/restore.
#include "engine/physics/world.h"

#include <gtest/gtest.h>

#include "tests/planning/test_stones.h"

namespace cairn::physics {
namespace {

Eigen::Isometry3d At(double x, double y, double z) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(x, y, z);
  return pose;
}

TEST(World, StoneBodyFrameIsAtTheCentreOfMassAndKeepsTheMeshOffset) {
  // A box whose mesh frame is off its centre and turned: the body frame must
  // sit at the centre of mass, and the mesh pose must round-trip.
  geometry::TriangleMesh mesh = geometry::MakeBox({0.12, 0.08, 0.05});
  Eigen::Isometry3d offset = At(0.03, -0.02, 0.01);
  offset.linear() =
      Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  mesh.Transform(offset);
  const stones::Stone stone = testing::MakeAnalyticStone("offset_box", mesh);
  World world;
  const Eigen::Isometry3d mesh_pose = At(0.5, 0.0, 0.3);
  const BodyId id = world.AddStone(stone, mesh_pose, Material{});
  EXPECT_TRUE(world.CenterOfMass(id).isApprox(mesh_pose * stone.mass.center_of_mass, 1e-12));
  EXPECT_TRUE(world.MeshPose(id).isApprox(mesh_pose, 1e-12));
  EXPECT_NEAR(world.Mass(id), 0.12 * 0.08 * 0.05 * 2600.0, 1e-9);
  Eigen::Isometry3d moved = At(-0.1, 0.2, 0.4);
  moved.linear() = Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  world.SetMeshPose(id, moved);
  EXPECT_TRUE(world.MeshPose(id).isApprox(moved, 1e-12));
}

TEST(World, BoxStoneRestsOnTheGroundWithFourUpwardContacts) {
  const stones::Stone stone = testing::MakeBoxStone("box", {0.1, 0.1, 0.04});
  World world;
  const BodyId id = world.AddStone(stone, At(0, 0, 0.03), Material{});
  world.Step(240);
  EXPECT_NEAR(world.CenterOfMass(id).z(), 0.02, 0.0015);
  EXPECT_LT(world.KineticEnergy(), 1e-6);
  const std::vector<Contact> contacts = world.ContactsOf(id);
  ASSERT_GE(contacts.size(), 4u);
  double impulse = 0.0;
  for (const Contact& c : contacts) {
    EXPECT_EQ(c.body_a, id);
    EXPECT_EQ(c.body_b, kGround);
    EXPECT_GT(c.normal_on_b.z(), 0.999);
    EXPECT_NEAR(c.position.z(), 0.0, 0.0015);
    impulse += c.impulse;
  }
  // The ground carries the weight: Σ impulse = m g dt.
  EXPECT_NEAR(impulse, world.Mass(id) * 9.81 * world.options().time_step,
              0.05 * world.Mass(id) * 9.81 * world.options().time_step);
}

TEST(World, ImmobileBodyStaysAndMobileAgainFalls) {
  World world;
  const BodyId id = world.AddBox({0.05, 0.05, 0.02}, 1.0, At(0, 0, 0.5));
  world.SetMobile(id, false);
  world.Step(60);
  EXPECT_EQ(world.CenterOfMass(id).z(), 0.5);
  EXPECT_EQ(world.KineticEnergy(), 0.0);
  world.SetMobile(id, true);
  world.Step(60);
  EXPECT_LT(world.CenterOfMass(id).z(), 0.5 - 0.1);
}

TEST(World, AppliedForceAcceleratesAsNewtonSays) {
  WorldOptions options;
  options.gravity = Eigen::Vector3d::Zero();
  World world(options);
  const BodyId id = world.AddBox({0.05, 0.05, 0.05}, 2.0, At(0, 0, 1.0));
  world.SetAppliedForce(id, Eigen::Vector3d(4.0, 0.0, 0.0));  // 2 m/s² on 2 kg
  world.Step(240);                                            // 1 s
  EXPECT_NEAR(world.LinearVelocity(id).x(), 2.0, 1e-9);
  EXPECT_NEAR(world.KineticEnergy(), 0.5 * 2.0 * 4.0, 1e-9);
  world.ClearAppliedForces();
  world.Step(24);
  EXPECT_NEAR(world.LinearVelocity(id).x(), 2.0, 1e-9);
}

TEST(World, KineticEnergyCountsRotation) {
  WorldOptions options;
  options.gravity = Eigen::Vector3d::Zero();
  World world(options);
  const stones::Stone stone = testing::MakeBoxStone("box", {0.2, 0.1, 0.05});
  const BodyId id = world.AddStone(stone, At(0, 0, 1), Material{});
  world.SetVelocity(id, Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 0, 2));
  const double m = world.Mass(id);
  const double izz = m * (0.2 * 0.2 + 0.1 * 0.1) / 12.0;
  EXPECT_NEAR(world.KineticEnergy(id), 0.5 * m + 0.5 * izz * 4.0, 1e-9);
}

TEST(World, SaveRestoreLeavesEveryBodyStateBitIdentical) {
  const stones::Stone a = testing::MakeBoxStone("a", {0.12, 0.1, 0.05});
  const stones::Stone b = testing::MakeEllipsoidStone("b", {0.05, 0.04, 0.03});
  World world;
  world.AddStone(a, At(0, 0, 0.03), Material{});
  Eigen::Isometry3d tilted = At(0.01, 0.0, 0.1);
  tilted.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const BodyId top = world.AddStone(b, tilted, Material{});
  world.SetAppliedForce(top, Eigen::Vector3d(0, 0, -5));
  world.Step(40);  // mid-motion: contacts and warm-start caches are populated

  const WorldState saved = world.SaveState();
  // Restoring clears the contact caches, so the reference run starts from a
  // restore as every planner evaluation does.
  world.RestoreState(saved);
  EXPECT_TRUE(world.SaveState() == saved);
  world.Step(50);
  const WorldState reference = world.SaveState();
  EXPECT_FALSE(reference == saved);

  // An "evaluation" that changes mobility and forces, then restore.
  world.SetMobile(0, false);
  world.SetAppliedForce(top, Eigen::Vector3d(3, 0, 0));
  world.Step(17);
  world.RestoreState(saved);
  EXPECT_TRUE(world.SaveState() == saved);
  world.Step(50);
  EXPECT_TRUE(world.SaveState() == reference) << "the evaluation left a trace in the simulation";

  // A freshly built world given the same state moves identically too.
  World fresh;
  fresh.AddStone(a, At(0, 0, 0.5), Material{});
  fresh.AddStone(b, At(0, 0, 0.9), Material{});
  fresh.Step(3);
  fresh.RestoreState(saved);
  fresh.Step(50);
  EXPECT_TRUE(fresh.SaveState() == reference);
}

TEST(World, RestoreRefusesAStateOfAnotherWorld) {
  World world;
  world.AddBox({0.05, 0.05, 0.05}, 1.0, At(0, 0, 1));
  EXPECT_THROW(world.RestoreState(WorldState{}), std::invalid_argument);
}

TEST(World, PlinthIsAStaticBaseToBuildOn) {
  WorldOptions options;
  options.plinth = true;
  options.plinth_half_extents = {0.1, 0.1, 0.05};
  World world(options);
  const BodyId id = world.AddBox({0.03, 0.03, 0.02}, 1.0, At(0, 0, 0.15));
  world.Step(240);
  EXPECT_NEAR(world.CenterOfMass(id).z(), 0.12, 0.0015);
  const auto contacts = world.ContactsOf(id);
  ASSERT_FALSE(contacts.empty());
  for (const Contact& c : contacts) EXPECT_EQ(c.body_b, kPlinth);
}

}  // namespace
}  // namespace cairn::physics
