#include "engine/stones/stone_generator.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <map>
#include <tuple>
#include <vector>

#include "engine/core/error.h"

namespace cairn::stones {

using geometry::TriangleMesh;

namespace {

constexpr double kPi = 3.14159265358979323846;

uint64_t SplitMix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// A cube subdivided into `n` x `n` quads per side and projected onto the unit
// sphere with the equal-angle map: nearly uniform directions, and grid lines
// that follow a box's faces (good for flat-faced stones).
TriangleMesh UnitCubeSphere(int n) {
  TriangleMesh mesh;
  std::map<std::array<int, 3>, int> index_of;
  auto vertex = [&](std::array<int, 3> lattice) {
    auto [it, inserted] = index_of.emplace(lattice, static_cast<int>(mesh.vertices.size()));
    if (inserted) {
      Eigen::Vector3d d;
      for (int k = 0; k < 3; ++k) d[k] = std::tan(0.25 * kPi * lattice[static_cast<size_t>(k)] / n);
      mesh.vertices.push_back(d.normalized());
    }
    return it->second;
  };
  for (int axis = 0; axis < 3; ++axis) {
    for (int side = -1; side <= 1; side += 2) {
      const int u_axis = (axis + 1) % 3, v_axis = (axis + 2) % 3;
      for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
          std::array<int, 4> corner;
          for (int c = 0; c < 4; ++c) {
            std::array<int, 3> lattice{};
            lattice[static_cast<size_t>(axis)] = side * n;
            lattice[static_cast<size_t>(u_axis)] = 2 * (i + (c == 1 || c == 2)) - n;
            lattice[static_cast<size_t>(v_axis)] = 2 * (j + (c >= 2)) - n;
            corner[static_cast<size_t>(c)] = vertex(lattice);
          }
          // Alternate the diagonals so no direction is favoured.
          const bool flip = ((i + j) & 1) != 0;
          std::array<Eigen::Vector3i, 2> triangles =
              flip
                  ? std::array<Eigen::Vector3i, 2>{Eigen::Vector3i(corner[0], corner[1], corner[2]),
                                                   Eigen::Vector3i(corner[0], corner[2], corner[3])}
                  : std::array<Eigen::Vector3i, 2>{
                        Eigen::Vector3i(corner[0], corner[1], corner[3]),
                        Eigen::Vector3i(corner[1], corner[2], corner[3])};
          for (auto& t : triangles) {
            const Eigen::Vector3d& a = mesh.vertices[static_cast<size_t>(t[0])];
            const Eigen::Vector3d& b = mesh.vertices[static_cast<size_t>(t[1])];
            const Eigen::Vector3d& c = mesh.vertices[static_cast<size_t>(t[2])];
            if ((b - a).cross(c - a).dot(a + b + c) < 0.0) std::swap(t[1], t[2]);  // outward
            mesh.faces.push_back(t);
          }
        }
      }
    }
  }
  return mesh;
}

struct Plane {
  Eigen::Vector3d normal;  // unit
  double offset;           // n·x <= offset inside
};

// Distance from the origin to the boundary of the convex polyhedron along d.
double RayToPolyhedron(const std::vector<Plane>& planes, const Eigen::Vector3d& d) {
  double t = 1e300;
  for (const auto& plane : planes) {
    const double along = plane.normal.dot(d);
    if (along > 1e-12) t = std::min(t, plane.offset / along);
  }
  return t;
}

// A smooth random function on the sphere, roughly in [-1, 1]: a sum of
// cosine waves along random directions.
struct SmoothNoise {
  std::vector<Eigen::Vector3d> directions;
  std::vector<double> frequencies, phases, weights;
  SmoothNoise(PortableRandom& random, int waves, double min_frequency, double max_frequency) {
    double total = 0.0;
    for (int i = 0; i < waves; ++i) {
      directions.push_back(random.UnitVector());
      frequencies.push_back(random.Uniform(min_frequency, max_frequency));
      phases.push_back(random.Uniform(0.0, 2.0 * kPi));
      weights.push_back(random.Uniform(0.5, 1.0));
      total += weights.back();
    }
    for (auto& w : weights) w /= total;
  }
  double operator()(const Eigen::Vector3d& d) const {
    double value = 0.0;
    for (size_t i = 0; i < directions.size(); ++i) {
      value += weights[i] * std::cos(frequencies[i] * directions[i].dot(d) + phases[i]);
    }
    return value;
  }
};

// Half sizes of a stone block: long x, middle y, short z.
Eigen::Vector3d BlockHalfSizes(PortableRandom& random, double flat_low, double flat_high) {
  const double x = 1.0;
  const double y = random.Uniform(0.5, 0.85);
  const double z = y * random.Uniform(flat_low, flat_high);
  return {x, y, z};
}

