// The digital twin: pose noise, the reality world, simulated placement, and
// the closed loop — above all that the planner plans on the measured stack.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <memory>
#include <set>
#include <stdexcept>

#include "engine/core/error.h"
#include "engine/execution/measurement.h"
#include "engine/execution/pose_noise.h"
#include "engine/execution/reality_world.h"
#include "engine/execution/twin_loop.h"
#include "engine/stones/stone_library.h"
#include "tests/execution/test_cell.h"

namespace cairn::execution {
namespace {

constexpr double kDeg = M_PI / 180.0;

using testing::FastSettings;
using testing::Slabs;

TEST(PoseNoise, ParsesUnitsAndFormatsBack) {
  const PoseNoise noise = ParsePoseNoise("pos=2mm,rot=1deg");
  EXPECT_DOUBLE_EQ(noise.position_sigma, 0.002);
  EXPECT_DOUBLE_EQ(noise.rotation_sigma, 1.0 * kDeg);
  EXPECT_EQ(FormatPoseNoise(noise), "pos=2mm,rot=1deg");
  EXPECT_DOUBLE_EQ(ParsePoseNoise("pos=0.5cm").position_sigma, 0.005);
  EXPECT_DOUBLE_EQ(ParsePoseNoise("rot=0.1rad").rotation_sigma, 0.1);
  EXPECT_TRUE(ParsePoseNoise("none").IsZero());
  EXPECT_THROW(ParsePoseNoise("pos=2"), InputError);       // no unit
  EXPECT_THROW(ParsePoseNoise("pos=-2mm"), InputError);    // negative
  EXPECT_THROW(ParsePoseNoise("angle=1deg"), InputError);  // unknown key
  EXPECT_THROW(ParsePoseNoise("pos=abc mm"), InputError);  // not a number
}

TEST(PoseNoise, PerturbationHasTheRequestedSpreadAndIsSeeded) {
  const PoseNoise noise{0.002, 1.0 * kDeg};
  planning::CandidateRandom random(42);
  double sum_sq = 0.0, angle_sum = 0.0;
  const int samples = 4000;
  for (int i = 0; i < samples; ++i) {
    const Eigen::Isometry3d p = PerturbPose(Eigen::Isometry3d::Identity(), noise, random);
    sum_sq += p.translation().squaredNorm();
    angle_sum += RotationDifference(p, Eigen::Isometry3d::Identity());
  }
  // Per-axis σ: E|d|² = 3σ²; the angle is Maxwell with mean 2σ√(2/π).
  EXPECT_NEAR(std::sqrt(sum_sq / samples / 3.0), 0.002, 0.0001);
  EXPECT_NEAR(angle_sum / samples, 2.0 * kDeg * std::sqrt(2.0 / M_PI), 0.05 * kDeg);
  planning::CandidateRandom a(7), b(7);
  EXPECT_TRUE(PerturbPose(Eigen::Isometry3d::Identity(), noise, a)
                  .isApprox(PerturbPose(Eigen::Isometry3d::Identity(), noise, b)));
  planning::CandidateRandom untouched(7);
  EXPECT_TRUE(PerturbPose(Eigen::Isometry3d::Identity(), PoseNoise{}, untouched)
                  .isApprox(Eigen::Isometry3d::Identity()));
}

TEST(ModelMismatch, ParsesSpreadsAndRefusesNonsense) {
  const ModelMismatch m = ParseModelMismatch("friction=0.2,mass=0.05");
  EXPECT_DOUBLE_EQ(m.friction_spread, 0.2);
  EXPECT_DOUBLE_EQ(m.mass_spread, 0.05);
  EXPECT_TRUE(ParseModelMismatch("none").IsZero());
  EXPECT_THROW(ParseModelMismatch("friction=2"), InputError);
  EXPECT_THROW(ParseModelMismatch("colour=0.1"), InputError);
}

TEST(RealityWorld, StonesRestOnTheTableAwayFromTheSiteWithTheirMismatch) {
  const Slabs slabs;
  RealityOptions options;
  options.mismatch = ModelMismatch{0.2, 0.1};
  options.seed = 3;
  const planning::PlannerParameters model = planning::PlannerParameters::Default();
  RealityWorld reality(slabs.all(), model, options);
  ASSERT_EQ(reality.stone_count(), 3);
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d com = reality.TrueCenterOfMass(i);
    // Lying flat on the table: the CoM at half the thinnest extent.
    const double half_thickness = 0.5 * reality.stone(i).mesh.Bounds().sizes().minCoeff();
    EXPECT_NEAR(com.z(), half_thickness, 0.002) << reality.stone(i).id;
    EXPECT_GT(com.head<2>().norm(), 0.2) << "stone " << i << " lies on the stacking site";
    EXPECT_NEAR(reality.mass(i) / reality.stone(i).mass.mass, 1.0, 0.1 + 1e-12);
    EXPECT_NEAR(reality.friction(i) / model.friction, 1.0, 0.2 + 1e-12);
    EXPECT_EQ(reality.Touching(i), std::vector<int>{physics::kGround});
  }
  EXPECT_NE(reality.mass(0) / reality.stone(0).mass.mass, 1.0);  // perturbed at all
  EXPECT_LT(reality.KineticEnergy(), 1e-4);
}

// The placement checks below, in the reality of `engine`.
void ExpectPlacementSettlesAndImpactStops(physics::Engine engine) {
  const Slabs slabs;
  const planning::PlannerParameters model = planning::PlannerParameters::Default();
  RealityOptions options;
  options.settle_time = 1.5;
  options.engine = engine;
  RealityWorld reality(slabs.all(), model, options);
  PlacementSettings settings;
  settings.settle_time = 1.0;
  planning::CandidateRandom random(1);

  // The large slab flat on the site: reached exactly, nothing sensed early.
  Eigen::Isometry3d on_site = Eigen::Isometry3d::Identity();
  on_site.translation() = Eigen::Vector3d(0, 0, 0.025);
  const PlacementExecution first = reality.Place(0, on_site, settings, PoseNoise{}, random);
  EXPECT_LT(PositionDifference(reality.TrueMeshPose(0), on_site), 0.003);
  EXPECT_LT(RotationDifference(reality.TrueMeshPose(0), on_site), 1.0 * kDeg);
  EXPECT_GT(first.robot_time, settings.grasp_time);

  // A target 2 cm inside the large slab: the F/T check must stop the descent
  // on contact, above the commanded pose, and the stack must not be rammed.
  Eigen::Isometry3d inside = Eigen::Isometry3d::Identity();
  inside.translation() = Eigen::Vector3d(0, 0, 0.05 + 0.0225 - 0.02);
  const PlacementExecution second = reality.Place(1, inside, settings, PoseNoise{}, random);
  EXPECT_TRUE(second.impact_detected);
  EXPECT_GT(second.peak_contact_force, settings.impact_force);
  EXPECT_GT(second.stopped_above_commanded, 0.015);
  EXPECT_LT(PositionDifference(reality.TrueMeshPose(0), on_site), 0.003);
  EXPECT_EQ(reality.Touching(1), std::vector<int>{0});  // resting on the slab below
  EXPECT_EQ(reality.engine(), engine);
}

TEST(RealityWorld, PlacementSettlesOnTheTargetAndTheImpactCheckStopsADescentIntoTheStack) {
  ExpectPlacementSettlesAndImpactStops(physics::Engine::kBullet);
}

// Reality in an engine the planner never searched in (issue 16): the same
// robot, the same checks.
TEST(RealityWorld, InMujocoThePlacementAndTheImpactCheckBehaveTheSame) {
  ExpectPlacementSettlesAndImpactStops(physics::Engine::kMujoco);
}

// A robot part (a 4 cm cube, like a fingertip) swept through the large slab
// in `engine`: it pushes the slab, is not pushed back, is no stone.
void ExpectRobotPartsPushStonesAndAreNoStones(physics::Engine engine) {
  const Slabs slabs;
  RealityOptions options;
  options.settle_time = 1.5;
  options.engine = engine;
  RealityWorld reality(slabs.all(), planning::PlannerParameters::Default(), options);
  const double top_before = reality.TopHeight();
  const Eigen::Isometry3d slab = reality.TrueMeshPose(0);
  const Eigen::Vector3d start = slab.translation() + Eigen::Vector3d(-0.20, 0.0, 0.0);
  auto at = [](const Eigen::Vector3d& where) {
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.translation() = where;
    return pose;
  };
  std::vector<Eigen::Vector3d> cube;
  for (int corner = 0; corner < 8; ++corner) {
    cube.emplace_back((corner & 1) ? 0.02 : -0.02, (corner & 2) ? 0.02 : -0.02,
                      (corner & 4) ? 0.02 : -0.02);
  }
  EXPECT_THROW(reality.AddRobotParts({{"finger", {cube[0], cube[1]}}}, {at(start)}),
               std::invalid_argument);
  // High above the table, the part leaves the stones' top height alone.
  reality.AddRobotParts({{"finger", cube}}, {at(start + Eigen::Vector3d(0, 0, 1.0))});
  ASSERT_EQ(reality.robot_part_count(), 1);
  ASSERT_EQ(reality.stone_count(), static_cast<int>(slabs.all().size()));
  EXPECT_DOUBLE_EQ(reality.TopHeight(), top_before);
  EXPECT_THROW(reality.PoseRobotParts({}), std::invalid_argument);
  EXPECT_THROW(reality.RobotPartPose(1), std::out_of_range);

  // Swept 30 cm along +x at 0.25 m/s through the slab's middle, 1 cm above
  // the table: the slab is pushed along; with no stop force it goes on.
  std::vector<RobotStep> sweep;
  const int steps = static_cast<int>(std::lround(0.30 / 0.25 / reality.time_step()));
  for (int s = 1; s <= steps; ++s) {
    sweep.push_back({{at(start + Eigen::Vector3d(0.30 * s / steps, 0.0, 0.0))}, std::nullopt});
  }
  const RobotSweep pushed = reality.SweepRobot(sweep, 1e9);
  EXPECT_EQ(pushed.steps, steps);
  EXPECT_FALSE(pushed.stopped);
  EXPECT_GT(pushed.peak_force, 0.0);
  EXPECT_EQ(pushed.part, "finger");
  EXPECT_EQ(pushed.stone, 0);
  EXPECT_GT(reality.TrueMeshPose(0).translation().x() - slab.translation().x(), 0.05);
  EXPECT_TRUE(reality.RobotPartPose(0).isApprox(sweep.back().parts[0], 1e-9));
  for (int other : reality.Touching(0)) EXPECT_LT(other, reality.stone_count());  // no finger

  // A stop force it passes ends the sweep at the step that passed it.
  std::vector<RobotStep> back;
  for (int s = 1; s <= steps; ++s) {
    back.push_back(
        {{at(sweep.back().parts[0].translation() + Eigen::Vector3d(0.30 * s / steps, 0.0, 0.0))},
         std::nullopt});
  }
  const RobotSweep stopped = reality.SweepRobot(back, 1.0);
  EXPECT_TRUE(stopped.stopped);
  EXPECT_LT(stopped.steps, steps);
  EXPECT_GT(stopped.peak_force, 1.0);
  // The parts are saved with the world.
  EXPECT_EQ(reality.SaveState().bodies.size(), slabs.all().size() + 1);
}

TEST(RealityWorld, RobotPartsPushStonesAndAreNoStones) {
  ExpectRobotPartsPushStonesAndAreNoStones(physics::Engine::kBullet);
}

TEST(RealityWorld, InMujocoRobotPartsPushStonesToo) {
  ExpectRobotPartsPushStonesAndAreNoStones(physics::Engine::kMujoco);
}

TEST(Protocol, SubsetsAlternateAndFollowTheSeed) {
  const auto runs = ProtocolSubsets(6, 4, 11, 5);
  ASSERT_EQ(runs.size(), 11u);
  std::set<std::vector<int>> distinct(runs.begin(), runs.end());
  EXPECT_EQ(distinct.size(), 11u);  // 15 subsets exist: no repeat within 11 runs
  for (const auto& subset : runs) {
    EXPECT_EQ(subset.size(), 4u);
    EXPECT_TRUE(std::is_sorted(subset.begin(), subset.end()));
    EXPECT_GE(subset.front(), 0);
    EXPECT_LT(subset.back(), 6);
  }
  EXPECT_EQ(ProtocolSubsets(6, 4, 11, 5), runs);
  EXPECT_NE(ProtocolSubsets(6, 4, 11, 6), runs);
  EXPECT_EQ(ProtocolSubsets(6, 4, 16, 5)[15], runs[0]);  // then the order repeats
  EXPECT_THROW(ProtocolSubsets(3, 4, 1, 1), InputError);
  const auto pool = DrawPool(66, 6, 1);
  EXPECT_EQ(std::set<int>(pool.begin(), pool.end()).size(), 6u);
  EXPECT_EQ(DrawPool(66, 6, 1), pool);
}

// Runs run 0 (seed 11) once more with a fresh sensor of the same noise and
// expects the same stones, targets, true poses and costs.
void ExpectSameRunAgain(const Slabs& slabs, const TwinSettings& settings, const RunRecord& run) {
  TruthMeasurement same_sensor(PoseNoise{0.001, 0.5 * kDeg});
  const RunRecord again = RunTwin(slabs.all(), settings, same_sensor, 0, 11);
  ASSERT_EQ(again.steps.size(), run.steps.size());
  for (size_t k = 0; k < run.steps.size(); ++k) {
    EXPECT_EQ(again.steps[k].stone_id, run.steps[k].stone_id);
    EXPECT_TRUE(again.steps[k].target.isApprox(run.steps[k].target, 1e-12));
    EXPECT_TRUE(again.steps[k].true_pose.isApprox(run.steps[k].true_pose, 1e-12));
    EXPECT_EQ(again.steps[k].cost.total, run.steps[k].cost.total);
  }
}

TEST(TwinLoop, StacksTheSlabsWithTruthMeasurementAndIsReproducible) {
  const Slabs slabs;
  const TwinSettings settings = FastSettings(3);
  TruthMeasurement sensor(PoseNoise{0.001, 0.5 * kDeg});
  int progress_calls = 0;
  TwinObservers observers;
  observers.progress = [&](const RunRecord&) { ++progress_calls; };
  const RunRecord run = RunTwin(slabs.all(), settings, sensor, 0, 11, observers);
  EXPECT_TRUE(run.finished);
  EXPECT_EQ(run.outcome, "complete") << run.outcome;
  EXPECT_EQ(run.stacked, 3);
  ASSERT_EQ(run.steps.size(), 3u);
  std::set<std::string> used;
  for (const StepRecord& step : run.steps) {
    EXPECT_TRUE(step.planned);
    EXPECT_TRUE(step.success) << step.failure;
    EXPECT_GT(step.cost.total, 0.0);
    EXPECT_GT(step.times.pose_search, 0.0);
    EXPECT_LT(step.measurement_position_error, 0.01);
    used.insert(step.stone_id);
  }
  EXPECT_EQ(used.size(), 3u);
  EXPECT_EQ(run.stack.size(), 3u);
  EXPECT_GE(progress_calls, 3);
  // Each stone sits higher than the one before: a tower, not a heap.
  for (size_t k = 1; k < run.steps.size(); ++k) {
    EXPECT_GT(run.steps[k].true_pose.translation().z(),
              run.steps[k - 1].true_pose.translation().z() + 0.02);
  }

  ExpectSameRunAgain(slabs, settings, run);
}

TEST(TwinLoop, StacksTheSlabsWhenRealityIsMujoco) {
  const Slabs slabs;
  TwinSettings settings = FastSettings(3);
  settings.reality.engine = physics::Engine::kMujoco;
  TruthMeasurement sensor(PoseNoise{0.001, 0.5 * kDeg});
  const RunRecord run = RunTwin(slabs.all(), settings, sensor, 0, 11, {});
  EXPECT_EQ(run.outcome, "complete") << run.outcome;
  EXPECT_EQ(run.stacked, 3);
  ExpectSameRunAgain(slabs, settings, run);
}

// A sensor that knows the slabs' poses but has no model of one of them: it
// "estimates" that one as its true shape in a frame of its own (offset and
// turned from the mesh file's), as an estimate's frame is. The planner plans
// the stone in that frame; the gripper must carry the true stone rigidly
// from where the frame was seen, or it lands centimetres off its target.
class EstimatingSensor : public SceneMeasurement {
 public:
  EstimatingSensor(const stones::Stone& unscanned, int index, const Eigen::Isometry3d& frame)
      : truth_(PoseNoise{}), index_(index), frame_(frame) {
    geometry::TriangleMesh mesh = unscanned.mesh;
    for (Eigen::Vector3d& v : mesh.vertices) v = frame_ * v;  // vertices in the estimate's frame
    estimate_ = std::make_shared<stones::Stone>(
        stones::BuildStone(unscanned.id, "test estimate", mesh, stones::ImportOptions{}));
    estimate_->estimate = stones::StoneEstimate{"test", 0.0, 1.0, "test"};
  }
  std::string name() const override { return "estimating"; }
  std::vector<EstimatedStone> Survey(const RealityWorld& reality, std::uint64_t) override {
    return {EstimatedStone{index_, estimate_, reality.TrueMeshPose(index_) * frame_.inverse()}};
  }
  MeasuredScene Measure(const RealityWorld& reality, const std::vector<Eigen::Isometry3d>& priors,
                        std::uint64_t seed) override {
    MeasuredScene scene = truth_.Measure(reality, priors, seed);
    auto& stone = scene.stones[static_cast<size_t>(index_)];
    stone.mesh_pose = stone.mesh_pose * frame_.inverse();  // the estimate's frame, world
    return scene;
  }

