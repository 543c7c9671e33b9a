#include "ui/render/image_compare.h"

#include <algorithm>
#include <cstdlib>

namespace cairn::render {

ImageComparison CompareImages(const Image& actual, const Image& expected, int channel_tolerance) {
  ImageComparison result;
  result.same_size = actual.width == expected.width && actual.height == expected.height &&
                     actual.rgba.size() == expected.rgba.size() && !actual.rgba.empty();
  if (!result.same_size) {
    result.failing_pixels =
        std::max(actual.width * actual.height, expected.width * expected.height);
    return result;
  }
  result.diff.width = expected.width;
  result.diff.height = expected.height;
  result.diff.rgba.resize(expected.rgba.size());
  const size_t pixels = static_cast<size_t>(expected.width) * expected.height;
  for (size_t i = 0; i < pixels; ++i) {
    const std::uint8_t* a = actual.rgba.data() + i * 4;
    const std::uint8_t* e = expected.rgba.data() + i * 4;
    int worst = 0;
    for (int c = 0; c < 4; ++c) worst = std::max(worst, std::abs(int(a[c]) - int(e[c])));
    result.max_channel_difference = std::max(result.max_channel_difference, worst);
    std::uint8_t* d = result.diff.rgba.data() + i * 4;
    if (worst > channel_tolerance) {
      ++result.failing_pixels;
      d[0] = static_cast<std::uint8_t>(std::min(255, 140 + worst));
      d[1] = 0;
      d[2] = 0;
    } else {
      const int grey = (int(e[0]) * 3 + int(e[1]) * 6 + int(e[2])) / 10;
      d[0] = d[1] = d[2] = static_cast<std::uint8_t>(180 + grey / 4 + std::min(worst, 10));
    }
    d[3] = 255;
  }
  result.pass_fraction = 1.0 - static_cast<double>(result.failing_pixels) / pixels;
  return result;
}

bool HasContent(const Image& image, double min_fraction, int threshold) {
  if (image.width <= 0 || image.height <= 0 || image.rgba.empty()) return false;
  const std::uint8_t* reference = image.rgba.data();
  const size_t pixels = static_cast<size_t>(image.width) * image.height;
  size_t differing = 0;
  for (size_t i = 0; i < pixels; ++i) {
    const std::uint8_t* p = image.rgba.data() + i * 4;
    for (int c = 0; c < 3; ++c) {
      if (std::abs(int(p[c]) - int(reference[c])) > threshold) {
        ++differing;
        break;
      }
    }
  }
  return static_cast<double>(differing) >= min_fraction * pixels;
}

}  // namespace cairn::render