std::vector<Plane> BoxPlanes(const Eigen::Vector3d& half) {
  std::vector<Plane> planes;
  for (int axis = 0; axis < 3; ++axis) {
    for (int side = -1; side <= 1; side += 2) {
      Eigen::Vector3d n = Eigen::Vector3d::Zero();
      n[axis] = side;
      planes.push_back({n, half[axis]});
    }
  }
  return planes;
}

// The box's support (largest n·x over the box) in direction n.
double BoxSupport(const Eigen::Vector3d& half, const Eigen::Vector3d& n) {
  return half.x() * std::abs(n.x()) + half.y() * std::abs(n.y()) + half.z() * std::abs(n.z());
}

std::vector<double> LimestoneRadii(const TriangleMesh& sphere, PortableRandom& random) {
  const Eigen::Vector3d half = BlockHalfSizes(random, 0.45, 0.8);
  std::vector<Plane> planes = BoxPlanes(half);
  // Fractures: planes that cut off corners and edges, steeper than 35° so the
  // top and bottom stay flat and wide.
  const int cuts = random.UniformInt(3, 6);
  for (int i = 0; i < cuts; ++i) {
    Eigen::Vector3d n = random.UnitVector();
    n.z() *= 0.6;
    n.normalize();
    planes.push_back({n, BoxSupport(half, n) * random.Uniform(0.72, 0.9)});
  }
  const SmoothNoise roughness(random, 6, 2.0, 5.0);
  const double amplitude = random.Uniform(0.004, 0.008);
  std::vector<double> radii;
  for (const auto& d : sphere.vertices) {
    radii.push_back(RayToPolyhedron(planes, d) * (1.0 + amplitude * roughness(d)));
  }
  return radii;
}

std::vector<double> RiverRadii(const TriangleMesh& sphere, PortableRandom& random) {
  const Eigen::Vector3d half = BlockHalfSizes(random, 0.45, 0.75);
  // A superellipsoid between an ellipsoid (2) and a rounded box (3).
  const double exponent = random.Uniform(2.0, 2.8);
  const SmoothNoise swell(random, 4, 1.0, 2.5);
  const double amplitude = random.Uniform(0.02, 0.04);
  std::vector<double> radii;
  for (const auto& d : sphere.vertices) {
    const double sum = std::pow(std::abs(d.x() / half.x()), exponent) +
                       std::pow(std::abs(d.y() / half.y()), exponent) +
                       std::pow(std::abs(d.z() / half.z()), exponent);
    radii.push_back(std::pow(sum, -1.0 / exponent) * (1.0 + amplitude * swell(d)));
  }
  return radii;
}

std::vector<double> RubbleRadii(const TriangleMesh& sphere, PortableRandom& random) {
  const Eigen::Vector3d half = BlockHalfSizes(random, 0.55, 0.9);
  std::vector<Plane> planes;
  const int facets = random.UniformInt(9, 14);
  for (int i = 0; i < facets; ++i) {
    const Eigen::Vector3d n = random.UnitVector();
    planes.push_back({n, BoxSupport(half, n) * random.Uniform(0.6, 0.85)});
  }
  for (const auto& plane : BoxPlanes(half)) planes.push_back(plane);  // bound every ray
  const SmoothNoise roughness(random, 8, 3.0, 8.0);
  const double amplitude = random.Uniform(0.03, 0.05);
  // Two or three dents where pieces broke away make it concave.
  const int dents = random.UniformInt(2, 3);
  std::vector<Eigen::Vector3d> dent_directions;
  std::vector<double> dent_depths;
  for (int i = 0; i < dents; ++i) {
    dent_directions.push_back(random.UnitVector());
    dent_depths.push_back(random.Uniform(0.1, 0.2));
  }
  std::vector<double> radii;
  for (const auto& d : sphere.vertices) {
    double scale = 1.0 + amplitude * roughness(d);
    for (int i = 0; i < dents; ++i) {
      const double cosine = d.dot(dent_directions[static_cast<size_t>(i)]);
      scale -= dent_depths[static_cast<size_t>(i)] * std::exp(-(1.0 - cosine) / 0.12);
    }
    radii.push_back(RayToPolyhedron(planes, d) * scale);
  }
  return radii;
}

double RoundToMicrometre(double metres) {
  return std::round(metres * 1e6) / 1e6;
}

Eigen::Vector3f StyleColor(StoneStyle style, PortableRandom& random) {
  // Linear RGB of pale limestone, grey river stone, brownish rubble.
  Eigen::Vector3f base(0.62f, 0.56f, 0.45f);  // limestone
  if (style == StoneStyle::kRiver) base = Eigen::Vector3f(0.30f, 0.31f, 0.32f);
  if (style == StoneStyle::kRubble) base = Eigen::Vector3f(0.40f, 0.34f, 0.28f);
  const float shade = static_cast<float>(random.Uniform(0.85, 1.1));
  return (base * shade).cwiseMin(1.0f);
}

}  // namespace

