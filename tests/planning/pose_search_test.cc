// The pose search against analytic answers: boxes, spheres, CoM outside the
// support, determinism across threads.
#include "engine/planning/pose_search.h"

#include <gtest/gtest.h>

#include "engine/geometry/support_polygon.h"
#include "tests/planning/test_stones.h"

namespace cairn::planning {
namespace {

using testing::At;

// A 12 x 12 x 5 cm base box resting on the ground at the origin, its support
// polygon the 12 x 12 cm bottom face.
struct BoxStack {
  stones::Stone base = testing::MakeBoxStone("base", {0.12, 0.12, 0.05});
  stones::Stone top = testing::MakeBoxStone("top", {0.08, 0.08, 0.04});
  stones::Stone ball = testing::MakeEllipsoidStone("ball", {0.04, 0.04, 0.04});
  PlanningContext context{{&base, &top, &ball}, PlannerParameters::Default()};
  StackState stack = testing::GroundBoxStack(context.parameters().collision_margin);
};

TEST(PoseSearch, BoxOnBoxSupportIsTheContactFaceAlongZAtRest) {
  BoxStack f;
  PoseEvaluator evaluator(f.context, f.stack, 1);
  const CandidateOutcome o = evaluator.Evaluate(At(0.0, 0.0, 0.075));
  ASSERT_TRUE(o.valid) << ToString(o.rejection);
  EXPECT_NEAR(o.support.area, 0.08 * 0.08, 0.05 * 0.08 * 0.08);
  EXPECT_GT(o.support.normal.z(), 0.9999);
  EXPECT_NEAR(o.support.centroid.x(), 0.0, 0.002);
  EXPECT_NEAR(o.support.centroid.y(), 0.0, 0.002);
  EXPECT_LT(o.cost.kinetic_energy, f.context.parameters().stable_kinetic_energy);
  EXPECT_LT(o.cost.com_distance, 0.001);
  EXPECT_NEAR(o.center_of_mass.z(), 0.05 + 0.02, 0.003);
  EXPECT_GE(o.contact_count, 3);
  // The cost is Eq. 3 of its terms.
  const PlannerParameters& p = f.context.parameters();
  EXPECT_NEAR(o.cost.total,
              p.w_area * o.cost.area_term + p.w_energy * o.cost.energy_term +
                  p.w_distance * o.cost.distance_term + p.w_normal * o.cost.normal_term,
              1e-12);
  EXPECT_NEAR(o.cost.area_term, p.area_scale / o.support.area, 1e-12);
}

TEST(PoseSearch, SphereOnBoxIsRejectedOrFarCostlierThanABox) {
  BoxStack f;
  PoseEvaluator box_evaluator(f.context, f.stack, 1);
  const CandidateOutcome box = box_evaluator.Evaluate(At(0.0, 0.0, 0.075));
  ASSERT_TRUE(box.valid);
  PoseEvaluator ball_evaluator(f.context, f.stack, 2);
  const CandidateOutcome ball = ball_evaluator.Evaluate(At(0.0, 0.0, 0.095));
  if (ball.valid) {
    EXPECT_GT(ball.cost.total, 5.0 * box.cost.total);
  } else {
    EXPECT_TRUE(ball.rejection == Rejection::kSmallSupport ||
                ball.rejection == Rejection::kNoContact ||
                ball.rejection == Rejection::kComOutsideOwnSupport)
        << ToString(ball.rejection);
  }
  // The full search (restarts, descent) finds nothing, or only poses far
  // costlier than the box's.
  const PlacementSearchResult result =
      SearchNextPlacement(f.context, f.stack, {2}, testing::Step(1, 7, 1));
  // One stone left: it gets min_candidates restarts.
  EXPECT_EQ(result.summary.tried, f.context.parameters().min_candidates);
  if (result.found) {
    EXPECT_GT(result.best.cost.total, 5.0 * box.cost.total)
        << "ball area " << result.best.support.area << " box area " << box.support.area;
  }
}

TEST(PoseSearch, PoseWithCentreOfMassOutsideTheSupportBelowIsRefused) {
  // A light slab that bears on the ground only under its left half (its
  // measured support polygon spans x = -6..0 cm), and a heavy cube on it.
  const stones::Stone slab = testing::MakeBoxStone("slab", {0.12, 0.12, 0.02});
  const stones::Stone cube = testing::MakeBoxStone("cube", {0.1, 0.1, 0.1});
  const PlanningContext context({&slab, &cube}, PlannerParameters::Default());
  StackState stack;
  stack.stones.push_back(
      StackStone{0,
                 At(0, 0, 0.0105),
                 geometry::ComputeSupportPolygon(
                     {{-0.06, -0.06, 0}, {0.0, -0.06, 0}, {0.0, 0.06, 0}, {-0.06, 0.06, 0}}, 0.002),
                 {}});
  PoseEvaluator evaluator(context, stack, 1);
  // The cube comes to rest on the slab with its CoM at x = 3 cm; slab and
  // cube together: (0.75 kg · 0 + 2.6 kg · 0.03) / 3.35 kg = 2.3 cm > 0.
  const CandidateOutcome outside = evaluator.Evaluate(At(0.03, 0.0, 0.075));
  EXPECT_FALSE(outside.valid);
  EXPECT_EQ(outside.rejection, Rejection::kComOutsideSupportBelow) << ToString(outside.rejection);
  // At x = -3 cm the combined CoM is over the support, and it is accepted.
  const CandidateOutcome inside = evaluator.Evaluate(At(-0.03, 0.0, 0.075));
  EXPECT_TRUE(inside.valid) << ToString(inside.rejection);

  // A light box hanging over the edge of the base: its own CoM is beyond
  // what supports it, and it is refused (it tips onto the ground).
  BoxStack f;
  PoseEvaluator light(f.context, f.stack, 1);
  const CandidateOutcome over = light.Evaluate(At(0.065, 0.0, 0.075));
  EXPECT_FALSE(over.valid) << ToString(over.rejection);
}

TEST(PoseSearch, EvaluationLeavesNoTrace) {
  BoxStack f;
  PoseEvaluator evaluator(f.context, f.stack, 1);
  const CandidateOutcome a = evaluator.Evaluate(At(0.005, 0.003, 0.08));
  evaluator.Evaluate(At(0.03, -0.01, 0.09));  // something else in between
  const CandidateOutcome b = evaluator.Evaluate(At(0.005, 0.003, 0.08));
  EXPECT_TRUE(a.mesh_pose.matrix() == b.mesh_pose.matrix());
  EXPECT_EQ(a.cost.total, b.cost.total);
  EXPECT_EQ(a.simulation_steps, b.simulation_steps);
}

TEST(PoseSearch, FirstStoneLandsOnTheGroundOnItsFlatSide) {
  const stones::Stone slab = testing::MakeBoxStone("slab", {0.14, 0.1, 0.04});
  const PlanningContext context({&slab}, PlannerParameters::Default());
  const PlacementSearchResult result =
      SearchNextPlacement(context, StackState{}, {0}, testing::Step(0, 3, 1));
  ASSERT_TRUE(result.found);
  EXPECT_NEAR(result.best.support.area, 0.14 * 0.1, 0.05 * 0.14 * 0.1);
  EXPECT_NEAR(result.best.center_of_mass.z(), 0.02, 0.003);
}

TEST(PoseSearch, OneAndTwoThreadsGiveIdenticalResults) {
  BoxStack f;
  const stones::Stone other = testing::MakeBoxStone("other", {0.1, 0.07, 0.05});
  const PlanningContext context({&f.base, &f.top, &f.ball, &other}, PlannerParameters::Default());
  const PlacementSearchResult one =
      SearchNextPlacement(context, f.stack, {1, 2, 3}, testing::Step(1, 42, 1));
  const PlacementSearchResult two =
      SearchNextPlacement(context, f.stack, {1, 2, 3}, testing::Step(1, 42, 2));
  ASSERT_TRUE(one.found);
  ASSERT_EQ(one.candidates.size(), two.candidates.size());
  for (size_t i = 0; i < one.candidates.size(); ++i) {
    EXPECT_TRUE(one.candidates[i].mesh_pose.matrix() == two.candidates[i].mesh_pose.matrix());
    EXPECT_EQ(one.candidates[i].cost.total, two.candidates[i].cost.total);
    EXPECT_EQ(one.candidates[i].rejection, two.candidates[i].rejection);
  }
  EXPECT_EQ(one.best.stone_index, two.best.stone_index);
  EXPECT_EQ(one.best.restart, two.best.restart);
  EXPECT_EQ(one.simulation_steps, two.simulation_steps);
}

}  // namespace
}  // namespace cairn::planning

