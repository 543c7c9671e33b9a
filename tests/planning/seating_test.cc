// The seating search on analytic stones: seats are where the stone really
// rests, their heights and margins follow from the geometry.
#include "engine/planning/seating.h"

#include <gtest/gtest.h>

#include "engine/planning/pose_search.h"
#include "tests/planning/test_stones.h"

namespace cairn::planning {
namespace {

struct SlabAndBlock {
  std::vector<stones::Stone> stones{testing::MakeBoxStone("slab", {0.16, 0.12, 0.05}),
                                    testing::MakeBoxStone("block", {0.10, 0.08, 0.06})};
  std::vector<const stones::Stone*> pool() const { return {&stones[0], &stones[1]}; }
};

StackState SlabOnTheGround(const PlanningContext& context) {
  StackState stack;
  auto first = SearchNextPlacement(context, stack, {0}, testing::Step(0, 3, 1));
  EXPECT_TRUE(first.found);
  return first.settled;
}

TEST(Seating, ABlockSeatsFlatOnASlabWithItsCentreOfMassWellInside) {
  SlabAndBlock boxes;
  const PlanningContext context(boxes.pool(), PlannerParameters::Default());
  const StackState stack = SlabOnTheGround(context);
  const Eigen::Vector3d slab_com = stack.stones[0].mesh_pose * boxes.stones[0].mass.center_of_mass;
  const std::vector<SeatingPose> seats = FindSeatingPoses(context, stack, 1, slab_com.head<2>());
  ASSERT_FALSE(seats.empty());
  const SeatingPose& best = seats.front();
  for (const SeatingPose& seat : seats) EXPECT_LE(seat.margin, best.margin);
  // Flat on its broad face (6 cm high): the CoM 3 cm above the slab's 5 cm top.
  EXPECT_NEAR(best.center_of_mass.z(), 0.05 + 0.03, 0.0015);
  // The block's narrow half-width is 4 cm. The margin is the support
  // function's minimum over 16 directions: a side between two of them reads
  // up to cos(11.25°)·4 + sin(11.25°)·5 = 4.9 cm.
  EXPECT_GT(best.margin, 0.035);
  EXPECT_LT(best.margin, 0.049);
  EXPECT_GT(best.bearing_area, 0.5 * 0.10 * 0.08);

  // In Bullet, released 2 mm above its seat, it stays where the seat says.
  physics::World world(context.world_options());
  world.AddStone(context.model(0), stack.stones[0].mesh_pose, context.material());
  world.SetMobile(0, false);
  Eigen::Isometry3d body = Eigen::Isometry3d::Identity();
  body.linear() = best.rotation;
  body.translation() = best.center_of_mass + Eigen::Vector3d(0, 0, 0.002);
  const physics::BodyId block = world.AddStone(
      context.model(1), body * context.model(1)->mesh_from_body().inverse(), context.material());
  world.Step(480);
  EXPECT_LT((world.CenterOfMass(block) - best.center_of_mass).norm(), 0.003);
}

TEST(Seating, NothingOnTheGroundAndBadIndicesThrow) {
  SlabAndBlock boxes;
  const PlanningContext context(boxes.pool(), PlannerParameters::Default());
  EXPECT_TRUE(FindSeatingPoses(context, StackState{}, 1, Eigen::Vector2d::Zero()).empty());
  EXPECT_THROW(FindSeatingPoses(context, SlabOnTheGround(context), 2, Eigen::Vector2d::Zero()),
               std::out_of_range);
}

TEST(Seating, SeatedRestartsStartFromSeatsAndStayDeterministic) {
  SlabAndBlock boxes;
  PlannerParameters parameters = PlannerParameters::Default();
  parameters.seat_restarts = 2;
  parameters.restarts = 3;
  const PlanningContext context(boxes.pool(), parameters);
  const StackState stack = SlabOnTheGround(context);
  const PlacementSearchResult a = SearchNextPlacement(context, stack, {1}, testing::Step(1, 9, 1));
  const PlacementSearchResult b = SearchNextPlacement(context, stack, {1}, testing::Step(1, 9, 2));
  ASSERT_TRUE(a.found);
  EXPECT_TRUE(a.best.mesh_pose.isApprox(b.best.mesh_pose, 0.0));
  // A seated start lands where it began: the block rests flat on the slab.
  for (int restart = 0; restart < 2; ++restart) {
    const CandidateOutcome& c = a.candidates[static_cast<size_t>(restart)];
    EXPECT_TRUE(c.valid) << ToString(c.rejection);
    EXPECT_NEAR(c.center_of_mass.z(), 0.08, 0.002);
  }
}

}  // namespace
}  // namespace cairn::planning