// ---- PortableRandom ------------------------------------------------------

PortableRandom::PortableRandom(uint64_t seed) : engine_(seed) {}

double PortableRandom::Uniform() {
  // The top 53 bits of one draw: exactly representable, uniform in [0, 1).
  return static_cast<double>(engine_() >> 11) * (1.0 / 9007199254740992.0);
}

double PortableRandom::Uniform(double low, double high) {
  return low + (high - low) * Uniform();
}

int PortableRandom::UniformInt(int low, int high) {
  const uint64_t span = static_cast<uint64_t>(static_cast<int64_t>(high) - low) + 1;
  // Rejection keeps it unbiased for any span.
  const uint64_t limit = UINT64_MAX - UINT64_MAX % span;
  uint64_t draw;
  do {
    draw = engine_();
  } while (draw >= limit);
  return low + static_cast<int>(draw % span);
}

Eigen::Vector3d PortableRandom::UnitVector() {
  // Marsaglia's rejection from the cube: no trigonometry, same everywhere.
  while (true) {
    const Eigen::Vector3d v(Uniform(-1, 1), Uniform(-1, 1), Uniform(-1, 1));
    const double length = v.norm();
    if (length > 1e-3 && length <= 1.0) return v / length;
  }
}

// ---- styles ------------------------------------------------------------

const char* ToString(StoneStyle style) {
  switch (style) {
    case StoneStyle::kLimestone:
      return "limestone";
    case StoneStyle::kRubble:
      return "rubble";
    case StoneStyle::kRiver:
      return "river";
  }
  return "limestone";
}

StoneStyle ParseStoneStyle(const std::string& name) {
  if (name == "limestone") return StoneStyle::kLimestone;
  if (name == "rubble") return StoneStyle::kRubble;
  if (name == "river") return StoneStyle::kRiver;
  throw InputError("style '" + name + "' is not one of limestone, rubble, river");
}

TriangleMesh GenerateStoneMesh(StoneStyle style, uint64_t seed) {
  PortableRandom random(seed);
  constexpr int kGridPerSide = 9;  // 972 faces: enough for crisp fracture faces
  TriangleMesh mesh = UnitCubeSphere(kGridPerSide);
  std::vector<double> radii;
  switch (style) {
    case StoneStyle::kLimestone:
      radii = LimestoneRadii(mesh, random);
      break;
    case StoneStyle::kRiver:
      radii = RiverRadii(mesh, random);
      break;
    case StoneStyle::kRubble:
      radii = RubbleRadii(mesh, random);
      break;
  }
  for (size_t i = 0; i < mesh.vertices.size(); ++i) mesh.vertices[i] *= radii[i];
  // Scale so the largest extent is 10–22 cm (inside the promised 8–25 cm even
  // after rounding), then centre the bounding box.
  const double target = random.Uniform(0.10, 0.22);
  const Eigen::AlignedBox3d bounds = mesh.Bounds();
  const double scale = target / bounds.sizes().maxCoeff();
  const Eigen::Vector3d centre = bounds.center();
  for (auto& v : mesh.vertices) {
    v = (v - centre) * scale;
    for (int k = 0; k < 3; ++k) v[k] = RoundToMicrometre(v[k]);
  }
  return mesh;
}

StoneLibrary GenerateLibrary(const GenerateOptions& options) {
  if (options.count < 1 || options.count > 10000) {
    throw InputError("stone count " + std::to_string(options.count) + " is not in 1..10000");
  }
  ImportOptions import = options.import;
  import.unit = "m";
  ValidateImportOptions(import);
  std::vector<Stone> stones;
  for (int i = 0; i < options.count; ++i) {
    StoneStyle style = StoneStyle::kLimestone;
    if (options.style) {
      style = *options.style;
    } else if (i % 6 == 4) {
      style = StoneStyle::kRiver;
    } else if (i % 6 == 5) {
      style = StoneStyle::kRubble;
    }
    const uint64_t stone_seed = SplitMix64(options.seed ^ SplitMix64(static_cast<uint64_t>(i)));
    char id[64];
    std::snprintf(id, sizeof id, "%s_%03d", ToString(style), i);
    PortableRandom color_random(SplitMix64(stone_seed));
    Stone stone =
        BuildStone(id, std::string(id) + ".obj", GenerateStoneMesh(style, stone_seed), import);
    stone.mesh_file = std::string(id) + ".obj";
    stone.color = StyleColor(style, color_random);
    stones.push_back(std::move(stone));
  }
  return StoneLibrary::FromStones(std::move(stones));
}

}  // namespace cairn::stones
