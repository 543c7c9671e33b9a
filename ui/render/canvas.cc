#include "ui/render/canvas.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>
#include <map>
#include <memory>
#include <mutex>
#include <vector>

// The implementation is compiled once, in internal/font_atlas.cc.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#include <stb_truetype.h>
#pragma GCC diagnostic pop

#include "engine/core/error.h"
#include "ui/render/internal/font_atlas.h"

namespace cairn::render {
namespace {

// A font file read once per process and shared by every canvas (fonts do
// not change while Cairn runs).
struct Font {
  std::vector<unsigned char> file;
  stbtt_fontinfo info;
};

const Font& LoadFont(bool bold) {
  static std::mutex mutex;
  static std::map<std::string, std::unique_ptr<Font>> fonts;
  const std::string path = internal::DefaultFontPath(bold);
  std::lock_guard<std::mutex> lock(mutex);
  if (auto found = fonts.find(path); found != fonts.end()) return *found->second;
  auto font = std::make_unique<Font>();
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw EnvironmentError("font " + path +
                           " cannot be read (install fonts-dejavu-core or set CAIRN_FONT)");
  font->file.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  if (font->file.empty() || !stbtt_InitFont(&font->info, font->file.data(),
                                            stbtt_GetFontOffsetForIndex(font->file.data(), 0)))
    throw EnvironmentError("font " + path + " is not a TrueType font stb_truetype can parse");
  return *fonts.emplace(path, std::move(font)).first->second;
}

// Scale for a line `size_px` tall from the top of the ascent to the bottom
// of the descent (stbtt_ScaleForPixelHeight's meaning).
float Scale(const Font& font, float size_px) {
  return stbtt_ScaleForPixelHeight(&font.info, std::clamp(size_px, 4.0f, 400.0f));
}

}  // namespace

Canvas::Canvas(int width, int height, Rgb background) {
  image_.width = std::max(width, 1);
  image_.height = std::max(height, 1);
  image_.rgba.resize(static_cast<size_t>(image_.width) * static_cast<size_t>(image_.height) * 4);
  for (size_t i = 0; i < image_.rgba.size(); i += 4) {
    image_.rgba[i] = background[0];
    image_.rgba[i + 1] = background[1];
    image_.rgba[i + 2] = background[2];
    image_.rgba[i + 3] = 255;
  }
}

void Canvas::Set(int x, int y, const Rgb& c, float alpha) {
  if (x < 0 || y < 0 || x >= image_.width || y >= image_.height || alpha <= 0.0f) return;
  std::uint8_t* p = &image_.rgba[(static_cast<size_t>(y) * image_.width + x) * 4];
  const float a = std::min(alpha, 1.0f);
  for (int k = 0; k < 3; ++k)
    p[k] =
        static_cast<std::uint8_t>(std::lround(p[k] * (1.0f - a) + c[static_cast<size_t>(k)] * a));
  p[3] = 255;
}

void Canvas::Disc(double cx, double cy, double r, const Rgb& c) {
  // Coverage of each pixel by the disc, from its centre's distance to the
  // rim: an anti-aliased edge one pixel wide.
  for (int y = static_cast<int>(std::floor(cy - r - 1));
       y <= static_cast<int>(std::ceil(cy + r + 1)); ++y)
    for (int x = static_cast<int>(std::floor(cx - r - 1));
         x <= static_cast<int>(std::ceil(cx + r + 1)); ++x) {
      const double distance = std::hypot(x + 0.5 - cx, y + 0.5 - cy);
      Set(x, y, c, static_cast<float>(std::clamp(r + 0.5 - distance, 0.0, 1.0)));
    }
}

void Canvas::Line(double x0, double y0, double x1, double y1, double width, const Rgb& c,
                  double dash) {
  // A capsule: each pixel's coverage from its centre's distance to the
  // segment, so a line of any width and slope has an anti-aliased edge;
  // dashes by where the pixel falls along it.
  const double dx = x1 - x0, dy = y1 - y0;
  const double length2 = dx * dx + dy * dy;
  const double length = std::sqrt(length2);
  const double half = 0.5 * width;
  const int left = static_cast<int>(std::floor(std::min(x0, x1) - half - 1));
  const int right = static_cast<int>(std::ceil(std::max(x0, x1) + half + 1));
  const int top = static_cast<int>(std::floor(std::min(y0, y1) - half - 1));
  const int bottom = static_cast<int>(std::ceil(std::max(y0, y1) + half + 1));
  for (int y = std::max(top, 0); y <= std::min(bottom, image_.height - 1); ++y)
    for (int x = std::max(left, 0); x <= std::min(right, image_.width - 1); ++x) {
      const double px = x + 0.5 - x0, py = y + 0.5 - y0;
      const double t = length2 > 0.0 ? std::clamp((px * dx + py * dy) / length2, 0.0, 1.0) : 0.0;
      if (dash > 0.0 && std::fmod(t * length, 2.0 * dash) > dash) continue;
      const double distance = std::hypot(px - t * dx, py - t * dy);
      Set(x, y, c, static_cast<float>(std::clamp(half + 0.5 - distance, 0.0, 1.0)));
    }
}

void Canvas::Rect(int x0, int y0, int x1, int y1, const Rgb& c) {
  for (int y = std::max(y0, 0); y <= std::min(y1, image_.height - 1); ++y)
    for (int x = std::max(x0, 0); x <= std::min(x1, image_.width - 1); ++x) Set(x, y, c);
}

void Canvas::Blit(const Image& picture, int x, int y, int w, int h) {
  if (picture.width <= 0 || picture.height <= 0 || w <= 0 || h <= 0) return;
  const double scale =
      std::min(static_cast<double>(w) / picture.width, static_cast<double>(h) / picture.height);
  const int out_w = std::max(1, static_cast<int>(picture.width * scale));
  const int out_h = std::max(1, static_cast<int>(picture.height * scale));
  const int left = x + (w - out_w) / 2, top = y + (h - out_h) / 2;
  for (int oy = 0; oy < out_h; ++oy) {
    const int sy0 = static_cast<int>(oy / scale);
    const int sy1 = std::max(sy0 + 1, std::min(picture.height, static_cast<int>((oy + 1) / scale)));
    for (int ox = 0; ox < out_w; ++ox) {
      const int sx0 = static_cast<int>(ox / scale);
      const int sx1 =
          std::max(sx0 + 1, std::min(picture.width, static_cast<int>((ox + 1) / scale)));
      double sum[3] = {0, 0, 0};
      int n = 0;
      for (int sy = sy0; sy < sy1 && sy < picture.height; ++sy)
        for (int sx = sx0; sx < sx1 && sx < picture.width; ++sx, ++n) {
          const std::uint8_t* p = picture.Pixel(sx, sy);
          sum[0] += p[0], sum[1] += p[1], sum[2] += p[2];
        }
      if (n == 0) continue;
      Set(left + ox, top + oy,
          Rgb{static_cast<std::uint8_t>(sum[0] / n), static_cast<std::uint8_t>(sum[1] / n),
              static_cast<std::uint8_t>(sum[2] / n)});
    }
  }
}

void Canvas::Text(int x, int y, const std::string& text, float size_px, const Rgb& color,
                  bool bold) {
  const Font& font = LoadFont(bold);
  const float scale = Scale(font, size_px);
  int ascent = 0, descent = 0, gap = 0;
  stbtt_GetFontVMetrics(&font.info, &ascent, &descent, &gap);
  const int baseline = y + static_cast<int>(std::lround(ascent * scale));
  float pen = static_cast<float>(x);
  for (size_t i = 0; i < text.size(); ++i) {
    const int codepoint = static_cast<unsigned char>(text[i]);
    int advance = 0, bearing = 0;
    stbtt_GetCodepointHMetrics(&font.info, codepoint, &advance, &bearing);
    int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
    const float shift = pen - std::floor(pen);
    stbtt_GetCodepointBitmapBoxSubpixel(&font.info, codepoint, scale, scale, shift, 0.0f, &x0, &y0,
                                        &x1, &y1);
    const int w = x1 - x0, h = y1 - y0;
    if (w > 0 && h > 0) {
      std::vector<unsigned char> coverage(static_cast<size_t>(w) * h);
      stbtt_MakeCodepointBitmapSubpixel(&font.info, coverage.data(), w, h, w, scale, scale, shift,
                                        0.0f, codepoint);
      const int left = static_cast<int>(std::floor(pen)) + x0;
      for (int row = 0; row < h; ++row)
        for (int col = 0; col < w; ++col)
          Set(left + col, baseline + y0 + row, color,
              coverage[static_cast<size_t>(row) * w + col] / 255.0f);
    }
    pen += advance * scale;
    if (i + 1 < text.size())
      pen += scale * stbtt_GetCodepointKernAdvance(&font.info, codepoint,
                                                   static_cast<unsigned char>(text[i + 1]));
  }
}

int Canvas::TextWidth(const std::string& text, float size_px, bool bold) {
  const Font& font = LoadFont(bold);
  const float scale = Scale(font, size_px);
  float width = 0.0f;
  for (size_t i = 0; i < text.size(); ++i) {
    const int codepoint = static_cast<unsigned char>(text[i]);
    int advance = 0, bearing = 0;
    stbtt_GetCodepointHMetrics(&font.info, codepoint, &advance, &bearing);
    width += advance * scale;
    if (i + 1 < text.size())
      width += scale * stbtt_GetCodepointKernAdvance(&font.info, codepoint,
                                                     static_cast<unsigned char>(text[i + 1]));
  }
  return static_cast<int>(std::ceil(width));
}

}  // namespace cairn::render
