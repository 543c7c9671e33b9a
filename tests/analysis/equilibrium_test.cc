// Rigid-block equilibrium and the lateral load factor on textbook cases with
// analytical answers (rigid boxes, horizontal or inclined interfaces), and
// once on a planned tower of scanned stones.
#include "engine/analysis/equilibrium.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "engine/core/error.h"
#include "engine/geometry/triangle_mesh.h"
#include "engine/planning/plan.h"
#include "engine/planning/tower_planner.h"
#include "engine/stones/stone_library.h"

namespace cairn::analysis {
namespace {

namespace fs = std::filesystem;

constexpr double kDensity = 2600.0;  // kg/m³, limestone
// The analytical load factors must hold to 2 % (issue 16's acceptance).
constexpr double kRelative = 0.02;

// A box of `size` (m) centred at `center`, turned by `rotation`.
RigidBlock Box(const std::string& name, const Eigen::Vector3d& size, const Eigen::Vector3d& center,
               const Eigen::Matrix3d& rotation = Eigen::Matrix3d::Identity()) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = rotation;
  pose.translation() = center;
  return RigidBlockFromMesh(name, geometry::MakeBox(size), pose, kDensity * size.prod(),
                            Eigen::Vector3d::Zero(), 0.6);
}

RigidBlock Fixed(RigidBlock block) {
  block.fixed = true;
  return block;
}

double LoadFactorAt(const EquilibriumResult& result, double azimuth_deg) {
  for (const auto& entry : result.load_factors) {
    if (std::abs(entry.azimuth * 180.0 / M_PI - azimuth_deg) < 1e-6) return entry.load_factor;
  }
  ADD_FAILURE() << "no load direction at " << azimuth_deg << " deg";
  return -1.0;
}

const ContactInterface* Between(const EquilibriumResult& result, int lower, int upper) {
  for (const auto& c : result.interfaces) {
    if (c.lower == lower && c.upper == upper) return &c;
  }
  return nullptr;
}

// Tall top block (10 x 10 x 30 cm) centred on a wide base (20 x 20 x 10 cm):
// the top tips first, at λ = half-width / CoM height = 5 / 15.
TEST(Equilibrium, BoxCentredOnBoxTipsAtHalfWidthOverComHeight) {
  BlockStructure structure;
  structure.blocks.push_back(Box("base", {0.2, 0.2, 0.1}, {0, 0, 0.05}));
  structure.blocks.push_back(Box("top", {0.1, 0.1, 0.3}, {0, 0, 0.25}));
  const EquilibriumResult result = AnalyzeEquilibrium(structure);
  ASSERT_TRUE(result.feasible) << result.lp_status;
  EXPECT_EQ(result.lp_status, "optimal");
  ASSERT_EQ(result.interfaces.size(), 2u);
  const ContactInterface* ground = Between(result, kGroundBlock, 0);
  const ContactInterface* top = Between(result, 0, 1);
  ASSERT_NE(ground, nullptr);
  ASSERT_NE(top, nullptr);
  EXPECT_NEAR(top->area, 0.01, 1e-9);
  EXPECT_NEAR(ground->area, 0.04, 1e-9);
  EXPECT_NEAR(top->normal.z(), 1.0, 1e-12);
  EXPECT_EQ(top->polygon.size(), 4u);
  EXPECT_NEAR(top->com_margin, 0.05, 1e-9);
  EXPECT_NEAR(ground->com_margin, 0.1, 1e-9);
  const double expected = 0.05 / 0.15;
  EXPECT_NEAR(result.min_load_factor, expected, kRelative * expected);
  EXPECT_NEAR(LoadFactorAt(result, 0), expected, kRelative * expected);
  EXPECT_NEAR(LoadFactorAt(result, 90), expected, kRelative * expected);
  EXPECT_NEAR(LoadFactorAt(result, 180), expected, kRelative * expected);
  // Towards a corner the edge is √2 farther along the ray.
  EXPECT_NEAR(LoadFactorAt(result, 45), std::sqrt(2.0) * expected, kRelative * expected);
  EXPECT_NEAR(result.tilt_angle, std::atan(result.min_load_factor), 1e-12);
  EXPECT_EQ(result.failing_block, -1);
  EXPECT_TRUE(result.failure.empty());
  // Each level: the top alone tips at 1/3; the base carries the top with it.
  EXPECT_NEAR(result.blocks[1].level_load_factor, expected, kRelative * expected);
  EXPECT_GE(result.blocks[0].level_load_factor, result.min_load_factor - 1e-9);
  EXPECT_TRUE(result.blocks[0].holds);
  EXPECT_TRUE(result.blocks[1].holds);
  EXPECT_EQ(result.blocks[1].supports, std::vector<int>{1});
}

// A 6 x 6 x 20 cm pillar under a 6 x 6 x 6 cm block: the top alone would
// slide before it tips (its ratio is 1), but the two together tip about the
// pillar's foot at 3 cm / 13 cm: the ground interface governs.
TEST(Equilibrium, NarrowPillarIsGovernedByTheGroundInterface) {
  BlockStructure structure;
  structure.blocks.push_back(Box("pillar", {0.06, 0.06, 0.2}, {0, 0, 0.1}));
  structure.blocks.push_back(Box("cap", {0.06, 0.06, 0.06}, {0, 0, 0.23}));
  const EquilibriumResult result = AnalyzeEquilibrium(structure);
  ASSERT_TRUE(result.feasible);
  // Combined CoM height: (0.2·0.1 + 0.06·0.23) / 0.26 m.
  const double height = (0.2 * 0.1 + 0.06 * 0.23) / 0.26;
  const double expected = 0.03 / height;
  EXPECT_NEAR(result.min_load_factor, expected, kRelative * expected);
  EXPECT_NEAR(result.blocks[0].level_load_factor, expected, kRelative * expected);
  EXPECT_GT(result.blocks[1].level_load_factor, 0.5);  // the cap alone: sliding
}

// A 16 cm lintel across the joint of two 12 cm blocks 2 mm apart (a wall's
// upper stone): neither interface alone holds its centre of mass (each
// margin about -1 mm), both together do; the block's margin is the one
// inside their common hull: 4 cm to its long edges.
TEST(Equilibrium, ALintelOnTwoBlocksHasTheMarginOfBothInterfaces) {
  BlockStructure structure;
  structure.blocks.push_back(Box("left", {0.12, 0.08, 0.05}, {-0.061, 0, 0.025}));
  structure.blocks.push_back(Box("right", {0.12, 0.08, 0.05}, {0.061, 0, 0.025}));
  structure.blocks.push_back(Box("lintel", {0.16, 0.08, 0.04}, {0, 0, 0.07}));
  const EquilibriumResult result = AnalyzeEquilibrium(structure);
  ASSERT_TRUE(result.feasible);
  ASSERT_NE(Between(result, 0, 2), nullptr);
  ASSERT_NE(Between(result, 1, 2), nullptr);
  EXPECT_NEAR(Between(result, 0, 2)->com_margin, -0.001, 1e-4);
  EXPECT_NEAR(Between(result, 1, 2)->com_margin, -0.001, 1e-4);
  ASSERT_EQ(result.blocks[2].supports.size(), 2u);
  EXPECT_NEAR(result.blocks[2].min_com_margin, 0.04, 1e-4);
}

// The top block's centre of mass 1 cm past the base's edge: not in
// equilibrium, and the report names the top block and its interface.
TEST(Equilibrium, ComPastTheEdgeIsInfeasibleAndNamesTheBlock) {
  BlockStructure structure;
  structure.blocks.push_back(Box("base", {0.2, 0.2, 0.1}, {0, 0, 0.05}));
  structure.blocks.push_back(Box("top", {0.1, 0.1, 0.1}, {0.11, 0, 0.15}));
  const EquilibriumResult result = AnalyzeEquilibrium(structure);
  EXPECT_FALSE(result.feasible);
  EXPECT_EQ(result.lp_status, "infeasible");
  EXPECT_EQ(result.failing_block, 1);
  ASSERT_GE(result.failing_interface, 0);
  const ContactInterface& failing =
      result.interfaces[static_cast<size_t>(result.failing_interface)];
  EXPECT_EQ(failing.lower, 0);
  EXPECT_EQ(failing.upper, 1);
  EXPECT_NEAR(failing.com_margin, -0.01, 1e-9);
  EXPECT_NEAR(failing.area, 0.04 * 0.1, 1e-9);
  EXPECT_EQ(result.failure,
            "block 'top' has its centre of mass 10.0 mm outside its support on 'base'");
  EXPECT_TRUE(result.blocks[0].holds == false);  // it carries the top
  EXPECT_FALSE(result.blocks[1].holds);
  EXPECT_EQ(result.min_load_factor, 0.0);
  for (const auto& entry : result.load_factors) EXPECT_EQ(entry.load_factor, 0.0);
}

// A tall top block overhanging a wide, low base's edge by 3 cm: towards the
// edge it tips at (distance of the CoM to the edge) / (CoM height) = 2/15,
// away from it at 5/15, and at 45° at the ray's distance to the edge.
TEST(Equilibrium, OffsetBoxTipsTowardsTheEdgeAtOffsetOverHeight) {
  BlockStructure structure;
  structure.blocks.push_back(Box("base", {0.3, 0.3, 0.05}, {0, 0, 0.025}));
  structure.blocks.push_back(Box("top", {0.1, 0.1, 0.3}, {0.13, 0, 0.2}));
  const EquilibriumResult result = AnalyzeEquilibrium(structure);
  ASSERT_TRUE(result.feasible);
  const ContactInterface* top = Between(result, 0, 1);
  ASSERT_NE(top, nullptr);
  EXPECT_NEAR(top->area, 0.07 * 0.1, 1e-9);
  EXPECT_NEAR(top->com_margin, 0.02, 1e-9);
  const double towards = 0.02 / 0.15;
  EXPECT_NEAR(LoadFactorAt(result, 0), towards, kRelative * towards);
  EXPECT_NEAR(LoadFactorAt(result, 180), 0.05 / 0.15, kRelative * 0.05 / 0.15);
  EXPECT_NEAR(LoadFactorAt(result, 90), 0.05 / 0.15, kRelative * 0.05 / 0.15);
  const double diagonal = 0.02 * std::sqrt(2.0) / 0.15;
  EXPECT_NEAR(LoadFactorAt(result, 45), diagonal, kRelative * diagonal);
  EXPECT_NEAR(result.min_load_factor, towards, kRelative * towards);
  EXPECT_NEAR(result.min_load_azimuth, 0.0, 1e-12);
  EXPECT_NEAR(result.min_load_direction.x(), 1.0, 1e-12);
}

// A wide flat box on the ground slides before it tips: λ = μ along an edge
// of the friction pyramid (8 facets from +x) and μ·cos(π/8) half-way
// between, the documented under-estimate of the linearised cone.
TEST(Equilibrium, FlatBoxSlidesAtTheFrictionPyramidsRadius) {
  BlockStructure structure;
  structure.blocks.push_back(Box("slab", {0.3, 0.3, 0.04}, {0, 0, 0.02}));
  const EquilibriumResult result = AnalyzeEquilibrium(structure);
  ASSERT_TRUE(result.feasible);
  EXPECT_NEAR(LoadFactorAt(result, 0), 0.6, 1e-6);
  EXPECT_NEAR(LoadFactorAt(result, 45), 0.6, 1e-6);
  EXPECT_NEAR(LoadFactorAt(result, 22.5), 0.6 * std::cos(M_PI / 8), 1e-6);
  EXPECT_NEAR(result.min_load_factor, 0.6 * std::cos(M_PI / 8), 1e-6);
  EXPECT_NEAR(result.median_load_factor, 0.5 * (0.6 + 0.6 * std::cos(M_PI / 8)), 1e-6);
}

// A 10 cm cube on a fixed slab inclined by `degrees` about y (μ = 0.6):
// it holds while tan θ < μ and slides beyond.
EquilibriumResult CubeOnIncline(double degrees) {
  const Eigen::Matrix3d tilt =
      Eigen::AngleAxisd(degrees * M_PI / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Vector3d slab_center(0, 0, 0.4);
  BlockStructure structure;
  structure.blocks.push_back(Fixed(Box("incline", {0.5, 0.5, 0.05}, slab_center, tilt)));
  structure.blocks.push_back(
      Box("cube", {0.1, 0.1, 0.1}, slab_center + tilt * Eigen::Vector3d(0, 0, 0.075), tilt));
  return AnalyzeEquilibrium(structure);
}

TEST(Equilibrium, CubeHoldsOnA15DegreeInclineWithFriction06) {
  const EquilibriumResult result = CubeOnIncline(15.0);
  ASSERT_TRUE(result.feasible) << result.lp_status;
  ASSERT_EQ(result.interfaces.size(), 1u);
  EXPECT_NEAR(result.interfaces[0].normal.z(), std::cos(15.0 * M_PI / 180.0), 1e-9);
  EXPECT_NEAR(result.interfaces[0].area, 0.01, 1e-9);
  // The slope falls towards +x. Pushed down it, the cube slides once the
  // load's angle from the normal passes the friction angle φ = atan μ:
  // λ = tan(φ − θ); pushed up it, λ = tan(φ + θ) (it would tip only at
  // tan(45° + θ)). Both directions lie on edges of the friction pyramid.
  const double phi = std::atan(0.6);
  const double theta = 15.0 * M_PI / 180.0;
  EXPECT_NEAR(LoadFactorAt(result, 0), std::tan(phi - theta), kRelative * std::tan(phi - theta));
  EXPECT_NEAR(LoadFactorAt(result, 180), std::tan(phi + theta), kRelative * std::tan(phi + theta));
  // Between the pyramid's edges the linearised cone holds less.
  EXPECT_LE(result.min_load_factor, LoadFactorAt(result, 0) + 1e-9);
  EXPECT_GT(result.min_load_factor, 0.0);
}

TEST(Equilibrium, CubeSlidesOnA40DegreeIncline) {
  const EquilibriumResult result = CubeOnIncline(40.0);
  EXPECT_FALSE(result.feasible);
  EXPECT_EQ(result.failing_block, 1);
  EXPECT_EQ(result.failure, "block 'cube' cannot be held by compression and friction on 'incline'");
  // The centre of mass is well inside: it is friction, not balance.
  EXPECT_GT(result.interfaces[0].com_margin, 0.0);
}

// Two 20 x 10 x 5 cm blocks corbelled off a fixed table's edge (x = 0): the
// lower overhangs by `overhang`, the upper overhangs the lower by 8 cm.
// Together their CoM is at overhang − 6 cm, 5 cm above the table.
BlockStructure Corbel(double overhang) {
  BlockStructure structure;
  structure.blocks.push_back(Fixed(Box("table", {0.4, 0.2, 0.1}, {-0.2, 0, 0.05})));
  const double lower_x = overhang - 0.1;
  structure.blocks.push_back(Box("lower", {0.2, 0.1, 0.05}, {lower_x, 0, 0.125}));
  structure.blocks.push_back(Box("upper", {0.2, 0.1, 0.05}, {lower_x + 0.08, 0, 0.175}));
  return structure;
}

TEST(Equilibrium, CorbelTipsAboutTheTableEdgeAtItsCombinedComOffset) {
  const EquilibriumResult result = AnalyzeEquilibrium(Corbel(0.04));
  ASSERT_TRUE(result.feasible);
  const ContactInterface* table = Between(result, 0, 1);
  ASSERT_NE(table, nullptr);
  EXPECT_NEAR(table->com_margin, 0.02, 1e-9);  // combined CoM 2 cm inside the edge
  EXPECT_NEAR(table->area, 0.16 * 0.1, 1e-9);
  const ContactInterface* upper = Between(result, 1, 2);
  ASSERT_NE(upper, nullptr);
  EXPECT_NEAR(upper->com_margin, 0.02, 1e-9);
  const double expected = 0.02 / 0.05;
  EXPECT_NEAR(LoadFactorAt(result, 0), expected, kRelative * expected);
  EXPECT_NEAR(result.min_load_factor, expected, kRelative * expected);
  EXPECT_EQ(result.blocks[0].level_load_factor != result.blocks[0].level_load_factor, true)
      << "a fixed block has no level load factor";
}

TEST(Equilibrium, CorbelPastItsLimitNamesTheLowerBlock) {
  const EquilibriumResult result = AnalyzeEquilibrium(Corbel(0.07));
  EXPECT_FALSE(result.feasible);
  EXPECT_EQ(result.failing_block, 1);
  EXPECT_TRUE(result.blocks[2].holds);  // the upper alone is fine on the lower
  EXPECT_EQ(result.failure,
            "block 'lower' (with the 1 block resting on it) has its centre of mass 10.0 mm "
            "outside its support on 'table'");
}

// A cube turned by 45° on a cube of the same size: the contact polygon is
// their intersection, a regular octagon of area 2(√2 − 1)·a².
TEST(Equilibrium, TurnedCubeBearsOnTheOctagonOfBothFaces) {
  BlockStructure structure;
  structure.blocks.push_back(Box("base", {0.1, 0.1, 0.1}, {0, 0, 0.05}));
  structure.blocks.push_back(
      Box("turned", {0.1, 0.1, 0.1}, {0, 0, 0.15},
          Eigen::AngleAxisd(M_PI / 4, Eigen::Vector3d::UnitZ()).toRotationMatrix()));
  const std::vector<ContactInterface> interfaces = FindContactInterfaces(structure);
  ASSERT_EQ(interfaces.size(), 2u);
  EXPECT_EQ(interfaces[1].polygon.size(), 8u);
  EXPECT_NEAR(interfaces[1].area, 2.0 * (std::sqrt(2.0) - 1.0) * 0.01, 1e-9);
}

// Surfaces 1 mm apart (Bullet's resting gap) touch; 3 mm apart they do not,
// and the floating block rests on nothing.
TEST(Equilibrium, GapToleranceDecidesWhatTouches) {
  BlockStructure structure;
  structure.blocks.push_back(Box("base", {0.2, 0.2, 0.1}, {0, 0, 0.05}));
  structure.blocks.push_back(Box("top", {0.1, 0.1, 0.1}, {0, 0, 0.151}));
  EquilibriumResult result = AnalyzeEquilibrium(structure);
  EXPECT_TRUE(result.feasible);
  ASSERT_NE(Between(result, 0, 1), nullptr);
  EXPECT_NEAR(Between(result, 0, 1)->gap, 0.001, 1e-9);

  structure.blocks[1].pose.translation().z() = 0.153;
  result = AnalyzeEquilibrium(structure);
  EXPECT_FALSE(result.feasible);
  EXPECT_EQ(Between(result, 0, 1), nullptr);
  EXPECT_EQ(result.failing_block, 1);
  EXPECT_EQ(result.failing_interface, -1);
  EXPECT_EQ(result.failure, "block 'top' rests on nothing");
}

TEST(Equilibrium, InterpenetratingBlocksAreRefusedWithOneLine) {
  BlockStructure structure;
  structure.blocks.push_back(Box("base", {0.2, 0.2, 0.1}, {0, 0, 0.05}));
  structure.blocks.push_back(Box("top", {0.1, 0.1, 0.1}, {0, 0, 0.145}));
  try {
    AnalyzeEquilibrium(structure);
    FAIL() << "no InputError";
  } catch (const InputError& error) {
    EXPECT_STREQ(error.what(),
                 "blocks 'base' and 'top' interpenetrate by 5.0 mm (more than 2.0 mm)");
  }
  structure.blocks.pop_back();
  structure.blocks[0].pose.translation().z() = 0.045;
  try {
    AnalyzeEquilibrium(structure);
    FAIL() << "no InputError";
  } catch (const InputError& error) {
    EXPECT_STREQ(error.what(), "block 'base' reaches 5.0 mm below the ground (more than 2.0 mm)");
  }
}

TEST(Equilibrium, BadStructuresAreRefusedWithOneLine) {
  BlockStructure structure;
  try {
    AnalyzeEquilibrium(structure);
    FAIL() << "no InputError";
  } catch (const InputError& error) {
    EXPECT_STREQ(error.what(), "structure: no mobile block");
  }
  structure.blocks.push_back(Box("box", {0.1, 0.1, 0.1}, {0, 0, 0.05}));
  structure.blocks[0].mass = 0.0;
  try {
    AnalyzeEquilibrium(structure);
    FAIL() << "no InputError";
  } catch (const InputError& error) {
    EXPECT_STREQ(error.what(), "block 'box': mass 0.000000 kg is not positive");
  }
  structure.blocks[0].mass = 1.0;
  structure.blocks[0].convex_parts[0] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}};
  try {
    AnalyzeEquilibrium(structure);
    FAIL() << "no InputError";
  } catch (const InputError& error) {
    EXPECT_STREQ(error.what(), "block 'box': convex part 0 spans no volume");
  }
}

