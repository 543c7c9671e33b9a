// Textbook cases every RigidWorld engine must get right (Bullet and MuJoCo
// through MakeWorld), with boxes built as stones (StoneBodyModel of a box
// mesh) and as AddBox primitives. Each case starts at its rest height (the
// stones' collision margin included), so "stands" means "does not move".
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <tuple>
#include <vector>

#include "engine/physics/world.h"
#include "tests/physics/physics_test_support.h"

namespace cairn::physics {
namespace {

using testing::AddTestBox;
using testing::BoxKind;
using testing::Inflation;
using testing::Moved;
using testing::PoseAt;
using testing::StepsFor;
using testing::TurnDegrees;

// Thresholds of the cases (the brief of issue 16): a standing body moves
// less than 0.5 mm and turns less than 0.5° in 3 s; a falling one moves more
// than 1 cm.
constexpr double kStandMove = 0.0005;
constexpr double kStandTurnDeg = 0.5;
constexpr double kFallMove = 0.01;

class Textbook : public ::testing::TestWithParam<std::tuple<Engine, BoxKind>> {
 protected:
  Engine engine() const { return std::get<0>(GetParam()); }
  BoxKind kind() const { return std::get<1>(GetParam()); }
  std::unique_ptr<RigidWorld> NewWorld(const WorldOptions& options = {}) const {
    return MakeWorld(engine(), options);
  }
  // The friction coefficient of a contact between two bodies of μ each:
  // Bullet multiplies, MuJoCo takes the larger.
  double Combined(double mu_a, double mu_b) const {
    return engine() == Engine::kBullet ? mu_a * mu_b : std::max(mu_a, mu_b);
  }
};

// Base 20 × 20 × 10 cm on the ground, a 10 × 10 × 4 cm box (~1 kg) on it.
const Eigen::Vector3d kBase(0.2, 0.2, 0.1);
const Eigen::Vector3d kTop(0.1, 0.1, 0.04);

struct TwoBoxes {
  BodyId base;
  BodyId top;
};

TwoBoxes BoxOnBox(RigidWorld& world, BoxKind kind, double top_x) {
  const double m = Inflation(kind, world.options());
  const double base_z = kBase.z() / 2 + m;
  const double top_z = kBase.z() + kTop.z() / 2 + 3 * m;  // ground gap m, box–box gap 2m
  TwoBoxes boxes;
  boxes.base = AddTestBox(world, kind, kBase, PoseAt({0, 0, base_z}));
  boxes.top = AddTestBox(world, kind, kTop, PoseAt({top_x, 0, top_z}));
  return boxes;
}

TEST_P(Textbook, CentredBoxOnBoxStands) {
  auto world = NewWorld();
  const TwoBoxes boxes = BoxOnBox(*world, kind(), 0.0);
  const Eigen::Isometry3d start = world->MeshPose(boxes.top);
  const Eigen::Isometry3d base_start = world->MeshPose(boxes.base);
  world->Step(StepsFor(*world, 3.0));
  EXPECT_LT(Moved(start, world->MeshPose(boxes.top)), kStandMove);
  EXPECT_LT(TurnDegrees(start, world->MeshPose(boxes.top)), kStandTurnDeg);
  EXPECT_LT(Moved(base_start, world->MeshPose(boxes.base)), kStandMove);
  EXPECT_LT(world->KineticEnergy(), 1e-6);
}

TEST_P(Textbook, BoxWithItsCentreOfMass5mmPastTheEdgeFalls) {
  auto world = NewWorld();
  // The base's edge is at x = 0.1: the top's centre 5 mm beyond it.
  const TwoBoxes boxes = BoxOnBox(*world, kind(), kBase.x() / 2 + 0.005);
  const Eigen::Isometry3d start = world->MeshPose(boxes.top);
  world->Step(StepsFor(*world, 3.0));
  EXPECT_GT(Moved(start, world->MeshPose(boxes.top)), kFallMove);
}

TEST_P(Textbook, BoxWithItsCentreOfMass5mmInsideTheEdgeStands) {
  // The counterpart of the case above: a model that drops every overhang
  // fails here.
  auto world = NewWorld();
  const TwoBoxes boxes = BoxOnBox(*world, kind(), kBase.x() / 2 - 0.005);
  const Eigen::Isometry3d start = world->MeshPose(boxes.top);
  world->Step(StepsFor(*world, 3.0));
  EXPECT_LT(Moved(start, world->MeshPose(boxes.top)), kStandMove);
  EXPECT_LT(TurnDegrees(start, world->MeshPose(boxes.top)), kStandTurnDeg);
}

// A fixed incline (an immobile 60 × 40 × 5 cm box turned about y) with the
// test box lying on it, both μ = 0.6.
struct Incline {
  BodyId slope;
  BodyId box;
  Eigen::Vector3d downhill;
};

Incline BoxOnIncline(RigidWorld& world, BoxKind kind, double degrees) {
  const double m = Inflation(kind, world.options());
  const double angle = degrees * M_PI / 180.0;
  const Eigen::Vector3d slope_size(0.6, 0.4, 0.05);
  const Eigen::Isometry3d slope_pose = PoseAt({0, 0, 0.4}, -angle, Eigen::Vector3d::UnitY());
  Incline incline;
  incline.slope = AddTestBox(world, kind, slope_size, slope_pose, Material{0.6, 0.0});
  world.SetMobile(incline.slope, false);
  const Eigen::Vector3d up = slope_pose.linear() * Eigen::Vector3d::UnitZ();
  const Eigen::Isometry3d box_pose =
      PoseAt(slope_pose.translation() + up * (slope_size.z() / 2 + kTop.z() / 2 + 2 * m), -angle,
             Eigen::Vector3d::UnitY());
  incline.box = AddTestBox(world, kind, kTop, box_pose, Material{0.6, 0.0});
  incline.downhill = slope_pose.linear() * -Eigen::Vector3d::UnitX();  // the low end is at -x
  return incline;
}

TEST_P(Textbook, BoxOnA15DegreeInclineHolds) {
  auto world = NewWorld();
  ASSERT_LT(std::tan(15 * M_PI / 180), Combined(0.6, 0.6));  // static friction suffices
  const Incline incline = BoxOnIncline(*world, kind(), 15.0);
  const Eigen::Isometry3d start = world->MeshPose(incline.box);
  world->Step(StepsFor(*world, 3.0));
  EXPECT_LT(Moved(start, world->MeshPose(incline.box)), 0.001);
  EXPECT_LT(TurnDegrees(start, world->MeshPose(incline.box)), kStandTurnDeg);
}

TEST_P(Textbook, BoxOnA40DegreeInclineSlidesAsCoulombSays) {
  auto world = NewWorld();
  const Incline incline = BoxOnIncline(*world, kind(), 40.0);
  const Eigen::Isometry3d start = world->MeshPose(incline.box);
  // Over the first 0.25 s (on the slope, still) the slide follows
  // s = ½ g (sin θ − μ cos θ) t² with the engine's combined μ.
  const double angle = 40 * M_PI / 180;
  const double accel = 9.81 * (std::sin(angle) - Combined(0.6, 0.6) * std::cos(angle));
  world->Step(StepsFor(*world, 0.25));
  const double slid =
      (world->MeshPose(incline.box).translation() - start.translation()).dot(incline.downhill);
  EXPECT_NEAR(slid, 0.5 * accel * 0.25 * 0.25, 0.1 * 0.5 * accel * 0.25 * 0.25);
  world->Step(StepsFor(*world, 1.75));
  EXPECT_GT(Moved(start, world->MeshPose(incline.box)), 0.05);
}

TEST_P(Textbook, FrictionOnA25DegreeInclineIsTheEnginesCombination) {
  // tan 25° = 0.47 lies between the two engines' combined friction of two
  // μ = 0.6 bodies: Bullet multiplies (0.36) and the box slides, MuJoCo takes
  // the larger (0.6) and it holds. The engines disagree here by design.
  auto world = NewWorld();
  const Incline incline = BoxOnIncline(*world, kind(), 25.0);
  const Eigen::Isometry3d start = world->MeshPose(incline.box);
  world->Step(StepsFor(*world, 1.0));
  const double moved = Moved(start, world->MeshPose(incline.box));
  if (std::tan(25 * M_PI / 180) < Combined(0.6, 0.6)) {
    EXPECT_LT(moved, 0.001);
  } else {
    EXPECT_GT(moved, 0.05);
  }
}

TEST_P(Textbook, CrossedBeamsRest) {
  // A beam across another: no corner of either lies on the other, the
  // contact is where their edges cross.
  auto world = NewWorld();
  const double m = Inflation(kind(), world->options());
  const Eigen::Vector3d beam(0.3, 0.05, 0.05);
  const BodyId lower = AddTestBox(*world, kind(), beam, PoseAt({0, 0, 0.025 + m}));
  const BodyId upper = AddTestBox(*world, kind(), beam, PoseAt({0, 0, 0.075 + 3 * m}, M_PI / 2));
  const Eigen::Isometry3d start = world->MeshPose(upper);
  world->Step(StepsFor(*world, 3.0));
  EXPECT_LT(Moved(start, world->MeshPose(upper)), kStandMove);
  EXPECT_LT(TurnDegrees(start, world->MeshPose(upper)), kStandTurnDeg);
  EXPECT_GT(world->CenterOfMass(upper).z(), world->CenterOfMass(lower).z() + 0.045);
}

TEST_P(Textbook, PlinthIsAStaticBaseToBuildOn) {
  WorldOptions options;
  options.plinth = true;
  options.plinth_half_extents = {0.1, 0.1, 0.05};
  auto world = NewWorld(options);
  const double rest_z = 0.1 + kTop.z() / 2 + Inflation(kind(), options);
  const BodyId id = AddTestBox(*world, kind(), kTop, PoseAt({0, 0, rest_z + 0.002}));
  world->Step(StepsFor(*world, 1.0));
  EXPECT_NEAR(world->CenterOfMass(id).z(), rest_z, 2e-4);
  const auto contacts = world->ContactsOf(id);
  ASSERT_FALSE(contacts.empty());
  for (const Contact& c : contacts) {
    EXPECT_EQ(c.body_a, id);
    EXPECT_EQ(c.body_b, kPlinth);
  }
}

TEST_P(Textbook, StackOfFourBoxesStands) {
  auto world = NewWorld();
  const double m = Inflation(kind(), world->options());
  const Eigen::Vector3d size(0.12, 0.1, 0.05);
  std::vector<BodyId> ids;
  for (int level = 0; level < 4; ++level) {
    // Gaps: m to the ground, 2m between stones.
    const double z = size.z() * (level + 0.5) + m + 2 * m * level;
    ids.push_back(AddTestBox(*world, kind(), size, PoseAt({0, 0, z})));
  }
  std::vector<Eigen::Isometry3d> start;
  for (BodyId id : ids) start.push_back(world->MeshPose(id));
  world->Step(StepsFor(*world, 3.0));
  for (size_t i = 0; i < ids.size(); ++i) {
    SCOPED_TRACE("level " + std::to_string(i));
    EXPECT_LT(Moved(start[i], world->MeshPose(ids[i])), kStandMove);
    EXPECT_LT(TurnDegrees(start[i], world->MeshPose(ids[i])), kStandTurnDeg);
  }
  EXPECT_LT(world->KineticEnergy(), 1e-6);
}

TEST_P(Textbook, BoxDroppedFrom1cmComesToRest) {
  auto world = NewWorld();
  const double rest_z = kTop.z() / 2 + Inflation(kind(), world->options());
  const BodyId id = AddTestBox(*world, kind(), kTop, PoseAt({0, 0, rest_z + 0.01}, 0.3));
  world->Step(StepsFor(*world, 2.0));
  EXPECT_NEAR(world->CenterOfMass(id).z(), rest_z, 0.0002);
  EXPECT_LT(world->LinearVelocity(id).norm(), 1e-3);
  EXPECT_LT(world->KineticEnergy(), 1e-7);
  EXPECT_LT(TurnDegrees(PoseAt({0, 0, 0}, 0.3), world->MeshPose(id)), kStandTurnDeg);
}

std::string CaseName(const ::testing::TestParamInfo<std::tuple<Engine, BoxKind>>& info) {
  return std::string(EngineName(std::get<0>(info.param))) + "_" +
         testing::BoxKindName(std::get<1>(info.param));
}

INSTANTIATE_TEST_SUITE_P(Engines, Textbook,
                         ::testing::Combine(::testing::Values(Engine::kBullet, Engine::kMujoco),
                                            ::testing::Values(BoxKind::kStone,
                                                              BoxKind::kPrimitive)),
                         CaseName);

}  // namespace
}  // namespace cairn::physics
