#pragma once

#include <string>
#include <vector>

#include "engine/geometry/triangle_mesh.h"

namespace cairn::geometry {

/// What RepairMesh did, and whether the result bounds a solid.
struct MeshRepairReport {
  bool success = false;  ///< the result is a closed manifold with positive volume
  std::vector<std::string>
      actions;          ///< one phrase per repair made ("filled 3 holes (142 boundary edges)")
  std::string failure;  ///< why it could not be repaired, when !success
  int holes_filled = 0;
};

/// Repairs a scanned surface into the closed, outward-oriented boundary of one
/// solid with CGAL Polygon Mesh Processing: merges duplicate vertices, drops
/// degenerate faces, orients the faces consistently (splitting non-manifold
/// vertices), stitches coincident borders, fills each hole (triangulate,
/// refine and fair; plain triangulation when fairing fails), keeps the largest
/// piece when there are several, and orients the result outward.
/// Vertex colours are not carried over. Precondition: all coordinates finite.
/// Never throws for a bad mesh: `report->success` says whether it worked, and
/// `report->failure` why not. `report` must not be null.
TriangleMesh RepairMesh(const TriangleMesh& mesh, MeshRepairReport* report);

/// True when the mesh has a pair of faces that intersect other than at shared
/// edges or vertices (CGAL). Precondition: a valid triangle mesh.
bool HasSelfIntersections(const TriangleMesh& mesh);

}  // namespace cairn::geometry