 private:
  TruthMeasurement truth_;
  int index_;
  Eigen::Isometry3d frame_;
  std::shared_ptr<stones::Stone> estimate_;
};

TEST(TwinLoop, AnEstimatedStoneIsPlannedInItsOwnFrameAndPlacedOnTarget) {
  const Slabs slabs;
  const TwinSettings settings = FastSettings(3);
  Eigen::Isometry3d frame = Eigen::Isometry3d::Identity();
  frame.rotate(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()));
  frame.translation() = Eigen::Vector3d(0.03, -0.02, 0.01);
  EstimatingSensor sensor(slabs.medium, 1, frame);
  const RunRecord run = RunTwin(slabs.all(), settings, sensor, 0, 11, {});
  EXPECT_EQ(run.outcome, "complete") << run.outcome;
  ASSERT_EQ(run.estimated.size(), 1u);
  EXPECT_EQ(run.estimated[0].id, "medium");
  EXPECT_NEAR(run.estimated[0].volume, run.estimated[0].true_volume, 1e-9);
  for (const StepRecord& step : run.steps) {
    if (step.stone_id != "medium") continue;
    EXPECT_TRUE(step.success) << step.failure;
    EXPECT_LT(step.placed_displacement, 0.005);
    // The plan's target is the estimate's frame; the true stone sits at
    // the same place in its mesh file's frame.
    EXPECT_LT((step.true_pose.translation() - (step.target * frame).translation()).norm(), 0.005);
  }
}

