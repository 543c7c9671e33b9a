#pragma once

// A CPU canvas for figures (the twin's cost plot, a sweep's contact sheet):
// pixels, anti-aliased discs and lines (coverage from each pixel's distance
// to the shape), rectangles, pictures scaled in, and text in the
// renderer's font (DejaVu Sans through stb_truetype, as the OpenGL labels
// use), blended with coverage so it reads at any size. No OpenGL: figures
// are drawn where no GPU or display is.

#include <array>
#include <cstdint>
#include <string>

#include "ui/render/image.h"

namespace cairn::render {

using Rgb = std::array<std::uint8_t, 3>;

class Canvas {
 public:
  /// A `width` × `height` canvas filled with `background`.
  /// Precondition: width, height > 0.
  Canvas(int width, int height, Rgb background = {255, 255, 255});

  int width() const { return image_.width; }
  int height() const { return image_.height; }

  /// One pixel (outside the canvas: nothing), `alpha` 0..1 blended over what is there.
  void Set(int x, int y, const Rgb& color, float alpha = 1.0f);
  /// A filled disc with an anti-aliased rim.
  void Disc(double cx, double cy, double radius, const Rgb& color);
  /// A line `width` px wide with round ends and anti-aliased edges; `dash`
  /// > 0 draws dashes and gaps of that length.
  void Line(double x0, double y0, double x1, double y1, double width, const Rgb& color,
            double dash = 0.0);
  /// Filled, corners included.
  void Rect(int x0, int y0, int x1, int y1, const Rgb& color);
  /// `picture` scaled (area average) into the box at (x, y) of `w` × `h`,
  /// keeping its aspect ratio, centred.
  void Blit(const Image& picture, int x, int y, int w, int h);

  /// One line of ASCII text, its top left at (x, y), `size_px` tall (the
  /// font's ascent + descent), in the renderer's font (bold or regular).
  /// @throws cairn::EnvironmentError naming the font file when it cannot be
  ///   read or parsed (install fonts-dejavu-core or set CAIRN_FONT).
  void Text(int x, int y, const std::string& text, float size_px, const Rgb& color,
            bool bold = false);
  /// The width in pixels Text would draw. @throws as Text.
  static int TextWidth(const std::string& text, float size_px, bool bold = false);

  const Image& image() const { return image_; }
  Image Take() { return std::move(image_); }

 private:
  Image image_;
};

}  // namespace cairn::render
