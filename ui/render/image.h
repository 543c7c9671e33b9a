#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace cairn::render {

/// An 8-bit RGBA picture, rows top to bottom.
struct Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgba;  ///< width * height * 4 bytes

  const std::uint8_t* Pixel(int x, int y) const {
    return rgba.data() + (static_cast<size_t>(y) * static_cast<size_t>(width) + x) * 4;
  }
};

/// The PNG bytes of `image` (for a web response).
/// @throws cairn::InputError for an empty or inconsistent image.
std::string EncodePng(const Image& image);

/// Writes `image` as PNG, atomically (a temporary file renamed into place).
/// @throws cairn::InputError naming the path when it cannot be written.
void WritePng(const Image& image, const std::string& path);

/// Reads a PNG into RGBA.
/// @throws cairn::InputError naming the path when it cannot be read or decoded.
Image ReadPng(const std::string& path);

}  // namespace cairn::render
