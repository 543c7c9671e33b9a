#pragma once

#include "engine/geometry/triangle_mesh.h"

namespace cairn::geometry {

/// Reduces a closed mesh to at most `max_faces` faces by edge collapse (CGAL
/// Surface_mesh_simplification, Lindstrom–Turk cost and placement, which
/// preserve volume). Edge collapses keep the mesh closed and manifold. A mesh
/// that already has at most `max_faces` faces is returned unchanged.
/// Preconditions: `mesh` is a closed, consistently oriented manifold (validate
/// or repair first).
/// @throws std::invalid_argument when max_faces < 4 or the mesh is not a closed
///   manifold; std::runtime_error when the collapses cannot reach the target.
TriangleMesh SimplifyMesh(const TriangleMesh& mesh, int max_faces);

}  // namespace cairn::geometry
