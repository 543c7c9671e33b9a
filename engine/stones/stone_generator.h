#pragma once

#include <cstdint>
#include <optional>
#include <random>
#include <string>

#include "engine/geometry/triangle_mesh.h"
#include "engine/stones/stone_library.h"

namespace cairn::stones {

/// Kinds of procedural stone.
enum class StoneStyle {
  kLimestone,  ///< broken limestone: a flat-faced, box-like convex block with fractured cuts
  kRubble,     ///< irregular quarry rubble: many random facets, dents and roughness
  kRiver,      ///< river stone: a smooth, rounded, flattened ellipsoid
};

/// "limestone", "rubble", "river".
const char* ToString(StoneStyle style);
/// @throws cairn::InputError for a name that is not a style.
StoneStyle ParseStoneStyle(const std::string& name);

/// Random numbers that are the same on every standard library: the raw
/// output of std::mt19937_64 (fixed by the C++ standard) mapped to doubles by
/// Cairn itself, never through std::uniform_*_distribution.
class PortableRandom {
 public:
  explicit PortableRandom(uint64_t seed);
  /// Uniform in [0, 1), 53 random bits.
  double Uniform();
  /// Uniform in [low, high).
  double Uniform(double low, double high);
  /// Uniform integer in [low, high], high >= low.
  int UniformInt(int low, int high);
  /// Uniform direction on the unit sphere.
  Eigen::Vector3d UnitVector();

 private:
  std::mt19937_64 engine_;
};

/// One procedural stone mesh in metres: closed, outward-oriented, a star
/// around the origin (so never self-intersecting), its bounding box centred
/// on the origin, its largest extent between 8 and 25 cm and its smallest
/// extent along z (it lies on its flattest side). Deterministic in `seed`.
geometry::TriangleMesh GenerateStoneMesh(StoneStyle style, uint64_t seed);

/// What `cairn stones generate` makes.
struct GenerateOptions {
  int count = 12;
  uint64_t seed = 1;
  /// One style for all, or nullopt for the default mix: two of every six are
  /// river stone and rubble, the rest flat-faced limestone that stacks well.
  std::optional<StoneStyle> style;
  ImportOptions import;  ///< density, friction, simulation faces; the unit is always m
};

/// Generates `count` stones (ids "<style>_<index>", e.g. "limestone_000")
/// through the same pipeline as imported scans, with vertices rounded to the
/// 1 µm the saved OBJ files hold, so a saved and reloaded library has exactly
/// the same properties. Save() the result to write it.
/// @throws cairn::InputError when count is not in 1..10000 or options are invalid.
StoneLibrary GenerateLibrary(const GenerateOptions& options);

}  // namespace cairn::stones
