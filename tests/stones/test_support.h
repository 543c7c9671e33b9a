// Helpers shared by the stone tests: temporary folders, an OBJ reader and a
// mass integrator that share no code with the engine, so they check it.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace cairn::stones::testing {

/// A fresh folder under the system temp dir, removed when the object dies.
class TempDir {
 public:
  explicit TempDir(const std::string& name) {
    std::random_device device;
    path_ = std::filesystem::temp_directory_path() /
            ("cairn-stones-" + name + "-" + std::to_string(device()));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code error;
    std::filesystem::remove_all(path_, error);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

inline void WriteText(const std::filesystem::path& file, const std::string& text) {
  std::ofstream out(file, std::ios::binary);
  out << text;
}

inline std::string ReadText(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

inline std::string SharedStone(const std::string& relative) {
  return std::string(CAIRN_SHARED_DIR) + "/stones/scanned/" + relative;
}

/// Triangles of an OBJ file ("v" and "f" lines only), coordinates times `scale`.
inline std::vector<std::array<Eigen::Vector3d, 3>> ReadObjTriangles(
    const std::filesystem::path& file, double scale) {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::array<Eigen::Vector3d, 3>> triangles;
  std::ifstream in(file);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    std::string tag;
    fields >> tag;
    if (tag == "v") {
      Eigen::Vector3d v;
      fields >> v.x() >> v.y() >> v.z();
      vertices.push_back(v * scale);
    } else if (tag == "f") {
      std::vector<int> corners;
      std::string token;
      while (fields >> token) corners.push_back(std::stoi(token.substr(0, token.find('/'))) - 1);
      for (size_t k = 1; k + 1 < corners.size(); ++k) {
        triangles.push_back({vertices.at(static_cast<size_t>(corners[0])),
                             vertices.at(static_cast<size_t>(corners[k])),
                             vertices.at(static_cast<size_t>(corners[k + 1]))});
      }
    }
  }
  return triangles;
}

/// Volume and centre of mass of the solid bounded by `triangles`, by
/// integrating along z over a grid of `n` x `n` columns: each column is cut
/// by the surface, and the inside is where the ray parity is odd (a
/// point-in-mesh test by ray casting). Independent of orientation and of the
/// engine's divergence-theorem formulas.
struct ColumnIntegral {
  double volume = 0.0;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  int odd_columns = 0;  ///< columns with an odd number of hits (grazing rays), skipped
};

inline ColumnIntegral IntegrateByColumns(
    const std::vector<std::array<Eigen::Vector3d, 3>>& triangles, int n) {
  Eigen::Vector2d low(1e300, 1e300), high(-1e300, -1e300);
  for (const auto& t : triangles) {
    for (const auto& v : t) {
      low = low.cwiseMin(v.head<2>());
      high = high.cwiseMax(v.head<2>());
    }
  }
  const Eigen::Vector2d step = (high - low) / n;
  // Column centres are offset by irrational fractions so rays do not pass
  // exactly through vertices or edges of a mesh written on a decimal grid.
  const double offset_x = 0.5 + 0.0137 * std::sqrt(2.0), offset_y = 0.5 - 0.0111 * std::sqrt(3.0);
  std::vector<std::vector<double>> hits(static_cast<size_t>(n) * static_cast<size_t>(n));
  for (const auto& t : triangles) {
    Eigen::Vector2d t_low = t[0].head<2>().cwiseMin(t[1].head<2>()).cwiseMin(t[2].head<2>());
    Eigen::Vector2d t_high = t[0].head<2>().cwiseMax(t[1].head<2>()).cwiseMax(t[2].head<2>());
    const int i0 =
        std::max(0, static_cast<int>(std::floor((t_low.x() - low.x()) / step.x() - offset_x)));
    const int i1 =
        std::min(n - 1, static_cast<int>(std::ceil((t_high.x() - low.x()) / step.x() - offset_x)));
    const int j0 =
        std::max(0, static_cast<int>(std::floor((t_low.y() - low.y()) / step.y() - offset_y)));
    const int j1 =
        std::min(n - 1, static_cast<int>(std::ceil((t_high.y() - low.y()) / step.y() - offset_y)));
    const Eigen::Vector2d a = t[0].head<2>(), b = t[1].head<2>(), c = t[2].head<2>();
    const double area = (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
    if (area == 0.0) continue;  // seen edge-on: no crossing
    for (int i = i0; i <= i1; ++i) {
      for (int j = j0; j <= j1; ++j) {
        const Eigen::Vector2d p(low.x() + (i + offset_x) * step.x(),
                                low.y() + (j + offset_y) * step.y());
        const double w0 = ((b - p).x() * (c - p).y() - (b - p).y() * (c - p).x()) / area;
        const double w1 = ((c - p).x() * (a - p).y() - (c - p).y() * (a - p).x()) / area;
        const double w2 = 1.0 - w0 - w1;
        if (w0 < 0 || w1 < 0 || w2 < 0) continue;
        hits[static_cast<size_t>(i) * static_cast<size_t>(n) + static_cast<size_t>(j)].push_back(
            w0 * t[0].z() + w1 * t[1].z() + w2 * t[2].z());
      }
    }
  }
  ColumnIntegral result;
  Eigen::Vector3d moment = Eigen::Vector3d::Zero();
  const double cell = step.x() * step.y();
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      auto& z = hits[static_cast<size_t>(i) * static_cast<size_t>(n) + static_cast<size_t>(j)];
      if (z.size() % 2 != 0) {
        ++result.odd_columns;
        continue;
      }
      std::sort(z.begin(), z.end());
      const double x = low.x() + (i + offset_x) * step.x(), y = low.y() + (j + offset_y) * step.y();
      for (size_t k = 0; k + 1 < z.size(); k += 2) {
        const double length = z[k + 1] - z[k];
        result.volume += cell * length;
        moment += cell * Eigen::Vector3d(x * length, y * length,
                                         0.5 * (z[k + 1] * z[k + 1] - z[k] * z[k]));
      }
    }
  }
  result.center = moment / result.volume;
  return result;
}

}  // namespace cairn::stones::testing
