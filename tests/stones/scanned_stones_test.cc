// The acceptance checks on the real scanned stones in ../shared: the 66 clean
// ones against an independent mass integration, and the 16 messy ones.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>

#include "engine/geometry/mesh_validation.h"
#include "engine/stones/stone_library.h"
#include "tests/stones/test_support.h"

namespace cairn::stones {
namespace {

using testing::TempDir;

const StoneLibrary& CleanLibrary() {
  static const StoneLibrary library =
      StoneLibrary::ImportDirectory(testing::SharedStone("clean"), ImportOptions{});
  return library;
}

TEST(StoneScanned, CleanStonesMatchAnIndependentMassEstimate) {
  const StoneLibrary& library = CleanLibrary();
  ASSERT_EQ(library.stones().size(), 66u);
  double worst_mass = 0.0, worst_com = 0.0;
  for (const Stone& stone : library.stones()) {
    SCOPED_TRACE(stone.id);
    ASSERT_EQ(stone.status, StoneStatus::kOk) << stone.refusal;
    EXPECT_TRUE(stone.warnings.empty()) << stone.warnings.front();
    EXPECT_EQ(stone.unit, "cm");
    EXPECT_GT(stone.mass.volume, 0.0);
    // Independent: the test's own OBJ reader (cm -> m) and column integration.
    const auto triangles =
        testing::ReadObjTriangles(testing::SharedStone("clean/" + stone.mesh_file), 0.01);
    const testing::ColumnIntegral reference = testing::IntegrateByColumns(triangles, 160);
    EXPECT_LT(reference.odd_columns, 3);
    const double mass_error = std::abs(stone.mass.mass / (2600.0 * reference.volume) - 1.0);
    const double com_error = (stone.mass.center_of_mass - reference.center).norm();
    EXPECT_LT(mass_error, 0.015);
    EXPECT_LT(com_error, 0.001);
    worst_mass = std::max(worst_mass, mass_error);
    worst_com = std::max(worst_com, com_error);

    const geometry::MeshDefects simulation = geometry::ValidateMesh(stone.simulation_mesh);
    EXPECT_LE(stone.simulation_mesh.faces.size(), 500u);
    EXPECT_TRUE(simulation.IsClosedManifold());
    EXPECT_LT(std::abs(simulation.signed_volume / stone.mass.volume - 1.0), 0.02);
    ASSERT_EQ(stone.collision_parts.size(), 1u);
    EXPECT_GE(stone.hull_volume_ratio, 1.0 - 1e-9);
    EXPECT_LT(stone.hull_volume_ratio, 2.0);
    EXPECT_TRUE(stone.mass.inertia.allFinite());
    EXPECT_GT(stone.mass.principal_moments.minCoeff(), 0.0);
  }
  std::printf("clean stones: worst mass error %.3f%%, worst centre-of-mass error %.3f mm\n",
              100.0 * worst_mass, 1000.0 * worst_com);
}

TEST(StoneScanned, MessyStonesAreRepairedOrRefusedAndNothingIsPrinted) {
  ::testing::internal::CaptureStderr();
  ::testing::internal::CaptureStdout();
  const StoneLibrary library =
      StoneLibrary::ImportDirectory(testing::SharedStone("messy"), ImportOptions{});
  EXPECT_EQ(::testing::internal::GetCapturedStderr(), "");
  EXPECT_EQ(::testing::internal::GetCapturedStdout(), "");
  ASSERT_EQ(library.stones().size(), 16u);
  int repaired = 0, refused = 0, unit_warnings = 0;
  for (const Stone& stone : library.stones()) {
    SCOPED_TRACE(stone.id);
    const int number = std::stoi(stone.id.substr(6));
    bool unit_warning = false;
    for (const auto& w : stone.warnings) {
      if (w.find("are implausible for unit cm; the file is probably in m") != std::string::npos) {
        unit_warning = true;
        EXPECT_EQ(w.rfind("extents 0.", 0), 0u) << w;
      }
    }
    unit_warnings += unit_warning;
    EXPECT_EQ(unit_warning, number >= 174) << "metre stones are 174-178";
    if (stone.status == StoneStatus::kRefused) {
      ++refused;
      EXPECT_NE(stone.refusal.find(stone.mesh_file), std::string::npos) << stone.refusal;
      continue;
    }
    EXPECT_TRUE(std::isfinite(stone.mass.mass));
    EXPECT_GT(stone.mass.volume, 0.0);
    EXPECT_TRUE(stone.mass.center_of_mass.allFinite());
    EXPECT_TRUE(stone.mass.inertia.allFinite());
    EXPECT_TRUE(std::isfinite(stone.hull_volume_ratio));
    EXPECT_TRUE(geometry::ValidateMesh(stone.mesh).IsValidSolid());
    EXPECT_TRUE(geometry::ValidateMesh(stone.simulation_mesh).IsClosedManifold());
    if (number < 170) {
      // The holed scans: repaired, saying what was wrong and what was done.
      EXPECT_EQ(stone.status, StoneStatus::kRepaired);
      bool says_holes = false;
      for (const auto& w : stone.warnings)
        says_holes |= w.find("boundary edges (holes)") != std::string::npos;
      EXPECT_TRUE(says_holes);
      bool says_material = false;
      for (const auto& w : stone.warnings)
        says_material |=
            w == "material library '" + stone.id + ".mtl' is missing (materials are not used)";
      EXPECT_TRUE(says_material);
      // Their vertex colours become the stone's colour: grey, not the default beige.
      EXPECT_LT(stone.color.x(), 0.3f);
      // Plausible stones: 100 g to 20 kg.
      EXPECT_GT(stone.mass.mass, 0.1);
      EXPECT_LT(stone.mass.mass, 20.0);
    }
    repaired += stone.status == StoneStatus::kRepaired;
  }
  EXPECT_EQ(unit_warnings, 5);
  EXPECT_EQ(repaired + refused, 11);
  std::printf("messy stones: %d repaired, %d refused, %d unit warnings\n", repaired, refused,
              unit_warnings);
}

TEST(StoneScanned, MetreStonesDeclaredInMetresArePlausible) {
  ImportOptions options;
  options.unit = "m";
  for (int number = 174; number <= 178; ++number) {
    const Stone stone = ImportStone(
        testing::SharedStone("messy/stone_" + std::to_string(number) + ".obj"), options);
    SCOPED_TRACE(stone.id);
    ASSERT_NE(stone.status, StoneStatus::kRefused) << stone.refusal;
    for (const auto& w : stone.warnings) EXPECT_EQ(w.find("implausible"), std::string::npos) << w;
    EXPECT_GT(stone.mass.mass, 0.1);
    EXPECT_LT(stone.mass.mass, 20.0);
  }
}

TEST(StoneScanned, AutoUnitReadsEachMessyStoneInItsOwnUnit) {
  ImportOptions options;
  options.unit = "auto";
  const StoneLibrary library =
      StoneLibrary::ImportDirectory(testing::SharedStone("messy"), options);
  ASSERT_EQ(library.stones().size(), 16u);
  for (const Stone& stone : library.stones()) {
    SCOPED_TRACE(stone.id);
    ASSERT_NE(stone.status, StoneStatus::kRefused) << stone.refusal;
    const bool metres = std::stoi(stone.id.substr(6)) >= 174;
    EXPECT_EQ(stone.unit, metres ? "m" : "cm");
    EXPECT_NE(std::find(stone.warnings.begin(), stone.warnings.end(),
                        std::string("unit auto: read as ") + (metres ? "m" : "cm")),
              stone.warnings.end());
    for (const auto& w : stone.warnings) EXPECT_EQ(w.find("implausible"), std::string::npos) << w;
    EXPECT_GT(stone.mass.mass, 0.1);
    EXPECT_LT(stone.mass.mass, 20.0);
  }
}

TEST(StoneScanned, SavedLibraryLoadsFastFromItsCache) {
  TempDir dir("clean-library");
  CleanLibrary().Save(dir.path());
  const auto start = std::chrono::steady_clock::now();
  const StoneLibrary loaded = StoneLibrary::Load(dir.path());
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("Load of 66 cached stones: %.1f ms\n", 1000.0 * seconds);
  ASSERT_EQ(loaded.stones().size(), 66u);
  for (size_t i = 0; i < 66; ++i) {
    const Stone& a = CleanLibrary().stones()[i];
    const Stone& b = loaded.stones()[i];
    EXPECT_EQ(b.status, StoneStatus::kOk);
    EXPECT_NEAR(b.mass.mass / a.mass.mass, 1.0, 1e-6);
    EXPECT_EQ(b.simulation_mesh.faces.size(), a.simulation_mesh.faces.size());
  }
  // Generous for a loaded 2-core CI machine; decimating all 66 takes longer.
  EXPECT_LT(seconds, 1.5);
}

}  // namespace
}  // namespace cairn::stones
