#include "ui/render/image_compare.h"

#include <gtest/gtest.h>

namespace cairn::render {
namespace {

Image Uniform(int w, int h, std::uint8_t v) {
  Image image;
  image.width = w;
  image.height = h;
  image.rgba.assign(static_cast<size_t>(w) * h * 4, v);
  return image;
}

TEST(ImageCompare, IdenticalImagesPassFully) {
  const Image a = Uniform(10, 5, 100);
  const ImageComparison c = CompareImages(a, a, 0);
  EXPECT_TRUE(c.same_size);
  EXPECT_DOUBLE_EQ(c.pass_fraction, 1.0);
  EXPECT_EQ(c.failing_pixels, 0);
  EXPECT_EQ(c.diff.width, 10);
}

TEST(ImageCompare, CountsPixelsOverTheToleranceAndMarksThemRed) {
  const Image expected = Uniform(10, 10, 100);
  Image actual = expected;
  actual.rgba[(3 * 10 + 4) * 4 + 1] = 130;  // one pixel's green +30
  actual.rgba[(5 * 10 + 5) * 4 + 2] = 110;  // another's blue +10: within tolerance
  const ImageComparison c = CompareImages(actual, expected, 16);
  EXPECT_EQ(c.failing_pixels, 1);
  EXPECT_DOUBLE_EQ(c.pass_fraction, 0.99);
  EXPECT_EQ(c.max_channel_difference, 30);
  const std::uint8_t* marked = c.diff.Pixel(4, 3);
  EXPECT_GT(marked[0], 150);
  EXPECT_EQ(marked[1], 0);
  EXPECT_EQ(c.diff.Pixel(5, 5)[0], c.diff.Pixel(5, 5)[1]);  // grey where within tolerance
}

TEST(ImageCompare, DifferentSizesNeverMatch) {
  const ImageComparison c = CompareImages(Uniform(10, 10, 0), Uniform(10, 11, 0), 255);
  EXPECT_FALSE(c.same_size);
  EXPECT_EQ(c.pass_fraction, 0.0);
}

TEST(ImageCompare, BlankImagesHaveNoContent) {
  Image image = Uniform(20, 20, 200);
  EXPECT_FALSE(HasContent(image));
  for (int i = 1; i <= 40; ++i) image.rgba[static_cast<size_t>(i) * 4] = 10;  // 10 %
  EXPECT_TRUE(HasContent(image, 0.05));
  EXPECT_FALSE(HasContent(image, 0.2));
}

}  // namespace
}  // namespace cairn::render
