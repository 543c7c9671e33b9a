#include "engine/perception/model_cloud.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>

namespace cairn::perception {

PointCloud SampleSurface(const geometry::TriangleMesh& mesh, int count, std::uint64_t seed) {
  if (mesh.empty()) throw std::invalid_argument("SampleSurface: empty mesh");
  if (count < 1) throw std::invalid_argument("SampleSurface: count must be >= 1");
  std::vector<double> cumulative(mesh.faces.size());
  double total = 0.0;
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    const auto& face = mesh.faces[f];
    const Eigen::Vector3d& a = mesh.vertices[face[0]];
    total += 0.5 * (mesh.vertices[face[1]] - a).cross(mesh.vertices[face[2]] - a).norm();
    cumulative[f] = total;
  }
  if (!(total > 0.0)) throw std::invalid_argument("SampleSurface: the mesh has no surface area");
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  PointCloud cloud;
  cloud.points.reserve(count);
  cloud.normals.reserve(count);
  for (int i = 0; i < count; ++i) {
    const double pick = uniform(rng) * total;
    const std::size_t f = std::min<std::size_t>(
        std::lower_bound(cumulative.begin(), cumulative.end(), pick) - cumulative.begin(),
        mesh.faces.size() - 1);
    const auto& face = mesh.faces[f];
    const Eigen::Vector3d& a = mesh.vertices[face[0]];
    const Eigen::Vector3d& b = mesh.vertices[face[1]];
    const Eigen::Vector3d& c = mesh.vertices[face[2]];
    // Uniform in the triangle: fold the unit square onto it.
    double r1 = uniform(rng), r2 = uniform(rng);
    if (r1 + r2 > 1.0) {
      r1 = 1.0 - r1;
      r2 = 1.0 - r2;
    }
    cloud.points.push_back((a + r1 * (b - a) + r2 * (c - a)).cast<float>());
    cloud.normals.push_back(mesh.FaceNormal(static_cast<int>(f)).cast<float>());
  }
  cloud.MarkUnorganized();
  return cloud;
}

PointCloud SampleSurfaceWithSpacing(const geometry::TriangleMesh& mesh, double spacing,
                                    std::uint64_t seed) {
  if (!(spacing > 0.0))
    throw std::invalid_argument("SampleSurfaceWithSpacing: spacing must be > 0");
  const double count = mesh.SurfaceArea() / (spacing * spacing);
  return SampleSurface(mesh, static_cast<int>(std::clamp(count, 1.0, 5e6)), seed);
}

PointCloud StoneModelCloud(const stones::Stone& stone, const std::filesystem::path& library_dir,
                           double spacing, std::uint64_t seed) {
  if (!stone.model_cloud_file.empty()) {
    PointCloud cloud = RemoveNonFinite(ReadPointCloud(library_dir / stone.model_cloud_file));
    return cloud;
  }
  return SampleSurfaceWithSpacing(stone.mesh, spacing, seed);
}

}  // namespace cairn::perception
