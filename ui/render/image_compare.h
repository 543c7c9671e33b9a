#pragma once

#include "ui/render/image.h"

namespace cairn::render {

/// How two pictures differ.
struct ImageComparison {
  bool same_size = false;
  /// Fraction of pixels whose every channel differs by at most the tolerance
  /// (0 when the sizes differ).
  double pass_fraction = 0.0;
  int failing_pixels = 0;
  int max_channel_difference = 0;  ///< over all pixels and RGB(A) channels, 0..255
  /// The expected picture, faded to grey, with failing pixels in red (bright
  /// for large differences). Empty when the sizes differ.
  Image diff;
};

/// Compares `actual` with `expected` channel by channel (RGBA).
/// Precondition: channel_tolerance in 0..255.
ImageComparison CompareImages(const Image& actual, const Image& expected, int channel_tolerance);

/// True when an image is not blank: at least `min_fraction` of its pixels
/// differ from its top left pixel by more than `threshold` in some channel.
bool HasContent(const Image& image, double min_fraction = 0.01, int threshold = 8);

}  // namespace cairn::render