// Looking ahead, each step executes the first placement of a plan of the
// whole remaining tower, searched on the measured stack; the slabs still
// stack, and the choice is reproducible.
TEST(TwinLoop, LookAheadExecutesThePlansFirstPlacement) {
  const Slabs slabs;
  TwinSettings settings = FastSettings(3);
  settings.follow_plan = false;
  settings.lookahead = true;
  TruthMeasurement sensor(PoseNoise{0.001, 0.5 * kDeg});
  const RunRecord run = RunTwin(slabs.all(), settings, sensor, 0, 11);
  EXPECT_EQ(run.outcome, "complete") << run.outcome;
  EXPECT_EQ(run.stacked, 3);
  // Heaviest first (mass term), as the whole plan orders them.
  ASSERT_EQ(run.steps.size(), 3u);
  EXPECT_EQ(run.steps[0].stone_id, "large");
  ExpectSameRunAgain(slabs, settings, run);
}

// Following the plan, the tower is planned once at the first step; the
// later steps take the plan's placements, re-anchored on the measured stone
// below, without searching again.
TEST(TwinLoop, FollowingThePlanPlansOnceAndReanchorsOnTheMeasuredStack) {
  const Slabs slabs;
  TwinSettings settings = FastSettings(3);
  settings.follow_plan = true;
  TruthMeasurement sensor(PoseNoise{0.001, 0.5 * kDeg});
  const RunRecord run = RunTwin(slabs.all(), settings, sensor, 0, 11);
  EXPECT_EQ(run.outcome, "complete") << run.outcome;
  ASSERT_EQ(run.steps.size(), 3u);
  EXPECT_TRUE(run.steps[0].replanned);
  EXPECT_FALSE(run.steps[0].followed_plan);
  for (size_t k = 1; k < 3; ++k) {
    SCOPED_TRACE(k);
    EXPECT_TRUE(run.steps[k].followed_plan);
    EXPECT_FALSE(run.steps[k].replanned);
    EXPECT_EQ(run.steps[k].search_rounds, 0);
    EXPECT_TRUE(run.steps[k].verified);
  }
  ExpectSameRunAgain(slabs, settings, run);

  // Re-anchored: a known error in the measurement of the first stone moves
  // the plan's second placement by exactly that error.
  TruthMeasurement exact(PoseNoise{});
  const RunRecord clean = RunTwin(slabs.all(), settings, exact, 0, 21);
  ASSERT_GE(clean.steps.size(), 2u);
  const Eigen::Vector3d offset(0.004, -0.003, 0.0);
  OffsetMeasurement biased(std::make_unique<TruthMeasurement>(PoseNoise{}),
                           {{clean.steps[0].stone_id, offset}});
  const RunRecord shifted = RunTwin(slabs.all(), settings, biased, 0, 21);
  ASSERT_GE(shifted.steps.size(), 2u);
  ASSERT_TRUE(shifted.steps[1].followed_plan);
  EXPECT_EQ(shifted.steps[1].stone_id, clean.steps[1].stone_id);
  const Eigen::Vector3d moved =
      shifted.steps[1].target.translation() - clean.steps[1].target.translation();
  EXPECT_LT((moved - offset).norm(), 1e-9) << "moved by " << moved.transpose();
  EXPECT_TRUE(shifted.steps[1].target.linear().isApprox(clean.steps[1].target.linear(), 1e-12));
}

