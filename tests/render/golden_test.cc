// Screenshot tests: fixed scenes rendered headless and compared with the
// references in tests/golden/. Regenerate them deliberately with
//   CAIRN_UPDATE_GOLDEN=1 ctest --test-dir BUILD -R RenderGolden
// and review the new pictures before committing (docs/rendering.md).
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "tests/render/render_test_support.h"

namespace cairn::render::testing {
namespace {

bool Updating() {
  const char* update = std::getenv("CAIRN_UPDATE_GOLDEN");
  return update != nullptr && std::string(update) == "1";
}

void ExpectGolden(const Image& image, const std::string& name) {
  const GoldenResult result = CompareWithGolden(image, name, name);
  if (result.updated) std::cout << "[ golden ] " << result.message << "\n";
  EXPECT_TRUE(result.matched) << result.message;
}

TEST(RenderGolden, OverlayStackIso) {
  ExpectGolden(RenderScene(OverlayStackScene(), ViewPreset::kIso, 480, 360), "overlay_stack_iso");
}

TEST(RenderGolden, PrimitivesFront) {
  ExpectGolden(RenderScene(PrimitivesScene(), ViewPreset::kFront, 320, 240), "primitives_front");
}

TEST(RenderGolden, PrimitivesTop) {
  ExpectGolden(RenderScene(PrimitivesScene(), ViewPreset::kTop, 320, 240), "primitives_top");
}

TEST(RenderGolden, ContactSheet) {
  GlFixture& gl = GlFixture::Get();
  ContactSheetOptions options;
  options.title = "Test library";
  options.cell_width = 220;
  options.cell_height = 200;
  const auto entries = SheetEntries();
  const ContactSheetLayout layout = LayOutContactSheet(static_cast<int>(entries.size()), options);
  gl.backend->BeginFrame(layout.width, layout.height);
  DrawContactSheet(*gl.renderer, entries, options);
  ExpectGolden(gl.backend->ReadFrame(), "contact_sheet");
}

// The comparison must be sensitive enough to see a stone moved by 1 cm.
TEST(RenderGolden, OneCentimetreMoveFailsAndLeavesDiff) {
  if (Updating()) GTEST_SKIP() << "references are being regenerated";
  const std::filesystem::path golden =
      std::filesystem::path(CAIRN_SOURCE_DIR) / "tests/golden/overlay_stack_iso.png";
  ASSERT_TRUE(std::filesystem::exists(golden)) << golden;
  const std::string output = "overlay_stack_iso_moved_1cm";
  std::filesystem::remove(std::filesystem::path(CAIRN_BINARY_DIR) / "test-output/render" /
                          (output + ".diff.png"));
  const Image moved = RenderScene(OverlayStackScene(0.01), ViewPreset::kIso, 480, 360);
  const GoldenResult result =
      CompareWithGolden(moved, "overlay_stack_iso", output, GoldenTolerance{}, false);
  std::cout << result.message << "\n";
  EXPECT_FALSE(result.matched) << "a stone moved by 1 cm passed the comparison: " << result.message;
  ASSERT_FALSE(result.diff_path.empty());
  EXPECT_TRUE(std::filesystem::exists(result.diff_path)) << result.diff_path;
  EXPECT_TRUE(std::filesystem::exists(result.actual_path)) << result.actual_path;
}

}  // namespace
}  // namespace cairn::render::testing
