#pragma once

#include <array>

#include "ui/render/image.h"

namespace cairn::render {

/// An offscreen render target: colour (RGBA8) and depth, optionally
/// multisampled and resolved on read. Needs a current OpenGL 3.3 context.
class Framebuffer {
 public:
  /// @throws std::invalid_argument for a non-positive size,
  ///         cairn::EnvironmentError when the driver rejects the attachments.
  Framebuffer(int width, int height, int samples = 1);
  ~Framebuffer();
  Framebuffer(const Framebuffer&) = delete;
  Framebuffer& operator=(const Framebuffer&) = delete;

  /// Makes this the draw target and sets the viewport to its size.
  void Bind() const;
  /// Clears colour (linear RGBA in 0..1) and depth.
  void Clear(const std::array<float, 4>& rgba) const;
  /// Reads the colour back (resolving multisampling), rows top to bottom.
  Image Read() const;

  int width() const { return width_; }
  int height() const { return height_; }

 private:
  int width_, height_, samples_;
  unsigned framebuffer_ = 0, color_ = 0, depth_ = 0;
  unsigned resolve_framebuffer_ = 0, resolve_color_ = 0;
};

}  // namespace cairn::render