// The planner must plan on what was measured, not on reality: a known error
// injected into the measurement of the first stone must appear, exactly, in
// the stack the planner receives and, as a shift, in its next target pose —
// while reality stays as it was.
TEST(TwinLoop, PlannerUsesTheMeasuredPoseNotTheTruePose) {
  const Slabs slabs;
  const TwinSettings settings = FastSettings(2);
  auto record_inputs = [](std::map<int, planning::StackState>& into) {
    TwinObservers observers;
    observers.planner_input = [&into](int step, const planning::StackState& stack) {
      into[step] = stack;
    };
    return observers;
  };

  std::map<int, planning::StackState> clean_inputs;
  TruthMeasurement exact(PoseNoise{});
  const RunRecord clean = RunTwin(slabs.all(), settings, exact, 0, 21, record_inputs(clean_inputs));
  ASSERT_GE(clean.steps.size(), 2u);
  ASSERT_TRUE(clean.steps[0].success);
  const std::string first_id = clean.steps[0].stone_id;

  // Horizontal: the measured base still lies on the (flat) table, so the
  // planner's whole problem is the clean one translated.
  const Eigen::Vector3d offset(0.012, -0.006, 0.0);
  std::map<int, planning::StackState> offset_inputs;
  OffsetMeasurement biased(std::make_unique<TruthMeasurement>(PoseNoise{}), {{first_id, offset}});
  const RunRecord shifted =
      RunTwin(slabs.all(), settings, biased, 0, 21, record_inputs(offset_inputs));
  ASSERT_GE(shifted.steps.size(), 2u);
  ASSERT_EQ(shifted.steps[0].stone_id, first_id);

  // Reality is the same in both runs up to the first measurement.
  EXPECT_TRUE(shifted.steps[0].true_pose.isApprox(clean.steps[0].true_pose, 1e-12));
  // The planner's stack at step 1 is the measured pose: truth + offset.
  ASSERT_EQ(offset_inputs.at(1).stones.size(), 1u);
  const Eigen::Isometry3d planner_saw = offset_inputs.at(1).stones[0].mesh_pose;
  const Eigen::Isometry3d truth = shifted.steps[0].true_pose;
  EXPECT_LT((planner_saw.translation() - (truth.translation() + offset)).norm(), 1e-12);
  EXPECT_TRUE(planner_saw.linear().isApprox(truth.linear(), 1e-12));
  EXPECT_LT((clean_inputs.at(1).stones[0].mesh_pose.translation() - truth.translation()).norm(),
            1e-12);
  // Its support polygon moved with it.
  EXPECT_LT((offset_inputs.at(1).stones[0].support.centroid -
             clean_inputs.at(1).stones[0].support.centroid - offset)
                .norm(),
            1e-9);
  // And the next plan follows: the whole search is translated by the offset.
  ASSERT_TRUE(clean.steps[1].planned);
  ASSERT_TRUE(shifted.steps[1].planned);
  EXPECT_EQ(shifted.steps[1].stone_id, clean.steps[1].stone_id);
  const Eigen::Vector3d moved =
      shifted.steps[1].target.translation() - clean.steps[1].target.translation();
  EXPECT_LT((moved - offset).norm(), 0.002) << "next target moved by " << moved.transpose();
}

