#include "ui/render/demo_scene.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace cairn::render {

namespace {

std::uint32_t Hash(std::uint32_t x) {
  x ^= x >> 16;
  x *= 0x7feb352dU;
  x ^= x >> 15;
  x *= 0x846ca68bU;
  x ^= x >> 16;
  return x;
}

/// Uniform in [0, 1) from a seed and a counter.
double Uniform(std::uint32_t seed, std::uint32_t n) {
  return Hash(seed * 0x9e3779b9U + Hash(n)) / 4294967296.0;
}

double Lattice(std::uint32_t seed, int x, int y, int z) {
  std::uint32_t h = Hash(seed ^ Hash(static_cast<std::uint32_t>(x) * 73856093U ^
                                     static_cast<std::uint32_t>(y) * 19349663U ^
                                     static_cast<std::uint32_t>(z) * 83492791U));
  return h / 4294967296.0 * 2.0 - 1.0;
}

/// Smooth value noise in [-1, 1].
double ValueNoise(std::uint32_t seed, const Eigen::Vector3d& p) {
  const Eigen::Vector3d f = p.array().floor();
  const int x = static_cast<int>(f.x()), y = static_cast<int>(f.y()), z = static_cast<int>(f.z());
  Eigen::Vector3d t = p - f;
  t = t.array() * t.array() * (3.0 - 2.0 * t.array());
  auto lerp = [](double a, double b, double s) { return a + (b - a) * s; };
  const double c00 = lerp(Lattice(seed, x, y, z), Lattice(seed, x + 1, y, z), t.x());
  const double c10 = lerp(Lattice(seed, x, y + 1, z), Lattice(seed, x + 1, y + 1, z), t.x());
  const double c01 = lerp(Lattice(seed, x, y, z + 1), Lattice(seed, x + 1, y, z + 1), t.x());
  const double c11 =
      lerp(Lattice(seed, x, y + 1, z + 1), Lattice(seed, x + 1, y + 1, z + 1), t.x());
  return lerp(lerp(c00, c10, t.y()), lerp(c01, c11, t.y()), t.z());
}

}  // namespace

geometry::TriangleMesh MakeRubbleMesh(std::uint32_t seed, const Eigen::Vector3d& radii, int rings) {
  if ((radii.array() <= 0).any()) {
    throw std::invalid_argument("MakeRubbleMesh: radii must be positive");
  }
  if (rings < 4) throw std::invalid_argument("MakeRubbleMesh: need at least 4 rings");
  geometry::TriangleMesh mesh = geometry::MakeEllipsoid(Eigen::Vector3d::Ones(), rings, rings * 2);
  // Fracture facets: planes that cut the roughened blob flat, as broken stone.
  struct Facet {
    Eigen::Vector3d normal;
    double offset;
  };
  std::vector<Facet> facets;
  const int facet_count = 5 + static_cast<int>(Uniform(seed, 1) * 4);
  for (int k = 0; k < facet_count; ++k) {
    const double u = Uniform(seed, 10 + k * 3), v = Uniform(seed, 11 + k * 3);
    const double phi = 2.0 * 3.14159265358979 * u, cos_theta = 2.0 * v - 1.0;
    const double sin_theta = std::sqrt(std::max(0.0, 1.0 - cos_theta * cos_theta));
    Eigen::Vector3d n(sin_theta * std::cos(phi), sin_theta * std::sin(phi), cos_theta);
    if (k < 2) n = Eigen::Vector3d(0, 0, k == 0 ? -1.0 : 1.0);  // flat-ish bed and top
    facets.push_back({n, 0.72 + 0.2 * Uniform(seed, 12 + k * 3)});
  }
  for (Eigen::Vector3d& p : mesh.vertices) {
    const Eigen::Vector3d d = p.normalized();
    const double bump = 0.10 * ValueNoise(seed, d * 1.6 + Eigen::Vector3d(seed % 7, 0, 0)) +
                        0.04 * ValueNoise(seed + 1, d * 4.5) +
                        0.015 * ValueNoise(seed + 2, d * 11.0);
    Eigen::Vector3d q = d * (1.0 + bump);
    for (const Facet& facet : facets) {
      const double over = q.dot(facet.normal) - facet.offset;
      if (over > 0) q -= over * 0.92 * facet.normal;
    }
    p = q.cwiseProduct(radii);
  }
  return mesh;
}

Eigen::Vector3f StoneColor(int index) {
  static const Eigen::Vector3f kColors[] = {
      {0.34f, 0.27f, 0.19f},   // sandstone
      {0.21f, 0.21f, 0.205f},  // granite
      {0.42f, 0.38f, 0.31f},   // limestone
      {0.15f, 0.17f, 0.19f},   // slate
      {0.33f, 0.18f, 0.10f},   // rusty
      {0.30f, 0.28f, 0.25f},   // gneiss
  };
  const int n = static_cast<int>(sizeof kColors / sizeof kColors[0]);
  return kColors[((index % n) + n) % n];
}

Scene MakeDemoStack(int count, std::uint32_t seed, int per_tower) {
  if (count < 0 || per_tower < 1) {
    throw std::invalid_argument("MakeDemoStack: need count >= 0 and per_tower >= 1");
  }
  Scene scene;
  const int towers = (count + per_tower - 1) / per_tower;
  const int columns = std::max(1, static_cast<int>(std::ceil(std::sqrt(double(towers)))));
  std::vector<double> tower_top(static_cast<size_t>(towers), 0.0);
  for (int i = 0; i < count; ++i) {
    const int tower = i / per_tower, level = i % per_tower;
    const std::uint32_t s = seed * 1000U + static_cast<std::uint32_t>(i);
    // Wider stones low, smaller ones high, as a mason stacks.
    const double scale = 1.0 - 0.08 * level;
    const Eigen::Vector3d radii(0.075 * scale * (0.85 + 0.3 * Uniform(s, 100)),
                                0.060 * scale * (0.85 + 0.3 * Uniform(s, 101)),
                                0.032 * scale * (0.85 + 0.3 * Uniform(s, 102)));
    auto mesh = std::make_shared<geometry::TriangleMesh>(MakeRubbleMesh(s, radii));
    const Eigen::AlignedBox3d local = mesh->Bounds();
    SceneMesh item;
    item.mesh = mesh;
    const double yaw = 2.0 * 3.14159265358979 * Uniform(s, 103);
    const Eigen::Vector2d cell((tower % columns) * 0.3, (tower / columns) * 0.3);
    const Eigen::Vector2d jitter(0.012 * (Uniform(s, 104) - 0.5), 0.012 * (Uniform(s, 105) - 0.5));
    item.pose = Eigen::Translation3d(cell.x() + jitter.x(), cell.y() + jitter.y(),
                                     tower_top[tower] - local.min().z()) *
                Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ());
    tower_top[tower] += local.max().z() - local.min().z();
    item.color = StoneColor(i);
    OverlayMarker com;
    com.position = item.pose * Eigen::Vector3d(0, 0, 0);
    com.style = MarkerStyle::kCenterOfMass;
    com.radius_px = 6.0f;
    scene.markers.push_back(com);
    scene.meshes.push_back(std::move(item));
  }
  return scene;
}

}  // namespace cairn::render
