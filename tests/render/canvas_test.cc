// The CPU canvas of figures (render/canvas.h): its text is the renderer's
// font, measured and drawn where TextWidth says; a missing font is one
// clear error; pictures scale into their box.
#include "ui/render/canvas.h"

#include <gtest/gtest.h>
#include <stdlib.h>

#include <string>

#include "engine/core/error.h"
#include "ui/render/figures.h"

namespace cairn::render {
namespace {

// The columns of `image` holding a pixel darker than the white background.
std::pair<int, int> InkedColumns(const Image& image) {
  int first = image.width, last = -1;
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x)
      if (image.Pixel(x, y)[0] < 200) first = std::min(first, x), last = std::max(last, x);
  return {first, last};
}

TEST(Canvas, TextIsDrawnWhereItsWidthSays) {
  Canvas canvas(400, 60);
  const std::string text = "Stack level 12";
  const int width = Canvas::TextWidth(text, 20.0f);
  EXPECT_GT(width, 100);
  EXPECT_LT(width, 200);
  EXPECT_GT(Canvas::TextWidth(text, 40.0f), 2 * width - 4) << "width grows with the size";
  canvas.Text(50, 10, text, 20.0f, Rgb{0, 0, 0});
  const auto [first, last] = InkedColumns(canvas.image());
  EXPECT_GE(first, 50);
  EXPECT_LE(first, 53);
  EXPECT_LE(last, 50 + width);
  EXPECT_GE(last, 50 + width - 6);
  // Bold is wider.
  EXPECT_GT(Canvas::TextWidth(text, 20.0f, true), width);
}

TEST(Canvas, AMissingFontIsOneClearError) {
  setenv("CAIRN_FONT", "/nonexistent/font.ttf", 1);
  try {
    Canvas::TextWidth("x", 12.0f);
    ADD_FAILURE() << "no error";
  } catch (const EnvironmentError& error) {
    EXPECT_EQ(std::string(error.what()),
              "font /nonexistent/font.ttf cannot be read (install fonts-dejavu-core or set "
              "CAIRN_FONT)");
  }
  unsetenv("CAIRN_FONT");
}

TEST(Canvas, APictureScalesIntoItsBoxKeepingItsShape) {
  Canvas picture(100, 50, Rgb{0, 0, 0});
  Canvas canvas(200, 200);
  canvas.Blit(picture.image(), 0, 0, 200, 200);
  // 100 x 50 into 200 x 200: 200 x 100, centred vertically.
  EXPECT_EQ(canvas.image().Pixel(100, 49)[0], 255);
  EXPECT_EQ(canvas.image().Pixel(100, 50)[0], 0);
  EXPECT_EQ(canvas.image().Pixel(100, 149)[0], 0);
  EXPECT_EQ(canvas.image().Pixel(100, 150)[0], 255);
}

TEST(Canvas, LinesHaveTheirWidthAndSoftEdges) {
  Canvas canvas(100, 40);
  canvas.Line(10, 20, 90, 20, 4.0, Rgb{0, 0, 0});
  // Pixel rows 18..21 lie within 2 px of y = 20 (their centres at 18.5 .. 21.5).
  EXPECT_EQ(canvas.image().Pixel(50, 18)[0], 0);
  EXPECT_EQ(canvas.image().Pixel(50, 21)[0], 0);
  EXPECT_EQ(canvas.image().Pixel(50, 15)[0], 255);
  EXPECT_EQ(canvas.image().Pixel(50, 24)[0], 255);
  // A slanted line's edge pixels are partly covered, not all or nothing.
  Canvas slanted(100, 100);
  slanted.Line(10, 10, 90, 60, 2.0, Rgb{0, 0, 0});
  int partial = 0;
  for (int y = 0; y < 100; ++y)
    for (int x = 0; x < 100; ++x) {
      const int v = slanted.image().Pixel(x, y)[0];
      partial += v > 20 && v < 235;
    }
  EXPECT_GT(partial, 60);
  // Dashes leave gaps.
  Canvas dashed(100, 20);
  dashed.Line(0, 10, 100, 10, 2.0, Rgb{0, 0, 0}, 10.0);
  EXPECT_LT(dashed.image().Pixel(5, 10)[0], 50);
  EXPECT_EQ(dashed.image().Pixel(15, 10)[0], 255);
}

TEST(TileSheet, EveryTileHasItsPlace) {
  std::vector<SheetTile> tiles(7);
  for (size_t i = 0; i < tiles.size(); ++i) {
    tiles[i].title = "#" + std::to_string(i + 1);
    tiles[i].caption = "a caption far too long to fit the width of one tile, so it is cut";
    tiles[i].good = i % 2 == 0;
  }
  const Image sheet = DrawTileSheet(tiles, "Sweep", 120, 90);
  // 7 tiles of 120 x 90: 3 columns (about 3:2), 3 rows.
  EXPECT_EQ(sheet.width, 12 + 3 * 132);
  EXPECT_EQ(sheet.height, 44 + 3 * (90 + 44 + 12) + 12);
  // The first tile's band is green (good), the second's red.
  EXPECT_GT(sheet.Pixel(12 + 60, 44 + 91)[1], 120);
  EXPECT_GT(sheet.Pixel(12 + 132 + 60, 44 + 91)[0], 180);
}

}  // namespace
}  // namespace cairn::render
