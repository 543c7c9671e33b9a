#include "engine/perception/rgbd_io.h"

#include <cmath>
#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>

#include "engine/core/atomic_file.h"
#include "engine/core/error.h"
#include "engine/core/json_text.h"

// stb_image, compiled here with static linkage: the render layer compiles
// its own copy for RGBA PNGs, and perception must not depend on it.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wunused-but-set-variable"
#pragma GCC diagnostic ignored "-Wunused-function"
#define STB_IMAGE_STATIC
#define STB_IMAGE_IMPLEMENTATION
#define STBI_ONLY_PNG
#include <stb_image.h>
#pragma GCC diagnostic pop

namespace cairn::perception {
namespace {

// stb_image trusts each PNG chunk's declared length: a chunk claiming 2 GiB
// in a file of 300 bytes made it reallocate 2 GiB (found by fuzzing). The
// chunks are walked here first: each must fit in what is left of the file.
void CheckPngChunks(const std::string& bytes, const std::string& name) {
  size_t at = 8;  // after the signature, which stbi_info checked
  while (at + 12 <= bytes.size()) {
    const auto byte = [&](size_t k) {
      return static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[at + k]));
    };
    const std::uint32_t length = byte(0) << 24 | byte(1) << 16 | byte(2) << 8 | byte(3);
    const std::string type = bytes.substr(at + 4, 4);
    if (length > bytes.size() - at - 12) {
      throw InputError(name + ": truncated (a PNG chunk declares " + std::to_string(length) +
                       " bytes; " + std::to_string(bytes.size() - at - 12) + " are left)");
    }
    if (type == "IEND") return;
    at += 12 + length;
  }
  throw InputError(name + ": truncated (the PNG has no IEND chunk)");
}

double Number(const nlohmann::json& json, const char* key, const std::string& where) {
  if (!json.contains(key)) throw InputError(where + ": no field '" + key + "'");
  if (!json[key].is_number()) throw InputError(where + ": field '" + key + "' is not a number");
  const double value = json[key].get<double>();
  if (!std::isfinite(value)) throw InputError(where + ": field '" + key + "' is not finite");
  return value;
}

}  // namespace

DepthIntrinsics ReadDepthIntrinsics(const std::filesystem::path& path) {
  const std::string where = path.string();
  const nlohmann::json json = ParseJson(ReadFile(path), where);
  if (!json.is_object()) throw InputError(where + ": not a JSON object");
  DepthIntrinsics out;
  const double width = Number(json, "width", where), height = Number(json, "height", where);
  if (width < 1 || height < 1 || width != std::floor(width) || height != std::floor(height) ||
      width > 16384 || height > 16384)
    throw InputError(where + ": width and height must be whole numbers of pixels (1-16384)");
  out.camera.width = static_cast<int>(width);
  out.camera.height = static_cast<int>(height);
  if (json.contains("intrinsic_matrix")) {
    const auto& k = json["intrinsic_matrix"];
    if (!k.is_array() || k.size() != 9)
      throw InputError(where + ": 'intrinsic_matrix' must be 9 numbers (column-major)");
    for (const auto& v : k) {
      if (!v.is_number()) throw InputError(where + ": 'intrinsic_matrix' must be 9 numbers");
    }
    // Column-major 3x3: fx at 0, fy at 4, cx at 6, cy at 7.
    out.camera.fx = k[0].get<double>();
    out.camera.fy = k[4].get<double>();
    out.camera.cx = k[6].get<double>();
    out.camera.cy = k[7].get<double>();
  } else {
    out.camera.fx = Number(json, "fx", where);
    out.camera.fy = Number(json, "fy", where);
    out.camera.cx = Number(json, "cx", where);
    out.camera.cy = Number(json, "cy", where);
  }
  if (!(out.camera.fx > 0) || !(out.camera.fy > 0))
    throw InputError(where + ": the focal lengths fx, fy must be positive");
  if (json.contains("depth_scale")) out.depth_scale = Number(json, "depth_scale", where);
  if (!(out.depth_scale > 0))
    throw InputError(where + ": 'depth_scale' (depth units per metre) must be positive");
  return out;
}

PointCloud ReadDepthImage(const std::filesystem::path& depth_png, const DepthIntrinsics& intrinsics,
                          const std::filesystem::path& color_png) {
  const std::string name = depth_png.string();
  const std::string bytes = ReadFile(depth_png);
  const auto* data = reinterpret_cast<const stbi_uc*>(bytes.data());
  const int size = static_cast<int>(bytes.size());
  int width = 0, height = 0, channels = 0;
  if (!stbi_info_from_memory(data, size, &width, &height, &channels))
    throw InputError(name + ": not a readable PNG (" + stbi_failure_reason() + ")");
  CheckPngChunks(bytes, name);
  if (!stbi_is_16_bit_from_memory(data, size))
    throw InputError(name + ": an 8-bit PNG; a depth image is 16-bit (raw depth units)");
  if (channels != 1)
    throw InputError(name + ": " + std::to_string(channels) + " channels; a depth image has one");
  if (width != intrinsics.camera.width || height != intrinsics.camera.height)
    throw InputError(name + ": " + std::to_string(width) + "x" + std::to_string(height) +
                     " pixels, but the intrinsics are for " +
                     std::to_string(intrinsics.camera.width) + "x" +
                     std::to_string(intrinsics.camera.height));
  stbi_us* depth = stbi_load_16_from_memory(data, size, &width, &height, &channels, 1);
  if (depth == nullptr)
    throw InputError(name + ": not a readable PNG (" + stbi_failure_reason() + ")");
  PointCloud cloud;
  cloud.width = width;
  cloud.height = height;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  cloud.points.assign(static_cast<std::size_t>(width) * height, Eigen::Vector3f(nan, nan, nan));
  std::size_t returns = 0;
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * width + u;
      if (depth[i] == 0) continue;
      const double z = depth[i] / intrinsics.depth_scale;
      cloud.points[i] = (intrinsics.camera.Ray(u, v) * z).cast<float>();
      ++returns;
    }
  }
  stbi_image_free(depth);
  if (returns == 0) throw InputError(name + ": no pixel has a depth (all are 0)");

  if (!color_png.empty()) {
    const std::string color = ReadFile(color_png);
    int cw = 0, ch = 0, cc = 0;
    if (!stbi_info_from_memory(reinterpret_cast<const stbi_uc*>(color.data()),
                               static_cast<int>(color.size()), &cw, &ch, &cc))
      throw InputError(color_png.string() + ": not a readable PNG (" + stbi_failure_reason() + ")");
    if (cw != width || ch != height)
      throw InputError(color_png.string() + ": " + std::to_string(cw) + "x" + std::to_string(ch) +
                       " pixels, but the depth image is " + std::to_string(width) + "x" +
                       std::to_string(height) + " (register colour to depth first)");
  }
  return cloud;
}

}  // namespace cairn::perception
