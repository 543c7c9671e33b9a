// CGAL Surface_mesh_simplification lives in this file only (slow headers).
#include "engine/geometry/mesh_simplify.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/Bounded_normal_change_placement.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/Count_stop_predicate.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/LindstromTurk_cost.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/LindstromTurk_placement.h>
#include <CGAL/Surface_mesh_simplification/edge_collapse.h>

#include <stdexcept>
#include <string>
#include <vector>

#include "engine/geometry/mesh_validation.h"

namespace cairn::geometry {

namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using SurfaceMesh = CGAL::Surface_mesh<Point>;
namespace SMS = CGAL::Surface_mesh_simplification;

}  // namespace

TriangleMesh SimplifyMesh(const TriangleMesh& mesh, int max_faces) {
  if (max_faces < 4) {
    throw std::invalid_argument("simplification: the face budget " + std::to_string(max_faces) +
                                " is below a tetrahedron's 4");
  }
  if (static_cast<int>(mesh.faces.size()) <= max_faces) return mesh;
  if (!ValidateMesh(mesh).IsClosedManifold()) {
    throw std::invalid_argument("simplification: the mesh is not a closed manifold");
  }
  SurfaceMesh surface;
  std::vector<SurfaceMesh::Vertex_index> handles;
  handles.reserve(mesh.vertices.size());
  for (const auto& v : mesh.vertices) {
    handles.push_back(surface.add_vertex(Point(v.x(), v.y(), v.z())));
  }
  for (const auto& f : mesh.faces) {
    if (surface.add_face(handles[f[0]], handles[f[1]], handles[f[2]]) == SurfaceMesh::null_face()) {
      throw std::invalid_argument("simplification: the mesh is not a closed manifold");
    }
  }
  // A closed triangle mesh has 3F/2 edges; the predicate stops once fewer
  // than the threshold remain, so E <= 3·max_faces/2 and F <= max_faces.
  const std::size_t edge_threshold = static_cast<std::size_t>(max_faces) * 3 / 2 + 1;
  SMS::Count_stop_predicate<SurfaceMesh> stop(edge_threshold);
  // Lindström–Turk keeps volume and boundary; the bounded-normal-change
  // wrapper refuses collapses that would flip a face (folds the surface).
  SMS::LindstromTurk_cost<SurfaceMesh> cost;
  SMS::Bounded_normal_change_placement<SMS::LindstromTurk_placement<SurfaceMesh>> placement;
  SMS::edge_collapse(surface, stop, CGAL::parameters::get_cost(cost).get_placement(placement));
  surface.collect_garbage();

  TriangleMesh out;
  out.vertices.reserve(surface.number_of_vertices());
  for (auto v : surface.vertices()) {
    const Point& p = surface.point(v);
    out.vertices.emplace_back(p.x(), p.y(), p.z());
  }
  for (auto f : surface.faces()) {
    Eigen::Vector3i face;
    int k = 0;
    for (auto v : CGAL::vertices_around_face(surface.halfedge(f), surface)) {
      if (k < 3) face[k] = static_cast<int>(v.idx());
      ++k;
    }
    out.faces.push_back(face);
  }
  if (static_cast<int>(out.faces.size()) > max_faces) {
    throw std::runtime_error("simplification stopped at " + std::to_string(out.faces.size()) +
                             " faces, above the budget of " + std::to_string(max_faces));
  }
  return out;
}

}  // namespace cairn::geometry
