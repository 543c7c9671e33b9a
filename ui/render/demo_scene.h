#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <memory>

#include "engine/geometry/triangle_mesh.h"
#include "ui/render/scene.h"

namespace cairn::render {

/// A closed rubble-like stone mesh for pictures, tests and benchmarks: an
/// ellipsoid of `radii` (m), roughened by value noise and cut by a few flat
/// fracture facets. Centred near the origin. The same seed gives the same
/// mesh on every machine (integer hashing, no std distributions).
/// @throws std::invalid_argument for radii <= 0 or rings < 4.
geometry::TriangleMesh MakeRubbleMesh(std::uint32_t seed, const Eigen::Vector3d& radii,
                                      int rings = 32);

/// One of a few natural stone colours (linear RGB), by index.
Eigen::Vector3f StoneColor(int index);

/// `count` rubble stones stacked in towers of up to `per_tower` on a grid,
/// each resting on the one below (bounding boxes touching), with a CoM
/// marker per stone. Deterministic in `seed`.
/// @throws std::invalid_argument unless count >= 0 and per_tower >= 1.
Scene MakeDemoStack(int count, std::uint32_t seed, int per_tower = 5);

}  // namespace cairn::render