// A sensor that breaks down after the first placement.
class FailingMeasurement : public SceneMeasurement {
 public:
  std::string name() const override { return "failing"; }
  MeasuredScene Measure(const RealityWorld& reality, const std::vector<Eigen::Isometry3d>& priors,
                        std::uint64_t seed) override {
    if (++calls_ > 2) throw std::runtime_error("camera disconnected");
    return truth_.Measure(reality, priors, seed);
  }

 private:
  TruthMeasurement truth_{PoseNoise{}};
  int calls_ = 0;
};

TEST(TwinLoop, ASensorFailureEndsTheRunWithARecordInsteadOfThrowing) {
  const Slabs slabs;
  FailingMeasurement sensor;
  RunRecord last_progress;
  TwinObservers observers;
  observers.progress = [&](const RunRecord& r) { last_progress = r; };
  const RunRecord run = RunTwin(slabs.all(), FastSettings(3), sensor, 0, 5, observers);
  EXPECT_TRUE(run.finished);
  EXPECT_EQ(run.outcome, "error: camera disconnected");
  EXPECT_EQ(run.stacked, 1);
  EXPECT_TRUE(last_progress.finished);  // the observer saw the final record
  EXPECT_EQ(run.final_true_poses.size(), 3u);
}

TEST(TwinLoop, RefusesImpossibleRequests) {
  const Slabs slabs;
  TruthMeasurement sensor(PoseNoise{});
  EXPECT_THROW(RunTwin(slabs.all(), FastSettings(4), sensor, 0, 1), InputError);
  EXPECT_THROW(RunTwin(slabs.all(), FastSettings(0), sensor, 0, 1), InputError);
}

}  // namespace
}  // namespace cairn::execution
