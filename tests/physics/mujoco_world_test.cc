// physics::MujocoWorld: immobile bodies, poses, contacts, determinism,
// save/restore, late bodies, and a scanned stone settled in Bullet.
#include "engine/physics/mujoco_world.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <vector>

#include "engine/physics/world.h"
#include "engine/stones/stone_library.h"
#include "tests/physics/physics_test_support.h"

namespace cairn::physics {
namespace {

using testing::AddTestBox;
using testing::BoxKind;
using testing::Moved;
using testing::PoseAt;
using testing::StepsFor;
using testing::TurnDegrees;

namespace fs = std::filesystem;

const Eigen::Vector3d kBox(0.1, 0.1, 0.04);  // ~1 kg of limestone

// Resting centre height of a box stone on the ground (hull inflated by the
// margin).
double RestZ(const RigidWorld& world, const Eigen::Vector3d& size) {
  return size.z() / 2 + world.options().collision_margin;
}

bool SameBits(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return std::memcmp(a.matrix().data(), b.matrix().data(), sizeof(double) * 16) == 0;
}

TEST(MujocoWorld, MakeWorldBuildsIt) {
  const auto world = MakeWorld(Engine::kMujoco, WorldOptions{});
  ASSERT_NE(world, nullptr);
  EXPECT_EQ(world->engine(), Engine::kMujoco);
  EXPECT_STREQ(EngineName(world->engine()), "mujoco");
}

TEST(MujocoWorld, RefusesBadArguments) {
  MujocoWorld world;
  EXPECT_THROW(world.AddBox({0.1, 0.0, 0.1}, 1.0, PoseAt({0, 0, 1})), std::invalid_argument);
  EXPECT_THROW(world.AddBox({0.1, 0.1, 0.1}, 0.0, PoseAt({0, 0, 1})), std::invalid_argument);
  EXPECT_THROW(world.AddStone(nullptr, PoseAt({0, 0, 1}), Material{}), std::invalid_argument);
  EXPECT_THROW(world.Pose(0), std::out_of_range);
  world.AddBox({0.05, 0.05, 0.05}, 1.0, PoseAt({0, 0, 1}));
  EXPECT_THROW(world.Pose(1), std::out_of_range);
  EXPECT_THROW(world.SetMobile(-1, false), std::out_of_range);
  EXPECT_THROW(world.RestoreState(WorldState{}), std::invalid_argument);
  EXPECT_THROW(world.Step(-1), std::invalid_argument);
  WorldOptions bad;
  bad.time_step = 0.0;
  EXPECT_THROW(MujocoWorld{bad}, std::invalid_argument);
}

TEST(MujocoWorld, StepAdvancesStepsTimesTheTimeStep) {
  // Free fall: MuJoCo integrates in substeps, but one Step is time_step.
  MujocoWorld world;
  const BodyId id = world.AddBox({0.05, 0.05, 0.05}, 1.0, PoseAt({0, 0, 10}));
  world.Step(240);
  EXPECT_EQ(world.steps_taken(), 240);
  EXPECT_GE(world.substeps(), 1);
  EXPECT_NEAR(world.LinearVelocity(id).z(), -9.81 * 1.0, 1e-9);
  // Semi-implicit Euler lags ½ g t² by ½ g h t (h = the substep).
  const double h = world.options().time_step / world.substeps();
  EXPECT_NEAR(world.CenterOfMass(id).z(), 10 - 0.5 * 9.81 - 0.5 * 9.81 * h, 1e-9);
}

TEST(MujocoWorld, PoseAndMeshPoseRoundTrip) {
  MujocoWorld world;
  geometry::TriangleMesh mesh = geometry::MakeBox({0.12, 0.08, 0.05});
  Eigen::Isometry3d offset = PoseAt({0.03, -0.02, 0.01}, 0.4, {1, 2, 3});
  mesh.Transform(offset);
  const stones::Stone stone = cairn::testing::MakeAnalyticStone("offset_box", mesh);
  const auto model = StoneBodyModel::FromStone(stone, world.options().collision_margin);
  const Eigen::Isometry3d mesh_pose = PoseAt({0.5, 0.0, 0.3}, 0.7, {0, 1, 1});
  const BodyId id = world.AddStone(model, mesh_pose, Material{});
  EXPECT_TRUE(world.MeshPose(id).isApprox(mesh_pose, 1e-12));
  EXPECT_TRUE(world.CenterOfMass(id).isApprox(mesh_pose * stone.mass.center_of_mass, 1e-12));
  EXPECT_NEAR(world.Mass(id), stone.mass.mass, 1e-12);
  // A pose set reads back bit for bit, before and after compiling.
  const Eigen::Isometry3d pose = PoseAt({-0.1, 0.2, 0.4}, 1.0, {1, -1, 2});
  world.SetPose(id, pose);
  EXPECT_TRUE(SameBits(world.Pose(id), pose));
  world.Step(1);
  world.SetPose(id, pose);
  EXPECT_TRUE(SameBits(world.Pose(id), pose));
  world.SetMeshPose(id, mesh_pose);
  EXPECT_TRUE(world.MeshPose(id).isApprox(mesh_pose, 1e-12));
  // Collision points follow the mesh.
  const std::vector<Eigen::Vector3d> points = world.WorldPoints(id);
  ASSERT_EQ(points.size(), model->body_points().size());
  for (size_t k = 0; k < points.size(); ++k) {
    EXPECT_TRUE(
        points[k].isApprox(mesh_pose * (model->mesh_from_body() * model->body_points()[k]), 1e-12));
  }
  // After moving, the pose stays a rotation.
  world.SetVelocity(id, {0.1, 0, 0}, {1, 2, 3});
  world.Step(10);
  const Eigen::Matrix3d r = world.Pose(id).linear();
  EXPECT_LT((r.transpose() * r - Eigen::Matrix3d::Identity()).norm(), 1e-12);
}

TEST(MujocoWorld, VelocityAndKineticEnergyAreInTheWorldFrame) {
  WorldOptions options;
  options.gravity = Eigen::Vector3d::Zero();
  MujocoWorld world(options);
  const stones::Stone stone = cairn::testing::MakeBoxStone("box", {0.2, 0.1, 0.05});
  const BodyId id = world.AddStone(StoneBodyModel::FromStone(stone, options.collision_margin),
                                   PoseAt({0, 0, 1}, 0.5, {1, 1, 0}), Material{});
  const Eigen::Vector3d w(0.3, -0.2, 2.0);
  world.SetVelocity(id, {1, 0, 0}, w);
  EXPECT_EQ(world.AngularVelocity(id), w);
  // Kinetic energy from the world angular velocity and the world inertia.
  const Eigen::Matrix3d r = world.Pose(id).linear();
  const Eigen::Matrix3d inertia = r * stone.mass.principal_moments.asDiagonal() * r.transpose();
  const double m = world.Mass(id);
  EXPECT_NEAR(world.KineticEnergy(), 0.5 * m + 0.5 * w.dot(inertia * w), 1e-12);
  // Without gravity and contact, momentum and energy are kept.
  const double energy = world.KineticEnergy();
  world.Step(24);
  EXPECT_NEAR(world.LinearVelocity(id).x(), 1.0, 1e-12);
  EXPECT_NEAR(world.KineticEnergy(), energy, 1e-3 * energy);
}

TEST(MujocoWorld, RestingStoneSinksWellUnderAMillimetreAndCarriesItsWeight) {
  MujocoWorld world;
  const BodyId id = AddTestBox(world, BoxKind::kStone, kBox, PoseAt({0, 0, RestZ(world, kBox)}));
  world.Step(StepsFor(world, 1.0));
  const double mass = world.Mass(id);
  ASSERT_NEAR(mass, 1.04, 0.01);
  const double sink = RestZ(world, kBox) - world.CenterOfMass(id).z();
  EXPECT_GT(sink, 0.0);
  EXPECT_LT(sink, 2e-5);  // 20 µm
  EXPECT_LT(world.KineticEnergy(), 1e-9);
  const std::vector<Contact> contacts = world.ContactsOf(id);
  ASSERT_GE(contacts.size(), 4u);
  double impulse = 0.0;
  for (const Contact& c : contacts) {
    EXPECT_EQ(c.body_a, id);
    EXPECT_EQ(c.body_b, kGround);
    EXPECT_GT(c.normal_on_b.z(), 0.9999);
    EXPECT_LT(c.distance, 0.0);
    EXPECT_GT(c.distance, -2e-5);
    EXPECT_NEAR(c.point_on_b.z(), 0.0, 2e-5);  // on the ground
    EXPECT_NEAR(c.point_on_a.z() - c.point_on_b.z(), c.distance, 1e-12);
    EXPECT_NEAR(c.position.z(), 0.5 * (c.point_on_a.z() + c.point_on_b.z()), 1e-12);
    // At the box's corners.
    EXPECT_NEAR(c.position.head<2>().norm(), 0.05 * std::sqrt(2.0), 1e-4);
    impulse += c.impulse;
  }
  const double weight_impulse = mass * 9.81 * world.options().time_step;
  EXPECT_NEAR(impulse, weight_impulse, 1e-3 * weight_impulse);
}

TEST(MujocoWorld, ContactsBetweenStonesPointFromTheLowerToTheUpper) {
  MujocoWorld world;
  const double m = world.options().collision_margin;
  const Eigen::Vector3d base(0.2, 0.2, 0.1);
  const BodyId lower = AddTestBox(world, BoxKind::kStone, base, PoseAt({0, 0, 0.05 + m}));
  const BodyId upper =
      AddTestBox(world, BoxKind::kStone, kBox, PoseAt({0.02, 0.01, 0.1 + 0.02 + 3 * m}, 0.3));
  world.Step(StepsFor(world, 1.0));
  double on_lower = 0.0;
  int between = 0;
  for (const Contact& c : world.ContactsOf(upper)) {
    EXPECT_EQ(c.body_a, upper);
    EXPECT_EQ(c.body_b, lower);
    EXPECT_GT(c.normal_on_b.z(), 0.9999);
    EXPECT_NEAR(c.position.z(), 0.1 + 2 * m, 3e-5);
    on_lower += c.impulse;
    ++between;
  }
  EXPECT_GE(between, 4);
  const double dt = world.options().time_step;
  EXPECT_NEAR(on_lower, world.Mass(upper) * 9.81 * dt, 2e-3 * world.Mass(upper) * 9.81 * dt);
  double on_ground = 0.0;
  for (const Contact& c : world.ContactsOf(lower)) {
    if (c.body_b == kGround) on_ground += c.impulse;
  }
  const double total = (world.Mass(lower) + world.Mass(upper)) * 9.81 * dt;
  EXPECT_NEAR(on_ground, total, 2e-3 * total);
}

TEST(MujocoWorld, StoneOfTwoConvexPartsRestsOnBoth) {
  // A 20 × 10 × 4 cm box whose collision shape is its two halves (as a
  // convex decomposition gives): both parts carry it.
  stones::Stone stone = cairn::testing::MakeBoxStone("halves", {0.2, 0.1, 0.04});
  stone.collision_kind = stones::CollisionKind::kDecomposition;
  stone.collision_parts.clear();
  for (double side : {-1.0, 1.0}) {
    stones::ConvexPart part;
    for (int i = 0; i < 8; ++i) {
      part.points.emplace_back(i & 1 ? side * 0.1 : 0.0, i & 2 ? 0.05 : -0.05,
                               i & 4 ? 0.02 : -0.02);
    }
    stone.collision_parts.push_back(part);
  }
  MujocoWorld world;
  const auto model = StoneBodyModel::FromStone(stone, world.options().collision_margin);
  ASSERT_EQ(model->part_points().size(), 2u);
  const BodyId id =
      world.AddStone(model, PoseAt({0, 0, 0.02 + world.options().collision_margin}), Material{});
  const Eigen::Isometry3d start = world.MeshPose(id);
  world.Step(StepsFor(world, 1.0));
  EXPECT_LT(Moved(start, world.MeshPose(id)), 1e-5);
  // Each part's four bottom corners: the outer ones and, twice, the middle.
  int outer_left = 0;
  int outer_right = 0;
  int middle = 0;
  double impulse = 0.0;
  const std::vector<Contact> contacts = world.ContactsOf(id);
  for (const Contact& c : contacts) {
    EXPECT_EQ(c.body_b, kGround);
    outer_left += c.position.x() < -0.09 ? 1 : 0;
    outer_right += c.position.x() > 0.09 ? 1 : 0;
    middle += std::abs(c.position.x()) < 0.01 ? 1 : 0;
    impulse += c.impulse;
  }
  EXPECT_EQ(contacts.size(), 8u);
  EXPECT_EQ(outer_left, 2);
  EXPECT_EQ(outer_right, 2);
  EXPECT_EQ(middle, 4);
  const double weight_impulse = world.Mass(id) * 9.81 * world.options().time_step;
  EXPECT_NEAR(impulse, weight_impulse, 1e-3 * weight_impulse);
}

// A regular `sides`-gon prism of `radius` and `height`, centred on its frame:
// its end faces have many coplanar corners.
stones::Stone PrismStone(int sides, double radius, double height) {
  geometry::TriangleMesh mesh;
  for (int k = 0; k < 2; ++k) {
    for (int i = 0; i < sides; ++i) {
      const double a = 2 * M_PI * i / sides;
      mesh.vertices.emplace_back(radius * std::cos(a), radius * std::sin(a),
                                 (k ? 0.5 : -0.5) * height);
    }
  }
  mesh.vertices.emplace_back(0, 0, -0.5 * height);
  mesh.vertices.emplace_back(0, 0, 0.5 * height);
  const int bottom = 2 * sides;
  const int top = 2 * sides + 1;
  for (int i = 0; i < sides; ++i) {
    const int j = (i + 1) % sides;
    mesh.faces.emplace_back(i, j, sides + j);
    mesh.faces.emplace_back(i, sides + j, sides + i);
    mesh.faces.emplace_back(bottom, j, i);
    mesh.faces.emplace_back(top, sides + i, sides + j);
  }
  return cairn::testing::MakeAnalyticStone("prism", mesh);
}

TEST(MujocoWorld, ManyContactsGrowTheBufferWithoutChangingTheResult) {
  // Two 40-gon prisms stacked: ~40 contacts on the ground and up to 50
  // between them, more than the first buffer holds; it grows and the substep
  // is repeated, so the tower simply stands.
  const auto prism = StoneBodyModel::FromStone(PrismStone(40, 0.06, 0.04), 0.0005);
  MujocoWorld world;
  const double m = world.options().collision_margin;
  const BodyId lower = world.AddStone(prism, PoseAt({0, 0, 0.02 + m}), Material{});
  const BodyId upper = world.AddStone(prism, PoseAt({0.01, 0, 0.06 + 3 * m}, 0.04), Material{});
  const Eigen::Isometry3d start = world.Pose(upper);
  world.Step(StepsFor(world, 1.0));
  EXPECT_GE(world.compile_count(), 2);
  EXPECT_GE(world.Contacts().size(), 80u);
  EXPECT_LT(Moved(start, world.Pose(upper)), 1e-5);
  double on_ground = 0.0;
  for (const Contact& c : world.ContactsOf(lower)) {
    if (c.body_b == kGround) on_ground += c.impulse;
  }
  const double weight = 2 * world.Mass(lower) * 9.81 * world.options().time_step;
  EXPECT_NEAR(on_ground, weight, 1e-3 * weight);
  // A world with the grown buffer from the start gives the same steps.
  const WorldState state = world.SaveState();
  world.RestoreState(state);
  world.Step(24);
  MujocoWorld fresh;
  fresh.AddStone(prism, PoseAt({0, 0, 1}), Material{});
  fresh.AddStone(prism, PoseAt({0, 0, 2}), Material{});
  fresh.RestoreState(state);
  fresh.Step(24);
  EXPECT_TRUE(fresh.SaveState() == world.SaveState());
}

TEST(MujocoWorld, ImmobileBodyStaysInTheAirAndFallsWhenMobileAgain) {
  MujocoWorld world;
  const BodyId id = AddTestBox(world, BoxKind::kStone, kBox, PoseAt({0, 0, 0.5}, 0.2));
  const Eigen::Isometry3d start = world.Pose(id);
  world.SetMobile(id, false);
  EXPECT_FALSE(world.IsMobile(id));
  world.SetVelocity(id, {1, 0, 0}, {0, 0, 1});  // ignored
  world.Step(60);
  EXPECT_TRUE(SameBits(world.Pose(id), start));
  EXPECT_EQ(world.LinearVelocity(id), Eigen::Vector3d::Zero());
  EXPECT_EQ(world.KineticEnergy(), 0.0);
  world.SetMobile(id, true);
  world.Step(60);
  EXPECT_LT(world.CenterOfMass(id).z(), 0.5 - 0.1);
}

TEST(MujocoWorld, ImmobileBodyIsNotPushed) {
  // A box slides at 1 m/s into an immobile 10 cm high wall: the wall keeps
  // its pose bit for bit; the box stops at it.
  MujocoWorld world;
  const double m = world.options().collision_margin;
  const BodyId wall =
      AddTestBox(world, BoxKind::kStone, {0.1, 0.2, 0.1}, PoseAt({0.2, 0, 0.05 + m}));
  const BodyId moving =
      AddTestBox(world, BoxKind::kStone, kBox, PoseAt({0.05, 0, RestZ(world, kBox)}));
  world.SetMobile(wall, false);
  const Eigen::Isometry3d wall_pose = world.Pose(wall);
  world.SetVelocity(moving, {1, 0, 0}, Eigen::Vector3d::Zero());
  bool touched = false;
  for (int i = 0; i < StepsFor(world, 1.0); ++i) {
    world.Step(1);
    for (const Contact& c : world.ContactsOf(wall)) {
      // The twin's contacts carry the logical ids.
      EXPECT_EQ(c.body_a, moving);
      EXPECT_EQ(c.body_b, wall);
      EXPECT_LT(c.normal_on_b.x(), -0.99);
      touched = true;
    }
  }
  EXPECT_TRUE(touched);
  EXPECT_TRUE(SameBits(world.Pose(wall), wall_pose));
  // It ends against the wall (their inflated hulls touch at 2 margins), at rest.
  EXPECT_NEAR(world.CenterOfMass(moving).x(), 0.1 - 2 * m, 2e-4);
  EXPECT_LT(TurnDegrees(PoseAt({0, 0, 0}), world.MeshPose(moving)), 1.0);
  EXPECT_LT(world.KineticEnergy(), 1e-6);
}

TEST(MujocoWorld, ImmobileBodyMovedByPosesPushesOthers) {
  // A "gripper" stone posed 0.5 mm further each step pushes a resting stone
  // along the ground: what the gripper does, the pushed stone follows.
  MujocoWorld world;
  const double z = RestZ(world, kBox);
  const double m = world.options().collision_margin;
  const BodyId pushed = AddTestBox(world, BoxKind::kStone, kBox, PoseAt({0, 0, z}));
  const BodyId gripper = AddTestBox(world, BoxKind::kStone, kBox, PoseAt({-0.11, 0, z + 0.001}));
  world.SetMobile(gripper, false);
  Eigen::Isometry3d pose = world.Pose(gripper);
  const double step = 0.0005;
  const int steps = 120;  // 6 cm at 0.12 m/s
  for (int i = 0; i < steps; ++i) {
    pose.translation().x() += step;
    world.SetPose(gripper, pose);
    world.Step(1);
    EXPECT_TRUE(SameBits(world.Pose(gripper), pose));
  }
  // The gripper's face went from 1 cm − 2 margins short of the stone to
  // 5 cm beyond where the stone started.
  const double expected = -0.11 + steps * step + 0.1 + 2 * m;
  EXPECT_NEAR(world.CenterOfMass(pushed).x(), expected, 0.003);
  EXPECT_LT(std::abs(world.CenterOfMass(pushed).y()), 0.002);
}

TEST(MujocoWorld, StoneRestsOnAnImmobileIncline) {
  // Contacts with an immobile body (its mocap twin) hold a stone at rest,
  // with the incline's id and its normal.
  MujocoWorld world;
  const double m = world.options().collision_margin;
  const double angle = 15 * M_PI / 180;
  const Eigen::Isometry3d slope_pose = PoseAt({0, 0, 0.3}, -angle, Eigen::Vector3d::UnitY());
  const BodyId slope = AddTestBox(world, BoxKind::kStone, {0.6, 0.4, 0.05}, slope_pose);
  world.SetMobile(slope, false);
  const Eigen::Vector3d up = slope_pose.linear() * Eigen::Vector3d::UnitZ();
  const BodyId box = AddTestBox(world, BoxKind::kStone, kBox,
                                PoseAt(slope_pose.translation() + up * (0.025 + 0.02 + 2 * m),
                                       -angle, Eigen::Vector3d::UnitY()));
  const Eigen::Isometry3d start = world.Pose(box);
  world.Step(StepsFor(world, 3.0));
  EXPECT_LT(Moved(start, world.Pose(box)), 2e-4);
  const std::vector<Contact> contacts = world.ContactsOf(box);
  ASSERT_GE(contacts.size(), 4u);
  for (const Contact& c : contacts) {
    EXPECT_EQ(c.body_a, box);
    EXPECT_EQ(c.body_b, slope);
    EXPECT_GT(c.normal_on_b.dot(up), 0.9999);
  }
}

// A scene with motion, contacts and an immobile body, for the determinism
// and save/restore tests.
struct Scene {
  std::shared_ptr<const StoneBodyModel> slab;
  std::shared_ptr<const StoneBodyModel> pebble;
  Scene() {
    slab = StoneBodyModel::FromStone(cairn::testing::MakeBoxStone("slab", {0.12, 0.1, 0.05}),
                                     WorldOptions{}.collision_margin);
    pebble =
        StoneBodyModel::FromStone(cairn::testing::MakeEllipsoidStone("pebble", {0.05, 0.04, 0.03}),
                                  WorldOptions{}.collision_margin);
  }
  void Build(MujocoWorld& world) const {
    world.AddStone(slab, PoseAt({0, 0, 0.03}), Material{});
    world.AddStone(pebble, PoseAt({0.01, 0, 0.1}, 0.3, Eigen::Vector3d::UnitX()), Material{0.5, 0});
    world.AddBox({0.03, 0.03, 0.03}, 0.5, PoseAt({0.2, 0, 0.2}));
    world.SetMobile(2, false);
  }
};

TEST(MujocoWorld, SameCallsGiveBitIdenticalResults) {
  const Scene scene;
  MujocoWorld a;
  MujocoWorld b;
  for (MujocoWorld* world : {&a, &b}) {
    scene.Build(*world);
    world->Step(20);
    world->SetVelocity(1, {0.3, 0, 0}, {0, 2, 0});
    world->SetPose(2, PoseAt({0.1, 0, 0.1}));
    world->Step(100);
  }
  EXPECT_TRUE(a.SaveState() == b.SaveState());
  const auto ca = a.Contacts();
  const auto cb = b.Contacts();
  ASSERT_EQ(ca.size(), cb.size());
  ASSERT_FALSE(ca.empty());
  for (size_t i = 0; i < ca.size(); ++i) {
    EXPECT_EQ(ca[i].body_a, cb[i].body_a);
    EXPECT_EQ(ca[i].body_b, cb[i].body_b);
    EXPECT_EQ(0, std::memcmp(ca[i].position.data(), cb[i].position.data(), sizeof(double) * 3));
    EXPECT_EQ(0, std::memcmp(&ca[i].impulse, &cb[i].impulse, sizeof(double)));
  }
}

TEST(MujocoWorld, SaveRestoreContinuesBitIdentically) {
  const Scene scene;
  MujocoWorld world;
  scene.Build(world);
  world.Step(40);  // mid-motion: contacts and the solver's warm start are populated
  const WorldState saved = world.SaveState();
  world.RestoreState(saved);
  EXPECT_TRUE(world.SaveState() == saved);
  world.Step(50);
  const WorldState reference = world.SaveState();
  EXPECT_FALSE(reference == saved);

  // An "evaluation" that changes mobility, poses and friction, then restore.
  world.SetMobile(0, false);
  world.SetMobile(2, true);
  world.SetVelocity(1, {0, 0, 1}, {0, 0, 0});
  world.Step(17);
  world.RestoreState(saved);
  EXPECT_TRUE(world.SaveState() == saved);
  world.Step(50);
  EXPECT_TRUE(world.SaveState() == reference) << "the evaluation left a trace in the simulation";

  // A freshly built world given the same state moves identically too.
  MujocoWorld fresh;
  fresh.AddStone(scene.slab, PoseAt({0, 0, 0.5}), Material{});
  fresh.AddStone(scene.pebble, PoseAt({0, 0, 0.9}), Material{});
  fresh.AddBox({0.03, 0.03, 0.03}, 0.5, PoseAt({1, 1, 1}));
  fresh.Step(3);
  fresh.RestoreState(saved);
  fresh.Step(50);
  EXPECT_TRUE(fresh.SaveState() == reference);
}

TEST(MujocoWorld, SaveStateHasNoAppliedForceAndRestoreRefusesOne) {
  MujocoWorld world;
  world.AddBox({0.05, 0.05, 0.05}, 1.0, PoseAt({0, 0, 1}));
  WorldState state = world.SaveState();
  EXPECT_EQ(state.bodies[0].applied_force, (std::array<double, 3>{0, 0, 0}));
  state.bodies[0].applied_force[2] = 1.0;
  EXPECT_THROW(world.RestoreState(state), std::invalid_argument);
}

TEST(MujocoWorld, BodyAddedAfterSteppingKeepsTheOthersState) {
  const Scene scene;
  MujocoWorld world;
  scene.Build(world);
  world.Step(30);
  EXPECT_EQ(world.compile_count(), 1);
  const WorldState before = world.SaveState();
  world.AddBox({0.05, 0.05, 0.05}, 1.0, PoseAt({1, 0, 0.2}));
  const WorldState after = world.SaveState();
  ASSERT_EQ(after.bodies.size(), 4u);
  for (size_t i = 0; i < before.bodies.size(); ++i) {
    EXPECT_TRUE(after.bodies[i] == before.bodies[i]) << "body " << i;
  }
  world.Step(40);
  EXPECT_EQ(world.compile_count(), 2);
  // The same as a world built with all four bodies and given that state.
  MujocoWorld fresh;
  scene.Build(fresh);
  fresh.AddBox({0.05, 0.05, 0.05}, 1.0, PoseAt({1, 0, 0.2}));
  fresh.RestoreState(after);
  fresh.Step(40);
  EXPECT_TRUE(fresh.SaveState() == world.SaveState());
}

// Real scanned stones: one settled on the ground in Bullet stays put when
// its pose is given to MuJoCo.
const fs::path kClean = fs::path(CAIRN_SHARED_DIR) / "stones" / "scanned" / "clean";

stones::Stone Scanned(int index) {
  char name[32];
  std::snprintf(name, sizeof name, "stone_%03d.obj", index);
  stones::ImportOptions options;
  options.unit = "cm";
  return stones::ImportStone(kClean / name, options);
}

TEST(MujocoWorld, ScannedStonesSettledInBulletStayInMujoco) {
  if (!fs::is_directory(kClean)) GTEST_SKIP() << kClean << " missing";
  for (int index : {5, 12}) {
    SCOPED_TRACE("stone " + std::to_string(index));
    const stones::Stone stone = Scanned(index);
    ASSERT_NE(stone.status, stones::StoneStatus::kRefused) << stone.refusal;
    const auto model = StoneBodyModel::FromStone(stone, WorldOptions{}.collision_margin);
    // Dropped 5 mm onto the ground in Bullet and left to settle for 4 s.
    World bullet;
    double lowest = 1e9;
    for (const Eigen::Vector3d& p : model->body_points()) lowest = std::min(lowest, p.z());
    const BodyId b = bullet.AddStone(
        model, PoseAt({0, 0, -lowest + 0.005}) * model->mesh_from_body().inverse(), Material{});
    bullet.Step(960);
    ASSERT_LT(bullet.KineticEnergy(), 1e-8);
    const Eigen::Isometry3d settled = bullet.MeshPose(b);

    MujocoWorld mujoco;
    const BodyId id = mujoco.AddStone(model, settled, Material{});
    mujoco.Step(StepsFor(mujoco, 3.0));
    const double moved = (mujoco.CenterOfMass(id) - bullet.CenterOfMass(b)).norm();
    const double turned = TurnDegrees(settled, mujoco.MeshPose(id));
    std::printf(
        "stone_%03d settled in Bullet, then 3 s in MuJoCo: moved %.3f mm, turned %.3f deg\n", index,
        moved * 1000, turned);
    EXPECT_LT(moved, 0.001);
    EXPECT_LT(turned, 0.5);
  }
}

}  // namespace
}  // namespace cairn::physics
