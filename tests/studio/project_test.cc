// The project document: round trip, atomic save, clear errors for malformed
// and newer files, autosave naming and the recent-files list.
#include "engine/project/project.h"

#include <gtest/gtest.h>

#include <fstream>

#include "engine/core/atomic_file.h"
#include "engine/core/error.h"

namespace cairn::project {
namespace {

namespace fs = std::filesystem;

fs::path TempFolder(const std::string& name) {
  fs::path folder = fs::path(CAIRN_BINARY_DIR) / "test-output" / "studio" / name;
  fs::remove_all(folder);
  fs::create_directories(folder);
  return folder;
}

Project SampleProject() {
  Project project;
  project.library = "assets/stones/default";
  project.tower_count = 5;
  project.plan.library = project.library;
  project.plan.seed = 7;
  planning::Placement placement;
  placement.step = 0;
  placement.stone_id = "limestone_000";
  placement.pose.translation() = Eigen::Vector3d(0.01, -0.02, 0.05);
  placement.pose.linear() =
      Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  placement.settled_pose = placement.pose;
  placement.status = planning::PlacementStatus::kLocked;
  placement.supported_by = "ground";
  placement.cost.total = 0.42;
  project.plan.placements.push_back(placement);
  placement.step = 1;
  placement.stone_id = "river_001";
  placement.status = planning::PlacementStatus::kProposed;
  project.plan.placements.push_back(placement);
  project.overrides["river_001"].friction = 0.45;
  project.overrides["limestone_000"].density = 2400;
  project.camera.distance = 1.7;
  project.camera.target = {0.1, 0.2, 0.3};
  project.toggles.contacts = true;
  project.toggles.ghosts = false;
  return project;
}

TEST(Project, RoundTripKeepsEveryField) {
  const fs::path file = TempFolder("roundtrip") / "tower.cairn";
  const Project saved = SampleProject();
  WriteProject(saved, file);
  const Project loaded = ReadProject(file);
  EXPECT_EQ(loaded.library, saved.library);
  EXPECT_EQ(loaded.tower_count, 5);
  ASSERT_EQ(loaded.plan.placements.size(), 2u);
  EXPECT_EQ(loaded.plan.placements[0].status, planning::PlacementStatus::kLocked);
  EXPECT_EQ(loaded.plan.placements[1].stone_id, "river_001");
  EXPECT_TRUE(loaded.plan.placements[0].pose.isApprox(saved.plan.placements[0].pose, 1e-12));
  EXPECT_DOUBLE_EQ(*loaded.overrides.at("river_001").friction, 0.45);
  EXPECT_FALSE(loaded.overrides.at("river_001").density.has_value());
  EXPECT_DOUBLE_EQ(*loaded.overrides.at("limestone_000").density, 2400);
  EXPECT_DOUBLE_EQ(loaded.camera.distance, 1.7);
  EXPECT_TRUE(loaded.camera.target.isApprox(Eigen::Vector3d(0.1, 0.2, 0.3)));
  EXPECT_TRUE(loaded.toggles.contacts);
  EXPECT_FALSE(loaded.toggles.ghosts);
  // Saving what was loaded and loading it again keeps the poses (to rounding:
  // poses are stored as quaternions, so bits may differ in the last place).
  const fs::path again = file.parent_path() / "again.cairn";
  WriteProject(loaded, again);
  const Project reloaded = ReadProject(again);
  EXPECT_TRUE(reloaded.plan.placements[1].pose.isApprox(saved.plan.placements[1].pose, 1e-12));
}

TEST(Project, NewerSchemaIsRefusedWithAClearMessage) {
  const fs::path file = TempFolder("newer") / "future.cairn";
  nlohmann::json document = ProjectToJson(SampleProject());
  document["schema"] = "cairn.project/2";
  WriteFileAtomically(file, document.dump());
  try {
    ReadProject(file);
    FAIL() << "a newer schema must be refused";
  } catch (const InputError& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find("future.cairn"), std::string::npos) << message;
    EXPECT_NE(message.find("newer Cairn"), std::string::npos) << message;
    EXPECT_NE(message.find("cairn.project/2"), std::string::npos) << message;
  }
}

TEST(Project, MalformedFilesNameTheFileAndTheProblem) {
  const fs::path folder = TempFolder("malformed");
  WriteFileAtomically(folder / "broken.cairn", "{\"schema\": \"cairn.project/1\", ");
  EXPECT_THROW(
      {
        try {
          ReadProject(folder / "broken.cairn");
        } catch (const InputError& error) {
          EXPECT_NE(std::string(error.what()).find("not valid JSON"), std::string::npos);
          throw;
        }
      },
      InputError);

  nlohmann::json document = ProjectToJson(SampleProject());
  document["camera"]["distance_m"] = -1;
  WriteFileAtomically(folder / "camera.cairn", document.dump());
  try {
    ReadProject(folder / "camera.cairn");
    FAIL();
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("distance_m"), std::string::npos) << error.what();
  }

  document = ProjectToJson(SampleProject());
  document["plan"]["placements"][0]["status"] = "floating";
  WriteFileAtomically(folder / "status.cairn", document.dump());
  EXPECT_THROW(ReadProject(folder / "status.cairn"), InputError);

  document = ProjectToJson(SampleProject());
  document.erase("overrides");
  WriteFileAtomically(folder / "missing.cairn", document.dump());
  try {
    ReadProject(folder / "missing.cairn");
    FAIL();
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("'overrides'"), std::string::npos) << error.what();
  }
  EXPECT_THROW(ReadProject(folder / "absent.cairn"), InputError);
}

TEST(Project, AutosaveIsAHiddenSiblingAndNeverTheProjectItself) {
  EXPECT_EQ(AutosavePath("/a/b/tower.cairn", "/state"), fs::path("/a/b/.tower.cairn.autosave"));
  EXPECT_EQ(AutosavePath("", "/state"), fs::path("/state/untitled.cairn.autosave"));
}

TEST(RecentFiles, NewestFirstWithoutDuplicatesAndCapped) {
  const fs::path folder = TempFolder("recent");
  RecentFiles recent(folder / "state" / "recent.json", 3);
  EXPECT_EQ(recent.Load(), "");
  recent.Add(folder / "a.cairn");
  recent.Add(folder / "b.cairn");
  recent.Add(folder / "a.cairn");
  recent.Add(folder / "c.cairn");
  recent.Add(folder / "d.cairn");
  recent.Save();
  RecentFiles reloaded(folder / "state" / "recent.json", 3);
  EXPECT_EQ(reloaded.Load(), "");
  ASSERT_EQ(reloaded.entries().size(), 3u);
  EXPECT_EQ(reloaded.entries()[0].filename(), "d.cairn");
  EXPECT_EQ(reloaded.entries()[1].filename(), "c.cairn");
  EXPECT_EQ(reloaded.entries()[2].filename(), "a.cairn");

  WriteFileAtomically(folder / "state" / "recent.json", "not json");
  RecentFiles broken(folder / "state" / "recent.json");
  EXPECT_NE(broken.Load(), "");
  EXPECT_TRUE(broken.entries().empty());
}

}  // namespace
}  // namespace cairn::project
