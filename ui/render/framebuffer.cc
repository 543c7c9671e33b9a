#include "ui/render/framebuffer.h"

#include <GL/gl.h>
#include <GL/glext.h>

#include <algorithm>
#include <stdexcept>
#include <string>

#include "engine/core/error.h"

namespace cairn::render {

namespace {
void MakeTarget(int width, int height, int samples, GLuint* framebuffer, GLuint* color,
                GLuint* depth) {
  glGenFramebuffers(1, framebuffer);
  glBindFramebuffer(GL_FRAMEBUFFER, *framebuffer);
  glGenRenderbuffers(1, color);
  glBindRenderbuffer(GL_RENDERBUFFER, *color);
  if (samples > 1) {
    glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples, GL_RGBA8, width, height);
  } else {
    glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, width, height);
  }
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, *color);
  if (depth != nullptr) {
    glGenRenderbuffers(1, depth);
    glBindRenderbuffer(GL_RENDERBUFFER, *depth);
    if (samples > 1) {
      glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples, GL_DEPTH_COMPONENT24, width,
                                       height);
    } else {
      glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, width, height);
    }
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, *depth);
  }
  const GLenum status = glCheckFramebufferStatus(GL_FRAMEBUFFER);
  if (status != GL_FRAMEBUFFER_COMPLETE) {
    throw EnvironmentError("OpenGL: framebuffer " + std::to_string(width) + "x" +
                           std::to_string(height) + " with " + std::to_string(samples) +
                           " samples is incomplete (status 0x" + std::to_string(status) + ")");
  }
}
}  // namespace

Framebuffer::Framebuffer(int width, int height, int samples)
    : width_(width), height_(height), samples_(samples < 1 ? 1 : samples) {
  if (width <= 0 || height <= 0) {
    throw std::invalid_argument("Framebuffer: size must be positive, got " + std::to_string(width) +
                                "x" + std::to_string(height));
  }
  MakeTarget(width_, height_, samples_, &framebuffer_, &color_, &depth_);
  if (samples_ > 1) {
    MakeTarget(width_, height_, 1, &resolve_framebuffer_, &resolve_color_, nullptr);
  }
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
}

Framebuffer::~Framebuffer() {
  glDeleteFramebuffers(1, &framebuffer_);
  glDeleteRenderbuffers(1, &color_);
  glDeleteRenderbuffers(1, &depth_);
  if (resolve_framebuffer_ != 0) {
    glDeleteFramebuffers(1, &resolve_framebuffer_);
    glDeleteRenderbuffers(1, &resolve_color_);
  }
}

void Framebuffer::Bind() const {
  glBindFramebuffer(GL_FRAMEBUFFER, framebuffer_);
  glViewport(0, 0, width_, height_);
}

void Framebuffer::Clear(const std::array<float, 4>& rgba) const {
  Bind();
  glClearColor(rgba[0], rgba[1], rgba[2], rgba[3]);
  glClearDepth(1.0);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
}

Image Framebuffer::Read() const {
  GLuint source = framebuffer_;
  if (samples_ > 1) {
    glBindFramebuffer(GL_READ_FRAMEBUFFER, framebuffer_);
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, resolve_framebuffer_);
    glBlitFramebuffer(0, 0, width_, height_, 0, 0, width_, height_, GL_COLOR_BUFFER_BIT,
                      GL_NEAREST);
    source = resolve_framebuffer_;
  }
  glBindFramebuffer(GL_READ_FRAMEBUFFER, source);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  Image image;
  image.width = width_;
  image.height = height_;
  image.rgba.resize(static_cast<size_t>(width_) * height_ * 4);
  std::vector<std::uint8_t> bottom_up(image.rgba.size());
  glReadPixels(0, 0, width_, height_, GL_RGBA, GL_UNSIGNED_BYTE, bottom_up.data());
  const size_t row = static_cast<size_t>(width_) * 4;
  for (int y = 0; y < height_; ++y) {
    std::copy_n(bottom_up.data() + static_cast<size_t>(height_ - 1 - y) * row, row,
                image.rgba.data() + static_cast<size_t>(y) * row);
  }
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  return image;
}

}  // namespace cairn::render
