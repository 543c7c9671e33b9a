// Headless scripted run of the real studio UI (EGL, offscreen), compared with
// reference screenshots: empty start, library loaded, proposal shown,
// simulation running, drop-test verdict. Set CAIRN_UPDATE_GOLDEN=1 to
// (re)write the references after a deliberate change; look at them first.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>

#include "engine/core/atomic_file.h"
#include "engine/project/project.h"
#include "tests/studio/studio_process.h"
#include "tests/studio/test_library.h"
#include "ui/render/image.h"
#include "ui/render/image_compare.h"

namespace cairn::studio {
namespace {

namespace fs = std::filesystem;

// Runs tests/studio/scripts/NAME headless at 1280 x 720 on the test library
// into `out`. The studio shows the library's path on screen: it runs from the
// library's parent and names the library relatively, so the pictures do not
// depend on where the checkout lives.
int RunStudioScript(const std::string& name, const fs::path& out, std::string* log) {
  const fs::path library = testing::TestLibraryFolder();
  const fs::path script = testing::PrepareScript(
      fs::path(CAIRN_SOURCE_DIR) / "tests/studio/scripts" / name, library.filename(), out);
  return testing::RunLogged("cd '" + library.parent_path().string() + "' && '" +
                                std::string(CAIRN_STUDIO_EXE) +
                                "' --headless --width 1280 --height 720 --script '" +
                                script.string() + "' --out '" + out.string() + "'",
                            out, log);
}

// Compares each screenshot `names` of `out` with tests/golden/studio/; with
// CAIRN_UPDATE_GOLDEN=1 (re)writes the references instead.
void ExpectGoldenScreenshots(const fs::path& out, const std::vector<const char*>& names,
                             const std::string& log) {
  const bool update = std::getenv("CAIRN_UPDATE_GOLDEN") != nullptr;
  const fs::path golden = fs::path(CAIRN_SOURCE_DIR) / "tests/golden/studio";
  for (const char* name : names) {
    SCOPED_TRACE(name);
    const fs::path actual_file = out / (std::string(name) + ".png");
    ASSERT_TRUE(fs::exists(actual_file)) << log;
    const render::Image actual = render::ReadPng(actual_file.string());
    EXPECT_TRUE(render::HasContent(actual));
    const fs::path expected_file = golden / (std::string(name) + ".png");
    if (update) {
      fs::create_directories(golden);
      fs::copy_file(actual_file, expected_file, fs::copy_options::overwrite_existing);
      continue;
    }
    ASSERT_TRUE(fs::exists(expected_file))
        << expected_file << " is missing; run with CAIRN_UPDATE_GOLDEN=1 to create it";
    const render::Image expected = render::ReadPng(expected_file.string());
    // Text and UI are exact; the 3-D view may differ by driver rounding.
    const render::ImageComparison comparison = render::CompareImages(actual, expected, 12);
    ASSERT_TRUE(comparison.same_size);
    if (comparison.pass_fraction < 0.995) {
      render::WritePng(comparison.diff, (out / (std::string(name) + "-diff.png")).string());
      ADD_FAILURE() << name << ": " << comparison.failing_pixels << " pixels differ (max "
                    << comparison.max_channel_difference << "); actual " << actual_file << ", diff "
                    << (out / (std::string(name) + "-diff.png"));
    }
  }
}

TEST(StudioHeadless, ScriptedSessionMatchesTheReferenceScreenshots) {
  const fs::path out = fs::path(CAIRN_BINARY_DIR) / "test-output" / "studio" / "headless-golden";
  fs::remove_all(out);
  std::string log;
  const int status = RunStudioScript("golden.txt", out, &log);
  ASSERT_EQ(status, 0) << log;
  // The session's project was written and holds the accepted tower.
  const project::Project saved = project::ReadProject(out / "golden.cairn");
  EXPECT_FALSE(saved.plan.placements.empty());
  EXPECT_TRUE(saved.plan.stability.evaluated);

  // The exports: the stack as OBJ and glTF with one named node (group) per
  // stone, and a picture of the view.
  const std::string obj = ReadFile(out / "stack.obj");
  const nlohmann::json gltf = nlohmann::json::parse(ReadFile(out / "stack.gltf"));
  EXPECT_EQ(gltf["asset"]["version"], "2.0");
  for (const planning::Placement& placement : saved.plan.placements) {
    EXPECT_NE(obj.find("\ng " + placement.stone_id + "\n"), std::string::npos)
        << placement.stone_id;
    bool named = false;
    for (const nlohmann::json& node : gltf["nodes"])
      named = named || node.value("name", "") == placement.stone_id;
    EXPECT_TRUE(named) << placement.stone_id << " has no node in the glTF";
  }
  // Both hold the same triangles: one OBJ face line per glTF index triple.
  size_t obj_faces = 0;
  for (size_t at = obj.find("\nf "); at != std::string::npos; at = obj.find("\nf ", at + 1)) {
    ++obj_faces;
  }
  EXPECT_GT(obj_faces, 0u);
  size_t gltf_indices = 0;
  for (const nlohmann::json& mesh : gltf["meshes"]) {
    for (const nlohmann::json& primitive : mesh["primitives"]) {
      gltf_indices += gltf["accessors"][primitive["indices"].get<size_t>()]["count"].get<size_t>();
    }
  }
  EXPECT_EQ(gltf_indices, 3 * obj_faces);
  EXPECT_TRUE(render::HasContent(render::ReadPng((out / "view.png").string())));

  ExpectGoldenScreenshots(
      out, {"empty", "library_loaded", "proposal", "simulation_running", "drop_test_verdict"}, log);
}

TEST(StudioHeadless, OperatorConsoleApprovesRejectsStopsAndResumes) {
  const fs::path out = fs::path(CAIRN_BINARY_DIR) / "test-output" / "studio" / "headless-console";
  fs::remove_all(out);
  std::string log;
  // The script's expect_execution lines check the console's state after each
  // decision (2 placed and awaiting, stopped, 3 placed and finished).
  const int status = RunStudioScript("console.txt", out, &log);
  ASSERT_EQ(status, 0) << log;
  ExpectGoldenScreenshots(out,
                          {"console_awaiting", "console_two_placed", "console_rejected",
                           "console_stopped", "console_finished"},
                          log);
}

TEST(StudioHeadless, TheConsoleWithTheCellsArmDrawsTheArmAndItsPath) {
  const fs::path out = fs::path(CAIRN_BINARY_DIR) / "test-output" / "studio" / "headless-arm";
  fs::remove_all(out);
  std::string log;
  // expect_arm fails unless the console's view has the cell and the path of
  // the arm's last motion after the first placement.
  const int status = RunStudioScript("arm.txt", out, &log);
  ASSERT_EQ(status, 0) << log;
  ExpectGoldenScreenshots(out, {"arm_awaiting", "arm_one_placed"}, log);
}

TEST(StudioHeadless, ABadCellFileStopsTheStudioWithOneLine) {
  const fs::path out = fs::path(CAIRN_BINARY_DIR) / "test-output" / "studio" / "headless-bad-cell";
  fs::remove_all(out);
  fs::create_directories(out);
  WriteFileAtomically(out / "cell.json", "{\"model\": \"ur3\"}");
  WriteFileAtomically(out / "script.txt", "frames 1\n");
  std::string log;
  const int status = testing::RunLogged(
      std::string("'") + CAIRN_STUDIO_EXE + "' --headless --width 800 --height 600 --cell '" +
          (out / "cell.json").string() + "' --script '" + (out / "script.txt").string() +
          "' --out '" + out.string() + "'",
      out, &log);
  EXPECT_EQ(status, 1) << log;
  EXPECT_NE(log.find("cairn-studio: Cell: cell.json: "), std::string::npos) << log;
}

TEST(StudioHeadless, AFailingScriptCommandExitsNonZeroWithItsLine) {
  const fs::path out = fs::path(CAIRN_BINARY_DIR) / "test-output" / "studio" / "headless-fail";
  fs::remove_all(out);
  fs::create_directories(out);
  WriteFileAtomically(out / "bad.txt", "frames 1\npress \"No such button\"\n");
  std::string log;
  const int status = testing::RunLogged(
      std::string("'") + CAIRN_STUDIO_EXE + "' --headless --width 800 --height 600 --script '" +
          (out / "bad.txt").string() + "' --out '" + out.string() + "'",
      out, &log);
  EXPECT_EQ(status, 1) << log;
  EXPECT_NE(log.find("bad.txt:2"), std::string::npos) << log;
  EXPECT_NE(log.find("No such button"), std::string::npos) << log;
}

TEST(StudioHeadless, OpeningOverUnsavedChangesAsksAndABadFileKeepsTheWork) {
  const fs::path out = fs::path(CAIRN_BINARY_DIR) / "test-output" / "studio" / "headless-open";
  fs::remove_all(out);
  fs::create_directories(out);
  // "Open" on a dirty design asks first; discarding and opening a file that
  // does not exist fails with a message and leaves the one placement in place.
  WriteFileAtomically(out / "open.txt", "load_library \"" + testing::TestLibraryFolder().string() +
                                            "\"\npress \"Add\"\npress \"Open\"\n"
                                            "press \"Discard and open\"\nframes 1\n"
                                            "expect_placements 1\n");
  std::string log;
  const int status =
      testing::RunLogged(std::string("cd '") + out.string() + "' && '" + CAIRN_STUDIO_EXE +
                             "' --headless --width 1280 --height 720 --script '" +
                             (out / "open.txt").string() + "' --out '" + out.string() + "'",
                         out, &log);
  ASSERT_EQ(status, 0) << log;
  const project::Project final_project = project::ReadProject(out / "final.cairn");
  EXPECT_EQ(final_project.plan.placements.size(), 1u);
}

TEST(StudioHeadless, TheGizmoMovesAndTurnsTheSelectedStoneOneUndoStepPerDrag) {
  const fs::path out = fs::path(CAIRN_BINARY_DIR) / "test-output" / "studio" / "headless-gizmo";
  fs::remove_all(out);
  fs::create_directories(out);
  // The mouse drags the arrows and the ring of the stone just added (and
  // selected); the last drag is undone.
  WriteFileAtomically(out / "gizmo.txt", "load_library \"" + testing::TestLibraryFolder().string() +
                                             "\"\npress \"Add\"\nframes 2\nsave before.cairn\n"
                                             "gizmo x 0.03\ngizmo z 0.02\ngizmo yaw 30\n"
                                             "save moved.cairn\npress \"Undo\"\nframes 1\n"
                                             "save undone.cairn\n");
  std::string log;
  const int status = testing::RunLogged(
      std::string("'") + CAIRN_STUDIO_EXE + "' --headless --width 1280 --height 720 --script '" +
          (out / "gizmo.txt").string() + "' --out '" + out.string() + "'",
      out, &log);
  ASSERT_EQ(status, 0) << log;
  const auto pose = [&](const char* file) {
    const project::Project p = project::ReadProject(out / file);
    EXPECT_EQ(p.plan.placements.size(), 1u);
    return p.plan.placements.at(0).settled_pose;
  };
  const Eigen::Isometry3d before = pose("before.cairn"), moved = pose("moved.cairn"),
                          undone = pose("undone.cairn");
  // The turn is about the vertical through the centre of mass, so compare
  // rotations, and positions after the turn's own shift (undone vs before).
  const Eigen::AngleAxisd turn(moved.rotation() * before.rotation().transpose());
  EXPECT_NEAR(std::abs(turn.axis().z()), 1.0, 1e-6);
  EXPECT_NEAR(turn.angle() * 180.0 / M_PI, 30.0, 1.5);
  EXPECT_TRUE(undone.rotation().isApprox(before.rotation(), 1e-9));
  const Eigen::Vector3d shift = undone.translation() - before.translation();
  EXPECT_NEAR(shift.x(), 0.03, 0.002);
  EXPECT_NEAR(shift.y(), 0.0, 1e-9);
  EXPECT_NEAR(shift.z(), 0.02, 0.002);
}

}  // namespace
}  // namespace cairn::studio
