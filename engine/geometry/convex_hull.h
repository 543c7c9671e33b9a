#pragma once

#include <Eigen/Core>
#include <vector>

#include "engine/geometry/triangle_mesh.h"

namespace cairn::geometry {

/// The convex hull of `points` as a closed triangle mesh with outward faces
/// (Bullet's exact btConvexHullComputer). Only the hull's corner points are
/// vertices. Returns an empty mesh when the points span no volume (fewer
/// than four, or all coplanar).
TriangleMesh ComputeConvexHull(const std::vector<Eigen::Vector3d>& points);

/// Options for approximate convex decomposition (HACD).
struct ConvexDecompositionOptions {
  int min_parts = 1;  ///< HACD's minimum cluster count
  /// Largest concavity left inside a part, as a fraction of the stone's size
  /// (HACD normalises the mesh to 1000 units; 0.05 is 50 of those).
  double max_concavity = 0.05;
  int max_vertices_per_part = 64;  ///< Bullet prefers small hulls
};

/// Splits a closed mesh into convex parts with HACD (Bullet extras, double
/// precision); each part is the corner points of its convex hull, in the
/// mesh frame. Falls back to the one convex hull when HACD finds nothing.
/// Precondition: `mesh` is closed and has at least 4 faces.
std::vector<std::vector<Eigen::Vector3d>> DecomposeConvex(
    const TriangleMesh& mesh, const ConvexDecompositionOptions& options = {});

}  // namespace cairn::geometry
