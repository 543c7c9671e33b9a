#include "ui/render/internal/font_atlas.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iterator>

// stb is C-style; its code trips -Wextra, which is not ours to fix.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wsign-compare"
#define STB_RECT_PACK_IMPLEMENTATION
#include <stb_rect_pack.h>
#define STB_TRUETYPE_IMPLEMENTATION
#include <stb_truetype.h>
#pragma GCC diagnostic pop

#include "engine/core/error.h"

namespace cairn::render::internal {

namespace {
constexpr int kFirstChar = 32;
constexpr int kCharCount = 95;  // printable ASCII
}  // namespace

std::string DefaultFontPath(bool bold) {
  if (const char* custom = std::getenv("CAIRN_FONT"); custom != nullptr && *custom != '\0') {
    return custom;
  }
  return bold ? "/usr/share/fonts/truetype/dejavu/DejaVuSans-Bold.ttf"
              : "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";
}

struct FontAtlas::Baked {
  GLuint texture = 0;
  int width = 0, height = 0;
  float ascent = 0, descent = 0;
  stbtt_packedchar chars[kCharCount];
  ~Baked() {
    if (texture != 0) glDeleteTextures(1, &texture);
  }
};

FontAtlas::FontAtlas(std::string font_path) : path_(std::move(font_path)) {}

FontAtlas::~FontAtlas() = default;

const FontAtlas::Baked& FontAtlas::Get(int size_px) {
  if (auto found = baked_.find(size_px); found != baked_.end()) return *found->second;
  if (file_.empty()) {
    std::ifstream in(path_, std::ios::binary);
    if (!in) {
      throw EnvironmentError("font " + path_ +
                             " cannot be read (install fonts-dejavu-core or set CAIRN_FONT)");
    }
    file_.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    stbtt_fontinfo info;
    if (file_.empty() ||
        !stbtt_InitFont(&info, file_.data(), stbtt_GetFontOffsetForIndex(file_.data(), 0))) {
      file_.clear();
      throw EnvironmentError("font " + path_ + " is not a TrueType font stb_truetype can parse");
    }
  }
  auto baked = std::make_unique<Baked>();
  const float size = static_cast<float>(size_px);
  std::vector<unsigned char> pixels;
  for (int dimension = 256;; dimension *= 2) {
    if (dimension > 4096) {
      throw EnvironmentError("font " + path_ + ": glyphs at " + std::to_string(size_px) +
                             " px do not fit a 4096 px atlas");
    }
    pixels.assign(static_cast<size_t>(dimension) * dimension, 0);
    stbtt_pack_context context;
    if (!stbtt_PackBegin(&context, pixels.data(), dimension, dimension, 0, 1, nullptr)) continue;
    // Horizontal oversampling sharpens small text under bilinear filtering.
    stbtt_PackSetOversampling(&context, size_px <= 40 ? 2 : 1, 1);
    const int ok = stbtt_PackFontRange(&context, file_.data(), 0, STBTT_POINT_SIZE(size),
                                       kFirstChar, kCharCount, baked->chars);
    stbtt_PackEnd(&context);
    if (ok) {
      baked->width = baked->height = dimension;
      break;
    }
  }
  float line_gap = 0;
  stbtt_GetScaledFontVMetrics(file_.data(), 0, STBTT_POINT_SIZE(size), &baked->ascent,
                              &baked->descent, &line_gap);
  glGenTextures(1, &baked->texture);
  glBindTexture(GL_TEXTURE_2D, baked->texture);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glTexImage2D(GL_TEXTURE_2D, 0, GL_R8, baked->width, baked->height, 0, GL_RED, GL_UNSIGNED_BYTE,
               pixels.data());
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  return *(baked_[size_px] = std::move(baked));
}

FontAtlas::Layout FontAtlas::LayOut(const std::string& text, float size_px) {
  const int size = static_cast<int>(std::lround(std::clamp(size_px, 6.0f, 160.0f)));
  const Baked& baked = Get(size);
  Layout layout;
  layout.texture = baked.texture;
  float x = 0, y = baked.ascent;
  for (unsigned char c : text) {
    if (c < kFirstChar || c >= kFirstChar + kCharCount) c = '?';
    stbtt_aligned_quad q;
    stbtt_GetPackedQuad(baked.chars, baked.width, baked.height, c - kFirstChar, &x, &y, &q, 0);
    if (c != ' ') layout.quads.push_back({q.x0, q.y0, q.x1, q.y1, q.s0, q.t0, q.s1, q.t1});
  }
  layout.width = x;
  layout.height = baked.ascent - baked.descent;
  return layout;
}

}  // namespace cairn::render::internal