TEST(Equilibrium, PlanWithoutPlacementsOrSettledPosesIsRefused) {
  const stones::StoneLibrary library;
  planning::Plan plan;
  try {
    StructureFromPlan(plan, library, "tower.json");
    FAIL() << "no InputError";
  } catch (const InputError& error) {
    EXPECT_STREQ(error.what(), "tower.json: no placements");
  }
  planning::Placement placement;
  placement.stone_id = "s1";
  placement.pose.translation() = Eigen::Vector3d(0, 0, 0.05);
  plan.placements.push_back(placement);
  try {
    StructureFromPlan(plan, library, "tower.json");
    FAIL() << "no InputError";
  } catch (const InputError& error) {
    EXPECT_STREQ(error.what(), "tower.json: placement 0 (stone 's1') has no settled pose");
  }
  plan.placements[0].settled_pose = plan.placements[0].pose;
  try {
    StructureFromPlan(plan, library, "tower.json");
    FAIL() << "no InputError";
  } catch (const InputError& error) {
    EXPECT_STREQ(error.what(),
                 "tower.json: placement 0 (stone 's1'): unknown stone id 's1' in library (in "
                 "memory)");
  }
}

// A tower the planner stacks from scanned stones gives a finite verdict:
// every stone has a support, the margins and load factors are numbers.
TEST(Equilibrium, PlannedScannedTowerGivesAFiniteResult) {
  const fs::path clean = fs::path(CAIRN_SHARED_DIR) / "stones" / "scanned" / "clean";
  if (!fs::is_directory(clean)) GTEST_SKIP() << clean << " missing";
  std::vector<stones::Stone> scanned;
  stones::ImportOptions options;
  options.unit = "cm";
  for (int index : {3, 17, 24, 40}) {
    char name[32];
    std::snprintf(name, sizeof name, "stone_%03d.obj", index);
    scanned.push_back(stones::ImportStone(clean / name, options));
  }
  const stones::StoneLibrary library = stones::StoneLibrary::FromStones(std::move(scanned));
  std::vector<const stones::Stone*> pool;
  for (const auto& stone : library.stones()) pool.push_back(&stone);
  planning::TowerRequest request;
  request.library = clean.string();
  request.count = 3;
  request.seed = 1;
  request.record_timing = false;
  const planning::Plan plan = planning::PlanTower(pool, request);
  ASSERT_FALSE(plan.placements.empty());

  const EquilibriumResult result = AnalyzeEquilibrium(StructureFromPlan(plan, library));
  std::printf(
      "%zu stones (%s, Bullet: %s): %s, min load factor %.3f (%.1f deg), median %.3f, "
      "%zu interfaces, LP %dx%d, %.3f s\n",
      plan.placements.size(), plan.outcome.c_str(), plan.stability.stands ? "stands" : "falls",
      result.feasible ? "in equilibrium" : "NOT in equilibrium", result.min_load_factor,
      result.tilt_angle * 180 / M_PI, result.median_load_factor, result.interfaces.size(),
      result.lp_rows, result.lp_columns, result.solve_time_s);
  for (const auto& c : result.interfaces) {
    std::printf("  %d on %d: area %.2f cm2, CoM margin %.1f mm, gap %.2f mm, %zu vertices\n",
                c.upper, c.lower, c.area * 1e4, c.com_margin * 1e3, c.gap * 1e3, c.polygon.size());
  }
  if (!result.feasible) std::printf("  failure: %s\n", result.failure.c_str());
  ASSERT_EQ(result.blocks.size(), plan.placements.size());
  for (const auto& block : result.blocks) {
    EXPECT_FALSE(block.supports.empty()) << "stone " << block.block << " has no support";
    EXPECT_TRUE(std::isfinite(block.min_com_margin)) << "stone " << block.block;
  }
  EXPECT_TRUE(std::isfinite(result.min_load_factor));
  EXPECT_GE(result.min_load_factor, 0.0);
  EXPECT_LE(result.min_load_factor, 1.0);
  EXPECT_EQ(result.load_factors.size(), 16u);
  EXPECT_EQ(result.feasible, result.failure.empty());
  EXPECT_LT(result.solve_time_s, 5.0);
}

}  // namespace
}  // namespace cairn::analysis
