// BuildStone / ImportStone and the StoneLibrary folder: manifest, cache,
// Load/Save round trip, and the errors for broken libraries.
#include "engine/stones/stone_library.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "engine/core/error.h"
#include "engine/geometry/mesh_io.h"
#include "engine/geometry/mesh_validation.h"
#include "engine/stones/stone_generator.h"
#include "tests/stones/test_support.h"

namespace cairn::stones {
namespace {

using geometry::TriangleMesh;
using testing::ReadText;
using testing::TempDir;
using testing::WriteText;

std::string ErrorOf(const std::function<void()>& action) {
  try {
    action();
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

TEST(StoneLibrary, BuildsABoxExactly) {
  ImportOptions options;
  const Stone stone = BuildStone("box", "box.obj", geometry::MakeBox({0.2, 0.1, 0.05}), options);
  EXPECT_EQ(stone.status, StoneStatus::kOk);
  EXPECT_TRUE(stone.warnings.empty());
  EXPECT_NEAR(stone.mass.volume, 0.001, 1e-15);
  EXPECT_NEAR(stone.mass.mass, 2.6, 1e-12);
  EXPECT_EQ(stone.simulation_mesh.faces.size(), 12u);
  ASSERT_EQ(stone.collision_parts.size(), 1u);
  EXPECT_EQ(stone.collision_parts[0].points.size(), 8u);
  EXPECT_NEAR(stone.hull_volume_ratio, 1.0, 1e-12);
  EXPECT_EQ(stone.friction, 0.6);
}

TEST(StoneLibrary, MeasuredMassAndCentreOfMassOverride) {
  ImportOptions options;
  options.mass = 5.0;
  options.center_of_mass_override = Eigen::Vector3d(0.01, 0, 0);
  const Stone stone = BuildStone("box", "box.obj", geometry::MakeBox({0.2, 0.1, 0.05}), options);
  EXPECT_NEAR(stone.mass.mass, 5.0, 1e-12);
  EXPECT_NEAR(stone.mass.density, 5000.0, 1e-9);
  EXPECT_EQ(stone.mass.center_of_mass, Eigen::Vector3d(0.01, 0, 0));
  // Parallel axis: Iyy and Izz grow by m d², Ixx is unchanged.
  const double m = 5.0;
  EXPECT_NEAR(stone.mass.inertia(0, 0), m / 12 * (0.01 + 0.0025), 1e-12);
  EXPECT_NEAR(stone.mass.inertia(1, 1), m / 12 * (0.04 + 0.0025) + m * 1e-4, 1e-12);
  EXPECT_NEAR(stone.mass.inertia(2, 2), m / 12 * (0.04 + 0.01) + m * 1e-4, 1e-12);
}

TEST(StoneLibrary, RepairsHolesAndSaysSo) {
  TriangleMesh holed = geometry::MakeEllipsoid({0.09, 0.06, 0.04}, 24, 48);
  const double closed_volume = holed.SignedVolume();
  holed.faces.erase(holed.faces.begin() + 200, holed.faces.begin() + 204);
  const int boundary_edges = geometry::ValidateMesh(holed).boundary_edges;
  ASSERT_EQ(boundary_edges, 6);
  const Stone stone = BuildStone("holed", "holed.obj", holed, ImportOptions{});
  ASSERT_EQ(stone.status, StoneStatus::kRepaired) << stone.refusal;
  ASSERT_EQ(stone.warnings.size(), 1u);
  EXPECT_EQ(stone.warnings[0].rfind(
                "repaired: 6 boundary edges (holes): filled 1 hole (6 boundary edges)", 0),
            0u)
      << stone.warnings[0];
  EXPECT_NEAR(stone.mass.volume / closed_volume, 1.0, 0.005);
  EXPECT_TRUE(geometry::ValidateMesh(stone.mesh).IsValidSolid());
  EXPECT_TRUE(geometry::ValidateMesh(stone.simulation_mesh).IsClosedManifold());
}

TEST(StoneLibrary, RepairsOrientationAndDuplicateFaces) {
  const TriangleMesh ellipsoid = geometry::MakeEllipsoid({0.09, 0.06, 0.04}, 12, 24);
  TriangleMesh flipped = ellipsoid;
  std::swap(flipped.faces[40][1], flipped.faces[40][2]);
  Stone stone = BuildStone("flipped", "flipped.obj", flipped, ImportOptions{});
  ASSERT_EQ(stone.status, StoneStatus::kRepaired) << stone.refusal;
  EXPECT_EQ(stone.warnings.at(0),
            "repaired: 3 edges with inconsistent orientation: made the orientation of 3 edges "
            "consistent");
  EXPECT_NEAR(stone.mass.volume / ellipsoid.SignedVolume(), 1.0, 1e-6);  // 1 µm file grid

  TriangleMesh doubled = ellipsoid;
  doubled.faces.push_back(doubled.faces[7]);
  stone = BuildStone("doubled", "doubled.obj", doubled, ImportOptions{});
  ASSERT_EQ(stone.status, StoneStatus::kRepaired) << stone.refusal;
  EXPECT_EQ(stone.warnings.at(0).rfind(
                "repaired: 3 non-manifold edges: removed 1 degenerate or duplicate faces", 0),
            0u)
      << stone.warnings.at(0);
  EXPECT_NEAR(stone.mass.volume / ellipsoid.SignedVolume(), 1.0, 1e-6);  // 1 µm file grid

  TriangleMesh inside_out = ellipsoid;
  for (auto& f : inside_out.faces) std::swap(f[1], f[2]);
  stone = BuildStone("inside_out", "inside_out.obj", inside_out, ImportOptions{});
  EXPECT_EQ(stone.status, StoneStatus::kRepaired);
  EXPECT_EQ(stone.warnings.at(0), "repaired: the faces pointed inward; reversed them");
  EXPECT_NEAR(stone.mass.volume / ellipsoid.SignedVolume(), 1.0, 1e-6);  // 1 µm file grid
}

TEST(StoneLibrary, ImportsQuadMeshes) {
  TempDir dir("quads");
  WriteText(dir / "cube.obj",
            "v 0 0 0\nv 10 0 0\nv 10 10 0\nv 0 10 0\nv 0 0 10\nv 10 0 10\nv 10 10 10\nv 0 10 10\n"
            "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n");
  const Stone stone = ImportStone(dir / "cube.obj", ImportOptions{});
  ASSERT_EQ(stone.status, StoneStatus::kOk) << stone.refusal;
  EXPECT_EQ(stone.mesh.faces.size(), 12u);
  EXPECT_NEAR(stone.mass.volume, 0.001, 1e-12);
  EXPECT_LT((stone.mass.center_of_mass - Eigen::Vector3d(0.05, 0.05, 0.05)).norm(), 1e-12);
}

TEST(StoneLibrary, RefusesWhatCannotBeRepairedNamingTheSource) {
  TriangleMesh sheet;
  sheet.vertices = {{0, 0, 0}, {0.1, 0, 0}, {0, 0.1, 0}};
  sheet.faces = {{0, 1, 2}};
  const Stone stone = BuildStone("sheet", "scans/sheet.obj", sheet, ImportOptions{});
  EXPECT_EQ(stone.status, StoneStatus::kRefused);
  EXPECT_EQ(stone.refusal.rfind("scans/sheet.obj: 3 boundary edges (holes); repair failed: ", 0),
            0u)
      << stone.refusal;
  EXPECT_EQ(stone.mass.mass, 0.0);
  EXPECT_TRUE(stone.collision_parts.empty());

  TempDir dir("refuse");
  WriteText(dir / "empty.obj", "");
  const Stone empty = ImportStone(dir / "empty.obj", ImportOptions{});
  EXPECT_EQ(empty.status, StoneStatus::kRefused);
  EXPECT_EQ(empty.refusal, (dir / "empty.obj").string() + ": empty file");
  EXPECT_EQ(empty.id, "empty");
}

TEST(StoneLibrary, UnitWarningNamesTheNumbersAndTheLikelyUnit) {
  EXPECT_EQ(UnitPlausibilityWarning(Eigen::Vector3d(0.0027, 0.0018, 0.0012), "cm").value_or(""),
            "extents 0.27 x 0.18 x 0.12 cm are implausible for unit cm; the file is probably in m");
  EXPECT_EQ(UnitPlausibilityWarning(Eigen::Vector3d(0.0003, 0.0002, 0.0001), "mm").value_or(""),
            "extents 0.3 x 0.2 x 0.1 mm are implausible for unit mm; the file is probably in m");
  EXPECT_EQ(UnitPlausibilityWarning(Eigen::Vector3d(27, 18, 12), "m").value_or(""),
            "extents 27 x 18 x 12 m are implausible for unit m; the file is probably in cm");
  EXPECT_EQ(UnitPlausibilityWarning(Eigen::Vector3d(0.17, 0.12, 0.07), "cm"), std::nullopt);
  EXPECT_EQ(UnitPlausibilityWarning(Eigen::Vector3d(1e-9, 1e-9, 1e-9), "m").value_or(""),
            "extents 1e-09 x 1e-09 x 1e-09 m are implausible for unit m; check the file's unit");
}

TEST(StoneLibrary, RejectsBadOptions) {
  ImportOptions options;
  options.density = -3;
  EXPECT_EQ(ErrorOf([&] { ValidateImportOptions(options); }), "density -3 kg/m^3 is not positive");
  options = {};
  options.unit = "ft";
  EXPECT_EQ(ErrorOf([&] { ValidateImportOptions(options); }),
            "unit 'ft' is not one of mm, cm, m, auto");
  options = {};
  options.unit = "auto";
  EXPECT_EQ(ErrorOf([&] {
              BuildStone("box", "box.obj", geometry::MakeBox({1, 1, 1}), options);
            }),
            "box.obj: unit 'auto' needs the file's own numbers (use ImportStone)");
  options = {};
  options.simulation_faces = 2;
  EXPECT_EQ(ErrorOf([&] { ValidateImportOptions(options); }), "simulation face count 2 is below 4");
  EXPECT_EQ(ErrorOf([] { ParseCollisionKind("sphere"); }),
            "collision 'sphere' is not one of convex_hull, decomposition");
}

// A small library on disk: two generated stones, one scanned-style box in
// cm, one holed mesh and one broken file.
struct SampleLibrary {
  TempDir source{"source"};
  TempDir saved{"saved"};
  SampleLibrary() {
    geometry::TriangleMesh box = geometry::MakeBox({20, 10, 5});  // cm
    geometry::ExportMesh(box, source / "block.obj");
    geometry::TriangleMesh holed = geometry::MakeEllipsoid({9, 6, 4}, 16, 32);
    holed.faces.erase(holed.faces.begin() + 100, holed.faces.begin() + 103);
    geometry::ExportMesh(holed, source / "holed.ply");
    geometry::TriangleMesh rubble = GenerateStoneMesh(StoneStyle::kRubble, 3);
    for (auto& v : rubble.vertices) v *= 100.0;  // to cm
    geometry::ExportMesh(rubble, source / "rubble.stl");
    WriteText(source / "broken.obj", "v 0 0 0\nv 1 0 0\nf 1 2");
    WriteText(source / "notes.txt", "not a mesh");
    WriteText(source / "block.pcd", "# .PCD v0.7 model cloud of block\n");
  }
};

TEST(StoneLibrary, ImportSaveLoadRoundTrip) {
  SampleLibrary sample;
  const StoneLibrary imported =
      StoneLibrary::ImportDirectory(sample.source.path(), ImportOptions{});
  ASSERT_EQ(imported.stones().size(), 4u);  // notes.txt is not a mesh
  EXPECT_EQ(imported.stones()[0].id, "block");
  EXPECT_EQ(imported.stones()[1].id, "broken");
  EXPECT_EQ(imported.stones()[1].status, StoneStatus::kRefused);
  EXPECT_EQ(imported.stones()[2].status, StoneStatus::kRepaired);
  EXPECT_EQ(imported.stones()[3].status, StoneStatus::kOk);
  EXPECT_FALSE(std::filesystem::exists(sample.source / "manifest.json"));  // wrote nothing

  imported.Save(sample.saved.path());
  EXPECT_TRUE(std::filesystem::exists(sample.saved / "manifest.json"));
  EXPECT_TRUE(std::filesystem::exists(sample.saved / "holed.repaired.obj"));
  EXPECT_TRUE(std::filesystem::exists(sample.saved / "broken.obj"));  // kept for the user to fix
  EXPECT_TRUE(std::filesystem::exists(sample.saved / "cache/block.sim.obj"));

  const StoneLibrary loaded = StoneLibrary::Load(sample.saved.path());
  ASSERT_EQ(loaded.stones().size(), imported.stones().size());
  for (size_t i = 0; i < loaded.stones().size(); ++i) {
    const Stone& a = imported.stones()[i];
    const Stone& b = loaded.stones()[i];
    SCOPED_TRACE(a.id);
    EXPECT_EQ(a.id, b.id);
    EXPECT_EQ(a.status, b.status);
    EXPECT_EQ(a.warnings, b.warnings);
    EXPECT_EQ(a.refusal, b.refusal);
    EXPECT_EQ(a.unit, b.unit);
    if (a.status == StoneStatus::kRefused) continue;
    EXPECT_NEAR(b.mass.mass / a.mass.mass, 1.0, 1e-6);
    EXPECT_LT((b.mass.center_of_mass - a.mass.center_of_mass).norm(), 1e-6);
    EXPECT_EQ(b.simulation_mesh.faces.size(), a.simulation_mesh.faces.size());
    EXPECT_EQ(b.collision_parts.size(), a.collision_parts.size());
    EXPECT_NEAR(b.hull_volume_ratio, a.hull_volume_ratio, 1e-5);
    EXPECT_NEAR(b.friction, a.friction, 1e-12);
    EXPECT_TRUE((b.color - a.color).norm() < 1e-3);
  }
  EXPECT_EQ(loaded.Get("block").mass.volume, loaded.stones()[0].mass.volume);
  EXPECT_EQ(loaded.Get("block").model_cloud_file, "block.pcd");  // found beside the scan, copied
  EXPECT_EQ(ReadText(sample.saved / "block.pcd"), ReadText(sample.source / "block.pcd"));
  EXPECT_EQ(loaded.Get("rubble").model_cloud_file, "");
  EXPECT_EQ(ErrorOf([&] { loaded.Get("nope"); }),
            "unknown stone id 'nope' in library " + sample.saved.path().string());

  // Saving a loaded library in place keeps it loadable and unchanged.
  const std::string manifest = ReadText(sample.saved / "manifest.json");
  loaded.Save(sample.saved.path());
  EXPECT_EQ(ReadText(sample.saved / "manifest.json"), manifest);
}

TEST(StoneLibrary, LoadUsesTheCacheAndRebuildsWhenTheMeshChanges) {
  SampleLibrary sample;
  StoneLibrary::ImportDirectory(sample.source.path(), ImportOptions{}).Save(sample.saved.path());
  // Replace the cached simulation mesh of 'rubble' with a tetrahedron: a
  // Load that uses the cache returns it; one that decimated would not.
  TriangleMesh tetrahedron;
  tetrahedron.vertices = {{0, 0, 0}, {0.1, 0, 0}, {0, 0.1, 0}, {0, 0, 0.1}};
  tetrahedron.faces = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  geometry::ExportMesh(tetrahedron, sample.saved / "cache/rubble.sim.obj");
  EXPECT_EQ(StoneLibrary::Load(sample.saved.path()).Get("rubble").simulation_mesh.faces.size(), 4u);

  // Editing the mesh file makes the cache stale: the stone is rebuilt.
  TriangleMesh bigger = geometry::MakeBox({30, 10, 5});
  geometry::ExportMesh(bigger, sample.saved / "block.obj");
  const StoneLibrary reloaded = StoneLibrary::Load(sample.saved.path());
  EXPECT_NEAR(reloaded.Get("block").mass.volume, 0.0015, 1e-12);
  // So does editing the unit in the manifest.
  auto manifest = nlohmann::json::parse(ReadText(sample.saved / "manifest.json"));
  manifest["stones"][0]["unit"] = "mm";
  manifest["stones"][0]["density_kg_m3"] = 1000.0;
  WriteText(sample.saved / "manifest.json", manifest.dump());
  const StoneLibrary in_millimetres = StoneLibrary::Load(sample.saved.path());
  const Stone& block = in_millimetres.Get("block");
  EXPECT_NEAR(block.mass.volume, 1.5e-6, 1e-15);
  EXPECT_NEAR(block.mass.mass, 1.5e-3, 1e-12);
}

// An estimated stone (issue 20) is added to a library, saved and loaded
// with what is known of it; a bad `estimated` block is named.
TEST(StoneLibrary, EstimatedStonesKeepTheirEstimateThroughSaveAndLoad) {
  TempDir dir("estimated");
  StoneLibrary library = StoneLibrary::FromStones({});
  Stone stone = BuildStone("unknown-scene-1", "scene.pcd (estimated)",
                           geometry::MakeBox({0.1, 0.08, 0.05}), ImportOptions{});
  stone.estimate = StoneEstimate{"a method", 3.5e-4, 4.5e-4, "scene.pcd"};
  library.Add(stone);
  EXPECT_EQ(ErrorOf([&] { library.Add(stone); }), "stone id 'unknown-scene-1' appears twice");
  library.Save(dir.path());
  const StoneLibrary loaded = StoneLibrary::Load(dir.path());
  const Stone& back = loaded.Get("unknown-scene-1");
  ASSERT_TRUE(back.estimate.has_value());
  EXPECT_EQ(back.estimate->method, "a method");
  EXPECT_DOUBLE_EQ(back.estimate->volume_low, 3.5e-4);
  EXPECT_DOUBLE_EQ(back.estimate->volume_high, 4.5e-4);
  EXPECT_EQ(back.estimate->source, "scene.pcd");
  EXPECT_NEAR(back.mass.volume, 4e-4, 1e-12);

  geometry::ExportMesh(geometry::MakeBox({10, 10, 10}), dir / "a.obj");
  WriteText(dir / "manifest.json",
            R"({"schema": "cairn.stones/1", "stones": [{"id": "a", "file": "a.obj", )"
            R"("estimated": {"volume_low_m3": 2, "volume_high_m3": 1}}]})");
  EXPECT_EQ(ErrorOf([&] { StoneLibrary::Load(dir.path()); }),
            (dir / "manifest.json").string() +
                ": stone 'a': 'estimated': need 0 <= volume_low_m3 <= volume_high_m3");
}

TEST(StoneLibrary, LoadErrorsNameThePath) {
  TempDir dir("errors");
  const std::string manifest = (dir / "manifest.json").string();
  EXPECT_EQ(ErrorOf([&] { StoneLibrary::Load(dir / "none"); }),
            (dir / "none").string() + ": not a stone library folder");
  EXPECT_EQ(ErrorOf([&] { StoneLibrary::Load(dir.path()); }), manifest + ": no such file");
  WriteText(dir / "manifest.json", "{\"schema\": ");
  EXPECT_EQ(
      ErrorOf([&] { StoneLibrary::Load(dir.path()); }).rfind(manifest + ": not valid JSON (", 0),
      0u);
  WriteText(dir / "manifest.json", R"({"schema": "cairn.stones/9", "stones": []})");
  EXPECT_EQ(ErrorOf([&] { StoneLibrary::Load(dir.path()); }),
            manifest + ": schema 'cairn.stones/9' is not 'cairn.stones/1'");
  WriteText(
      dir / "manifest.json",
      R"({"schema": "cairn.stones/1", "stones": [{"id": "a", "file": "a.obj"}, {"id": "a", "file": "b.obj"}]})");
  EXPECT_EQ(ErrorOf([&] { StoneLibrary::Load(dir.path()); }),
            manifest + ": stone id 'a' appears twice");
  WriteText(dir / "manifest.json",
            R"({"schema": "cairn.stones/1", "stones": [{"id": "a", "file": "a.obj"}]})");
  EXPECT_EQ(ErrorOf([&] { StoneLibrary::Load(dir.path()); }),
            manifest + ": stone 'a': mesh file 'a.obj' is missing");
  WriteText(
      dir / "manifest.json",
      R"({"schema": "cairn.stones/1", "stones": [{"id": "a", "file": "a.obj", "density_kg_m3": -1}]})");
  EXPECT_EQ(ErrorOf([&] { StoneLibrary::Load(dir.path()); }),
            manifest + ": stone 'a': density -1 kg/m^3 is not positive");
  geometry::ExportMesh(geometry::MakeBox({10, 10, 10}), dir / "a.obj");
  WriteText(
      dir / "manifest.json",
      R"({"schema": "cairn.stones/1", "stones": [{"id": "a", "file": "a.obj", "model_cloud": "a.pcd"}]})");
  EXPECT_EQ(ErrorOf([&] { StoneLibrary::Load(dir.path()); }),
            manifest + ": stone 'a': model cloud 'a.pcd' is missing");
  // A hand-written manifest without a cache works: the stone is built on load.
  geometry::ExportMesh(geometry::MakeBox({10, 10, 10}), dir / "a.obj");
  WriteText(
      dir / "manifest.json",
      R"({"schema": "cairn.stones/1", "stones": [{"id": "a", "file": "a.obj", "unit": "cm"}]})");
  const StoneLibrary library = StoneLibrary::Load(dir.path());
  EXPECT_NEAR(library.Get("a").mass.mass, 2.6, 1e-12);
  EXPECT_EQ(library.Get("a").status, StoneStatus::kOk);
}

TEST(StoneLibrary, ImportDirectoryErrors) {
  TempDir dir("import-errors");
  EXPECT_EQ(ErrorOf([&] { StoneLibrary::ImportDirectory(dir.path(), ImportOptions{}); }),
            dir.path().string() + ": no mesh files (.obj .ply .stl .gltf .glb .off)");
  geometry::ExportMesh(geometry::MakeBox({1, 1, 1}), dir / "a.obj");
  geometry::ExportMesh(geometry::MakeBox({1, 1, 1}), dir / "a.stl");
  EXPECT_EQ(ErrorOf([&] { StoneLibrary::ImportDirectory(dir.path(), ImportOptions{}); }),
            dir.path().string() + ": 'a.obj' and 'a.stl' would both be stone 'a'");
}

TEST(StoneLibrary, DecompositionGivesSeveralParts) {
  ImportOptions options;
  options.collision = CollisionKind::kDecomposition;
  options.unit = "m";
  const Stone stone =
      BuildStone("rubble", "rubble", GenerateStoneMesh(StoneStyle::kRubble, 11), options);
  ASSERT_EQ(stone.status, StoneStatus::kOk) << stone.refusal;
  EXPECT_EQ(stone.collision_kind, CollisionKind::kDecomposition);
  ASSERT_GE(stone.collision_parts.size(), 1u);
  const Eigen::AlignedBox3d bounds = stone.simulation_mesh.Bounds();
  for (const auto& part : stone.collision_parts) {
    EXPECT_GE(part.points.size(), 4u);
    for (const auto& p : part.points) EXPECT_LT(bounds.exteriorDistance(p), 1e-9);
  }
  EXPECT_GE(stone.hull_volume_ratio, 1.0);
}

}  // namespace
}  // namespace cairn::stones
