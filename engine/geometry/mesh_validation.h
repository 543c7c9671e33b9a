#pragma once

#include <string>
#include <vector>

#include "engine/geometry/triangle_mesh.h"

namespace cairn::geometry {

/// What is wrong with a triangle mesh as the boundary of a solid. Counts are
/// zero for a valid, closed, consistently oriented mesh with positive volume.
struct MeshDefects {
  int non_finite_vertices = 0;   ///< vertices with a NaN or infinite coordinate
  int invalid_indices = 0;       ///< faces that index a vertex that does not exist
  int degenerate_faces = 0;      ///< faces with a repeated vertex or (near) zero area
  int boundary_edges = 0;        ///< edges used by one face only: holes
  int non_manifold_edges = 0;    ///< edges shared by more than two faces
  int inconsistent_edges = 0;    ///< edges whose two faces wind the same way
  int connected_components = 0;  ///< pieces joined by shared edges
  double signed_volume = 0.0;    ///< m³; meaningful only when the mesh is closed

  /// No boundary, non-manifold or inconsistent edges, no invalid data.
  bool IsClosedManifold() const;
  /// Closed manifold, one piece, no degenerate faces and positive volume: fit
  /// for mass properties as it is.
  bool IsValidSolid() const;
  /// One phrase per defect, in a fixed order ("142 boundary edges (holes)",
  /// "non-positive volume (-1.2e-05 m^3)"); empty when IsValidSolid().
  std::vector<std::string> Describe() const;
};

/// Checks `mesh` for every defect in MeshDefects. Never throws; runs in
/// O(faces log faces).
MeshDefects ValidateMesh(const TriangleMesh& mesh);

}  // namespace cairn::geometry