namespace cairn::planning {
namespace {

std::vector<Eigen::Vector3d> Transformed(const std::vector<Eigen::Vector3d>& points,
                                         const Eigen::Isometry3d& pose) {
  std::vector<Eigen::Vector3d> out;
  for (const auto& p : points) out.push_back(pose * p);
  return out;
}

TEST(TopPlateau, BoxTopIsItsUpperFaceAndAPyramidHasNone) {
  const geometry::TriangleMesh box = geometry::MakeBox({0.10, 0.06, 0.04});
  const geometry::SupportPolygon top =
      geometry::ComputeTopPlateau(box.vertices, 0.004, 0.35, 0.002);
  EXPECT_NEAR(top.area, 0.10 * 0.06, 1e-9);
  EXPECT_NEAR(top.normal.z(), 1.0, 1e-9);
  EXPECT_NEAR(top.centroid.z(), 0.02, 1e-9);

  // A square pyramid: a point on top, no plateau for the next stone.
  const std::vector<Eigen::Vector3d> pyramid{
      {-0.05, -0.05, 0}, {0.05, -0.05, 0}, {0.05, 0.05, 0}, {-0.05, 0.05, 0}, {0, 0, 0.08}};
  EXPECT_EQ(geometry::ComputeTopPlateau(pyramid, 0.004, 0.35, 0.002).area, 0.0);

  // The box tilted by 15° about x: the plateau is still its upper face, with
  // its tilt.
  Eigen::Isometry3d tilt = Eigen::Isometry3d::Identity();
  tilt.linear() =
      Eigen::AngleAxisd(15.0 * M_PI / 180.0, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const geometry::SupportPolygon tilted =
      geometry::ComputeTopPlateau(Transformed(box.vertices, tilt), 0.004, 0.35, 0.002);
  EXPECT_NEAR(tilted.area, 0.10 * 0.06, 1e-9);
  EXPECT_NEAR(std::acos(tilted.normal.z()) * 180.0 / M_PI, 15.0, 1e-6);
}

TEST(PlanningContext, RestingOrientationsOfABoxLieOnItsFacesLowestFirst) {
  stones::Stone box = testing::MakeBoxStone("box", {0.12, 0.08, 0.04});
  PlannerParameters parameters;
  parameters.rest_orientations = 6;
  const PlanningContext context({&box}, parameters);
  const std::vector<Eigen::Matrix3d>& rests = context.resting_rotations(0);
  // Six faces: each rest puts one of the body's principal axes vertical.
  ASSERT_EQ(rests.size(), 6u);
  const Eigen::Matrix3d mesh_from_body = context.model(0)->mesh_from_body().rotation();
  std::vector<double> heights;
  for (const Eigen::Matrix3d& rest : rests) {
    // The box's extent along the world vertical in this rest.
    const Eigen::Vector3d up_in_mesh = mesh_from_body * rest.transpose() * Eigen::Vector3d::UnitZ();
    double largest = 0.0;
    int axis = 0;
    for (int k = 0; k < 3; ++k) {
      if (std::abs(up_in_mesh[k]) > largest) largest = std::abs(up_in_mesh[k]), axis = k;
    }
    EXPECT_GT(largest, 0.999);  // lying flat on a face
    heights.push_back(Eigen::Vector3d(0.12, 0.08, 0.04)[axis]);
  }
  // Lowest centre of mass first: the two rests on the broad 12 x 8 cm faces.
  EXPECT_DOUBLE_EQ(heights[0], 0.04);
  EXPECT_DOUBLE_EQ(heights[1], 0.04);
  EXPECT_DOUBLE_EQ(heights[5], 0.12);
  // Fewer when asked: the paper's single "as detected" orientation.
  parameters.rest_orientations = 1;
  EXPECT_EQ(PlanningContext({&box}, parameters).resting_rotations(0).size(), 1u);
}

}  // namespace
}  // namespace cairn::planning
