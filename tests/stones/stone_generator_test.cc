// The procedural stones: portable randomness, valid solids of the promised
// sizes and styles, and the committed default library regenerating byte for byte.
#include "engine/stones/stone_generator.h"

#include <gtest/gtest.h>

#include <set>

#include "engine/core/error.h"
#include "engine/geometry/mesh_repair.h"
#include "engine/geometry/mesh_validation.h"
#include "tests/stones/test_support.h"

namespace cairn::stones {
namespace {

using geometry::TriangleMesh;

// The command that made assets/stones/default (see assets/stones/README.md).
GenerateOptions DefaultLibraryOptions() {
  GenerateOptions options;
  options.count = 12;
  options.seed = 2017;
  return options;  // mixed styles, default import options
}

TEST(StoneGenerator, RandomnessIsTheStandardsMersenneTwister) {
  // The C++ standard fixes std::mt19937_64's 10000th output for the default
  // seed 5489; Uniform() is its top 53 bits, so it is the same everywhere.
  PortableRandom random(5489);
  for (int i = 0; i < 9999; ++i) random.Uniform();
  EXPECT_EQ(random.Uniform(),
            static_cast<double>(9981545732273789042ull >> 11) / 9007199254740992.0);
  PortableRandom bounded(1);
  std::set<int> seen;
  for (int i = 0; i < 1000; ++i) {
    const double u = bounded.Uniform(2.0, 3.0);
    EXPECT_GE(u, 2.0);
    EXPECT_LT(u, 3.0);
    seen.insert(bounded.UniformInt(-2, 2));
    EXPECT_NEAR(bounded.UnitVector().norm(), 1.0, 1e-12);
  }
  EXPECT_EQ(seen, (std::set<int>{-2, -1, 0, 1, 2}));
}

// Fraction of the surface area facing straight up or down (within 5°).
double FlatFraction(const TriangleMesh& mesh) {
  double flat = 0.0;
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    const auto& face = mesh.faces[f];
    const Eigen::Vector3d n = (mesh.vertices[face[1]] - mesh.vertices[face[0]])
                                  .cross(mesh.vertices[face[2]] - mesh.vertices[face[0]]);
    if (std::abs(n.normalized().z()) > std::cos(5.0 * M_PI / 180.0)) flat += 0.5 * n.norm();
  }
  return flat / mesh.SurfaceArea();
}

TEST(StoneGenerator, EveryStyleMakesValidStonesOfThePromisedSize) {
  for (StoneStyle style : {StoneStyle::kLimestone, StoneStyle::kRiver, StoneStyle::kRubble}) {
    for (uint64_t seed = 1; seed <= 6; ++seed) {
      SCOPED_TRACE(std::string(ToString(style)) + " seed " + std::to_string(seed));
      const TriangleMesh mesh = GenerateStoneMesh(style, seed);
      const geometry::MeshDefects defects = geometry::ValidateMesh(mesh);
      EXPECT_TRUE(defects.IsValidSolid());
      EXPECT_FALSE(geometry::HasSelfIntersections(mesh));
      const Eigen::Vector3d extents = mesh.Bounds().sizes();
      EXPECT_GE(extents.maxCoeff(), 0.08);
      EXPECT_LE(extents.maxCoeff(), 0.25);
      EXPECT_LT(mesh.Bounds().center().norm(), 1e-5);
      if (style != StoneStyle::kRubble) {
        EXPECT_EQ(extents.z(), extents.minCoeff());
      }
      EXPECT_EQ(mesh.vertices, GenerateStoneMesh(style, seed).vertices);  // deterministic
      const double flat = FlatFraction(mesh);
      if (style == StoneStyle::kLimestone) {
        EXPECT_GT(flat, 0.2);  // flat beds to stack on
      } else if (style == StoneStyle::kRiver) {
        EXPECT_LT(flat, 0.1);  // rounded
      }
    }
  }
  EXPECT_NE(GenerateStoneMesh(StoneStyle::kLimestone, 1).vertices,
            GenerateStoneMesh(StoneStyle::kLimestone, 2).vertices);
}

TEST(StoneGenerator, StylesDifferInConcavity) {
  double river = 0, limestone = 0, rubble = 0;
  for (uint64_t seed = 1; seed <= 4; ++seed) {
    river += GenerateLibrary({1, seed, StoneStyle::kRiver, {}}).stones()[0].hull_volume_ratio;
    limestone +=
        GenerateLibrary({1, seed, StoneStyle::kLimestone, {}}).stones()[0].hull_volume_ratio;
    rubble += GenerateLibrary({1, seed, StoneStyle::kRubble, {}}).stones()[0].hull_volume_ratio;
  }
  EXPECT_LT(river / 4, 1.01);      // convex, smooth
  EXPECT_LT(limestone / 4, 1.03);  // convex-ish blocks
  EXPECT_GT(rubble / 4, 1.025);    // dented
}

TEST(StoneGenerator, LibraryMixesStylesAndValidatesOptions) {
  const StoneLibrary library = GenerateLibrary(DefaultLibraryOptions());
  ASSERT_EQ(library.stones().size(), 12u);
  int limestone = 0;
  for (const Stone& stone : library.stones()) {
    EXPECT_EQ(stone.status, StoneStatus::kOk) << stone.refusal;
    EXPECT_EQ(stone.unit, "m");
    EXPECT_EQ(stone.mesh_file, stone.id + ".obj");
    EXPECT_LE(stone.simulation_mesh.faces.size(), 500u);
    limestone += stone.id.rfind("limestone_", 0) == 0;
  }
  EXPECT_EQ(limestone, 8);
  EXPECT_EQ(library.stones()[4].id, "river_004");
  EXPECT_EQ(library.stones()[5].id, "rubble_005");
  GenerateOptions bad;
  bad.count = 0;
  try {
    GenerateLibrary(bad);
    FAIL();
  } catch (const InputError& error) {
    EXPECT_STREQ(error.what(), "stone count 0 is not in 1..10000");
  }
  try {
    ParseStoneStyle("granite");
    FAIL();
  } catch (const InputError& error) {
    EXPECT_STREQ(error.what(), "style 'granite' is not one of limestone, rubble, river");
  }
}

TEST(StoneGenerator, DefaultLibraryRegeneratesByteIdentically) {
  const std::filesystem::path committed = std::string(CAIRN_SOURCE_DIR) + "/assets/stones/default";
  ASSERT_TRUE(std::filesystem::exists(committed / "manifest.json"));
  testing::TempDir dir("default");
  GenerateLibrary(DefaultLibraryOptions()).Save(dir.path());
  std::set<std::string> made, kept;
  for (const auto& item : std::filesystem::recursive_directory_iterator(dir.path())) {
    if (item.is_regular_file())
      made.insert(std::filesystem::relative(item.path(), dir.path()).string());
  }
  for (const auto& item : std::filesystem::recursive_directory_iterator(committed)) {
    if (item.is_regular_file())
      kept.insert(std::filesystem::relative(item.path(), committed).string());
  }
  EXPECT_EQ(made, kept);
  uint64_t total_bytes = 0;
  for (const auto& name : made) {
    const std::string fresh = testing::ReadText(dir / name);
    EXPECT_TRUE(fresh == testing::ReadText(committed / name))
        << name << " differs from the committed file";
    total_bytes += fresh.size();
  }
  EXPECT_LT(total_bytes, 1000000u);  // assets stay small
  // And it loads as a library, from its cache.
  const StoneLibrary loaded = StoneLibrary::Load(committed);
  EXPECT_EQ(loaded.stones().size(), 12u);
  EXPECT_EQ(loaded.Get("limestone_000").status, StoneStatus::kOk);
}

}  // namespace
}  // namespace cairn::stones
