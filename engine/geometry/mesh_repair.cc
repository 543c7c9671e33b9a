// All CGAL Polygon Mesh Processing use for repair lives in this file: CGAL
// headers take long to compile, so no header of Cairn includes them.
#include "engine/geometry/mesh_repair.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/border.h>
#include <CGAL/Polygon_mesh_processing/connected_components.h>
#include <CGAL/Polygon_mesh_processing/orient_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/orientation.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <CGAL/Polygon_mesh_processing/repair.h>
#include <CGAL/Polygon_mesh_processing/repair_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Polygon_mesh_processing/stitch_borders.h>
#include <CGAL/Polygon_mesh_processing/triangulate_hole.h>
#include <CGAL/Surface_mesh.h>

#include <exception>
#include <iterator>
#include <string>
#include <vector>

#include "engine/geometry/mesh_validation.h"

namespace cairn::geometry {

namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using SurfaceMesh = CGAL::Surface_mesh<Point>;
namespace PMP = CGAL::Polygon_mesh_processing;

SurfaceMesh ToSurfaceMesh(const TriangleMesh& mesh) {
  SurfaceMesh out;
  std::vector<SurfaceMesh::Vertex_index> handles;
  handles.reserve(mesh.vertices.size());
  for (const auto& v : mesh.vertices) handles.push_back(out.add_vertex(Point(v.x(), v.y(), v.z())));
  for (const auto& f : mesh.faces) out.add_face(handles[f[0]], handles[f[1]], handles[f[2]]);
  return out;
}

TriangleMesh ToTriangleMesh(SurfaceMesh& mesh) {
  mesh.collect_garbage();
  TriangleMesh out;
  out.vertices.reserve(mesh.number_of_vertices());
  for (auto v : mesh.vertices()) {
    const Point& p = mesh.point(v);
    out.vertices.emplace_back(p.x(), p.y(), p.z());
  }
  out.faces.reserve(mesh.number_of_faces());
  for (auto f : mesh.faces()) {
    Eigen::Vector3i face;
    int k = 0;
    for (auto v : CGAL::vertices_around_face(mesh.halfedge(f), mesh)) {
      if (k < 3) face[k] = static_cast<int>(v.idx());
      ++k;
    }
    if (k == 3) out.faces.push_back(face);
  }
  return out;
}

int CountBorderEdges(const SurfaceMesh& mesh) {
  int count = 0;
  for (auto h : mesh.halfedges()) {
    if (mesh.is_border(h)) ++count;
  }
  return count;
}

}  // namespace

