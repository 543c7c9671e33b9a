#pragma once

#include <cstdint>
#include <filesystem>

#include "engine/geometry/triangle_mesh.h"
#include "engine/perception/point_cloud.h"
#include "engine/stones/stone.h"

namespace cairn::perception {

/// `count` points drawn uniformly over the surface of `mesh` (each triangle
/// chosen with probability proportional to its area, then a uniform point in
/// it), with the triangle's outward normal. Seeded and deterministic.
/// @throws std::invalid_argument for an empty mesh, zero area or count < 1.
PointCloud SampleSurface(const geometry::TriangleMesh& mesh, int count, std::uint64_t seed);

/// As SampleSurface with the count chosen for about one point per
/// `spacing`² of surface (spacing in metres, > 0).
PointCloud SampleSurfaceWithSpacing(const geometry::TriangleMesh& mesh, double spacing,
                                    std::uint64_t seed);

/// The model cloud a detector matches a stone by, in the stone's mesh-file
/// frame (metres): the stone's own model point cloud when the library gives
/// one (`model_cloud_file`, relative to `library_dir`, read as PCD/PLY in
/// metres), otherwise its full mesh sampled at `spacing`.
/// @throws cairn::InputError when the stone's model cloud file is unreadable.
PointCloud StoneModelCloud(const stones::Stone& stone, const std::filesystem::path& library_dir,
                           double spacing, std::uint64_t seed = 1);

}  // namespace cairn::perception
