#pragma once
// Glyph atlases baked from a TrueType font with stb_truetype, one per pixel
// size, so labels are drawn as crisp textured quads at any size.

#include <GL/gl.h>

#include <map>
#include <memory>
#include <string>
#include <vector>

namespace cairn::render::internal {

/// One quad of a laid-out string: pixel rectangle (y down) and atlas
/// texture coordinates.
struct GlyphQuad {
  float x0, y0, x1, y1;
  float s0, t0, s1, t1;
};

/// The font file the renderer uses: $CAIRN_FONT when set, else DejaVu Sans
/// (Debian's fonts-dejavu-core), bold or regular.
std::string DefaultFontPath(bool bold);

class FontAtlas {
 public:
  /// Does not touch the file until text is first laid out.
  explicit FontAtlas(std::string font_path);
  ~FontAtlas();
  FontAtlas(const FontAtlas&) = delete;
  FontAtlas& operator=(const FontAtlas&) = delete;

  struct Layout {
    std::vector<GlyphQuad> quads;  ///< relative to the top left of the text box
    float width = 0, height = 0;   ///< of the text box (one line)
    GLuint texture = 0;            ///< the R8 atlas to sample
  };
  /// Lays out one line of ASCII text at `size_px` (clamped to 6..160).
  /// Needs a current OpenGL context (the atlas texture is made on first use).
  /// @throws cairn::EnvironmentError naming the font file when it cannot be
  ///         read or parsed.
  Layout LayOut(const std::string& text, float size_px);

 private:
  struct Baked;
  const Baked& Get(int size_px);
  std::string path_;
  std::vector<unsigned char> file_;
  std::map<int, std::unique_ptr<Baked>> baked_;
};

}  // namespace cairn::render::internal