TriangleMesh RepairMesh(const TriangleMesh& input, MeshRepairReport* report) {
  *report = MeshRepairReport{};
  const MeshDefects before = ValidateMesh(input);
  if (before.non_finite_vertices > 0 || before.invalid_indices > 0) {
    report->failure = before.Describe().front();
    return {};
  }
  try {
    // 1. As a polygon soup: merge duplicate points, drop degenerate and
    //    duplicate faces, then orient consistently. Orientation splits
    //    vertices where the surface is non-manifold.
    std::vector<Point> points;
    points.reserve(input.vertices.size());
    for (const auto& v : input.vertices) points.emplace_back(v.x(), v.y(), v.z());
    std::vector<std::vector<std::size_t>> polygons;
    polygons.reserve(input.faces.size());
    for (const auto& f : input.faces) {
      polygons.push_back({static_cast<std::size_t>(f[0]), static_cast<std::size_t>(f[1]),
                          static_cast<std::size_t>(f[2])});
    }
    const std::size_t faces_before = polygons.size();
    PMP::repair_polygon_soup(points, polygons);
    if (polygons.size() < faces_before) {
      report->actions.push_back("removed " + std::to_string(faces_before - polygons.size()) +
                                " degenerate or duplicate faces");
    }
    if (!PMP::orient_polygon_soup(points, polygons)) {
      report->actions.push_back("split non-manifold vertices");
    }
    if (before.inconsistent_edges > 0) {
      report->actions.push_back("made the orientation of " +
                                std::to_string(before.inconsistent_edges) + " edges consistent");
    }
    SurfaceMesh mesh;
    PMP::polygon_soup_to_polygon_mesh(points, polygons, mesh);

    // 2. Degenerate (zero-area) faces left after the soup repair.
    if (before.degenerate_faces > 0) PMP::remove_degenerate_faces(mesh);

    // 3. Borders that coincide (a seam split in the scan) are sewn together.
    const int borders_before_stitch = CountBorderEdges(mesh);
    PMP::stitch_borders(mesh);
    const int borders = CountBorderEdges(mesh);
    if (borders < borders_before_stitch) {
      report->actions.push_back("stitched " + std::to_string(borders_before_stitch - borders) +
                                " seam edges");
    }

    // 4. Pieces: a stone is one solid; tiny loose fragments of a scan are dropped.
    const std::size_t pieces_removed = PMP::keep_largest_connected_components(mesh, 1);
    if (pieces_removed > 0) {
      report->actions.push_back("removed " + std::to_string(pieces_removed) +
                                " small disconnected pieces");
    }

    // 5. Holes: triangulate, refine and fair each border cycle so the patch
    //    follows the surrounding surface; plain triangulation when fairing
    //    fails (the patch is then flat-ish but still closes the hole).
    const int boundary_edges = CountBorderEdges(mesh);
    if (boundary_edges > 0) {
      std::vector<SurfaceMesh::Halfedge_index> cycles;
      PMP::extract_boundary_cycles(mesh, std::back_inserter(cycles));
      int filled = 0;
      int unfaired = 0;
      for (auto h : cycles) {
        if (!mesh.is_border(h)) continue;  // closed by an earlier patch
        std::vector<SurfaceMesh::Face_index> patch_faces;
        std::vector<SurfaceMesh::Vertex_index> patch_vertices;
        const auto result = PMP::triangulate_refine_and_fair_hole(
            mesh, h, std::back_inserter(patch_faces), std::back_inserter(patch_vertices));
        if (!patch_faces.empty()) {
          ++filled;
          if (!std::get<0>(result)) ++unfaired;
        }
      }
      mesh.collect_garbage();
      report->holes_filled = filled;
      std::string action = "filled " + std::to_string(filled) +
                           (filled == 1 ? " hole (" : " holes (") + std::to_string(boundary_edges) +
                           " boundary edges)";
      if (unfaired > 0) action += ", " + std::to_string(unfaired) + " without fairing";
      report->actions.push_back(action);
    }
    PMP::remove_isolated_vertices(mesh);

    if (!CGAL::is_closed(mesh)) {
      report->failure = std::to_string(CountBorderEdges(mesh)) +
                        " boundary edges (holes) remain after hole filling";
      return {};
    }
    // 6. Outward normals: a closed surface is reoriented to bound its volume.
    if (!PMP::is_outward_oriented(mesh)) {
      PMP::reverse_face_orientations(mesh);
      report->actions.push_back("reversed the faces to point outward");
    }
    TriangleMesh out = ToTriangleMesh(mesh);
    const MeshDefects after = ValidateMesh(out);
    if (!after.IsClosedManifold() || !(after.signed_volume > 0.0)) {
      const auto problems = after.Describe();
      report->failure = problems.empty() ? "the repaired surface is not a solid"
                                         : "after repair: " + problems.front();
      return {};
    }
    report->success = true;
    return out;
  } catch (const std::exception& error) {
    report->failure = std::string("repair failed: ") + error.what();
    return {};
  }
}

bool HasSelfIntersections(const TriangleMesh& mesh) {
  SurfaceMesh surface = ToSurfaceMesh(mesh);
  return PMP::does_self_intersect(surface);
}

}  // namespace cairn::geometry
