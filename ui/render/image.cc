#include "ui/render/image.h"

#include <cstdio>
#include <filesystem>

// stb is C-style; its initialisers trip -Wextra, which is not ours to fix.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wunused-but-set-variable"
#define STB_IMAGE_WRITE_IMPLEMENTATION
#include <stb_image_write.h>
#define STB_IMAGE_IMPLEMENTATION
#include <stb_image.h>
#pragma GCC diagnostic pop

#include "engine/core/atomic_file.h"
#include "engine/core/error.h"

namespace cairn::render {

std::string EncodePng(const Image& image) {
  if (image.width <= 0 || image.height <= 0 ||
      image.rgba.size() != static_cast<size_t>(image.width) * image.height * 4) {
    throw InputError("cannot encode an empty or inconsistent image as PNG");
  }
  std::string bytes;
  const auto append = [](void* context, void* data, int size) {
    static_cast<std::string*>(context)->append(static_cast<const char*>(data),
                                               static_cast<size_t>(size));
  };
  if (!stbi_write_png_to_func(append, &bytes, image.width, image.height, 4, image.rgba.data(),
                              image.width * 4)) {
    throw InputError("cannot encode the image as PNG");
  }
  return bytes;
}

void WritePng(const Image& image, const std::string& path) {
  if (image.width <= 0 || image.height <= 0 ||
      image.rgba.size() != static_cast<size_t>(image.width) * image.height * 4) {
    throw InputError(path + ": cannot write an empty or inconsistent image");
  }
  WriteFileAtomically(path, EncodePng(image));
}

Image ReadPng(const std::string& path) {
  int width = 0, height = 0, channels = 0;
  unsigned char* data = stbi_load(path.c_str(), &width, &height, &channels, 4);
  if (data == nullptr) {
    throw InputError(path + ": cannot read PNG (" + stbi_failure_reason() + ")");
  }
  Image image;
  image.width = width;
  image.height = height;
  image.rgba.assign(data, data + static_cast<size_t>(width) * height * 4);
  stbi_image_free(data);
  return image;
}

}  // namespace cairn::render
