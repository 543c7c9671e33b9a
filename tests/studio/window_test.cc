// Acceptance: under Xvfb, cairn-studio in a real GLFW window loads
// assets/stones/default, proposes a 3-stone tower, runs the drop test, saves
// the project and reloads it; the reloaded poses equal the saved ones.
#include <gtest/gtest.h>

#include "engine/project/project.h"
#include "tests/studio/studio_process.h"

namespace cairn::studio {
namespace {

namespace fs = std::filesystem;

TEST(StudioWindow, ProposeDropTestSaveAndReloadUnderXvfb) {
  ASSERT_EQ(std::system("command -v xvfb-run > /dev/null 2>&1"), 0)
      << "xvfb-run is not installed: this test needs Xvfb (run .ci/setup, which installs "
         "xvfb and xauth)";
  const fs::path library = fs::path(CAIRN_SOURCE_DIR) / "assets/stones/default";
  ASSERT_TRUE(fs::exists(library / "manifest.json"))
      << library << " is missing: the default stone library ships with the product";
  const fs::path out = fs::path(CAIRN_BINARY_DIR) / "test-output" / "studio" / "window";
  fs::remove_all(out);
  const fs::path script = testing::PrepareScript(
      fs::path(CAIRN_SOURCE_DIR) / "tests/studio/scripts/window_roundtrip.txt", library, out);
  std::string log;
  const int status =
      testing::RunLogged(std::string("xvfb-run -a -s '-screen 0 1600x900x24' '") +
                             CAIRN_STUDIO_EXE + "' --width 1280 --height 720 --script '" +
                             script.string() + "' --out '" + out.string() + "'",
                         out, &log);
  ASSERT_EQ(status, 0) << log;
  const project::Project saved = project::ReadProject(out / "tower.cairn");
  const project::Project reloaded = project::ReadProject(out / "reloaded.cairn");
  ASSERT_EQ(saved.plan.placements.size(), 3u);
  EXPECT_TRUE(saved.plan.stability.evaluated);
  ASSERT_EQ(reloaded.plan.placements.size(), saved.plan.placements.size());
  for (size_t i = 0; i < saved.plan.placements.size(); ++i) {
    const auto& a = saved.plan.placements[i];
    const auto& b = reloaded.plan.placements[i];
    EXPECT_EQ(a.stone_id, b.stone_id);
    EXPECT_EQ(a.status, b.status);
    // Poses are stored as quaternions: equal to rounding.
    EXPECT_TRUE(a.pose.isApprox(b.pose, 1e-12)) << i;
    EXPECT_TRUE(a.settled_pose.isApprox(b.settled_pose, 1e-12)) << i;
  }
  EXPECT_TRUE(fs::exists(out / "window_verdict.png"));
}

}  // namespace
}  // namespace cairn::studio
