#include "engine/geometry/mesh_validation.h"

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <numeric>
#include <unordered_map>

namespace cairn::geometry {

namespace {

// Union-find over faces, for connected components.
int FindRoot(std::vector<int>& parent, int i) {
  while (parent[static_cast<size_t>(i)] != i) {
    parent[static_cast<size_t>(i)] = parent[static_cast<size_t>(parent[static_cast<size_t>(i)])];
    i = parent[static_cast<size_t>(i)];
  }
  return i;
}

std::string Plural(int count, const char* singular, const char* plural) {
  return std::to_string(count) + " " + (count == 1 ? singular : plural);
}

}  // namespace

bool MeshDefects::IsClosedManifold() const {
  return non_finite_vertices == 0 && invalid_indices == 0 && boundary_edges == 0 &&
         non_manifold_edges == 0 && inconsistent_edges == 0;
}

bool MeshDefects::IsValidSolid() const {
  return IsClosedManifold() && degenerate_faces == 0 && connected_components == 1 &&
         signed_volume > 0.0;
}

std::vector<std::string> MeshDefects::Describe() const {
  std::vector<std::string> out;
  if (non_finite_vertices > 0)
    out.push_back(Plural(non_finite_vertices, "vertex", "vertices") +
                  " with non-finite coordinates");
  if (invalid_indices > 0)
    out.push_back(Plural(invalid_indices, "face indexes", "faces index") + " a missing vertex");
  if (degenerate_faces > 0)
    out.push_back(Plural(degenerate_faces, "degenerate face", "degenerate faces"));
  if (boundary_edges > 0)
    out.push_back(Plural(boundary_edges, "boundary edge", "boundary edges") + " (holes)");
  if (non_manifold_edges > 0)
    out.push_back(Plural(non_manifold_edges, "non-manifold edge", "non-manifold edges"));
  if (inconsistent_edges > 0)
    out.push_back(Plural(inconsistent_edges, "edge", "edges") + " with inconsistent orientation");
  if (connected_components > 1)
    out.push_back(std::to_string(connected_components) + " disconnected pieces");
  if (out.empty() && !(signed_volume > 0.0)) {
    char buffer[80];
    std::snprintf(buffer, sizeof buffer, "non-positive volume (%.3g m^3)", signed_volume);
    out.push_back(buffer);
  }
  return out;
}

MeshDefects ValidateMesh(const TriangleMesh& mesh) {
  MeshDefects defects;
  for (const auto& v : mesh.vertices) {
    if (!v.allFinite()) ++defects.non_finite_vertices;
  }
  const int vertex_count = static_cast<int>(mesh.vertices.size());
  const Eigen::AlignedBox3d bounds = mesh.Bounds();
  const double diagonal = bounds.isEmpty() ? 0.0 : bounds.diagonal().norm();
  // A face is degenerate when its area is negligible at the mesh's scale.
  const double min_double_area = 1e-12 * diagonal * diagonal;

  // Directed edge uses, keyed by the undirected edge.
  struct EdgeUse {
    int count = 0;
    int forward = 0;  // uses as (low -> high)
  };
  std::unordered_map<uint64_t, EdgeUse> edges;
  edges.reserve(mesh.faces.size() * 2);
  std::vector<int> valid_faces;
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    const auto& face = mesh.faces[f];
    bool in_range = true;
    for (int k = 0; k < 3; ++k) in_range = in_range && face[k] >= 0 && face[k] < vertex_count;
    if (!in_range) {
      ++defects.invalid_indices;
      continue;
    }
    if (face[0] == face[1] || face[1] == face[2] || face[0] == face[2]) {
      ++defects.degenerate_faces;
      continue;
    }
    const double double_area = (mesh.vertices[face[1]] - mesh.vertices[face[0]])
                                   .cross(mesh.vertices[face[2]] - mesh.vertices[face[0]])
                                   .norm();
    if (!(double_area > min_double_area)) ++defects.degenerate_faces;
    valid_faces.push_back(static_cast<int>(f));
    for (int k = 0; k < 3; ++k) {
      const int a = face[k], b = face[(k + 1) % 3];
      const uint64_t low = static_cast<uint64_t>(std::min(a, b));
      const uint64_t high = static_cast<uint64_t>(std::max(a, b));
      EdgeUse& use = edges[(low << 32) | high];
      ++use.count;
      if (a < b) ++use.forward;
    }
  }
  for (const auto& [key, use] : edges) {
    if (use.count == 1) {
      ++defects.boundary_edges;
    } else if (use.count > 2) {
      ++defects.non_manifold_edges;
    } else if (use.forward != 1) {
      ++defects.inconsistent_edges;
    }
  }

  // Components: faces joined through shared vertices of valid faces.
  std::vector<int> parent(mesh.vertices.size());
  std::iota(parent.begin(), parent.end(), 0);
  std::vector<bool> used(mesh.vertices.size(), false);
  for (int f : valid_faces) {
    const auto& face = mesh.faces[static_cast<size_t>(f)];
    for (int k = 0; k < 3; ++k) used[static_cast<size_t>(face[k])] = true;
    const int root = FindRoot(parent, face[0]);
    for (int k = 1; k < 3; ++k) parent[static_cast<size_t>(FindRoot(parent, face[k]))] = root;
  }
  for (int v = 0; v < vertex_count; ++v) {
    if (used[static_cast<size_t>(v)] && FindRoot(parent, v) == v) ++defects.connected_components;
  }
  if (defects.non_finite_vertices == 0 && defects.invalid_indices == 0) {
    defects.signed_volume = mesh.SignedVolume();
  }
  return defects;
}

}  // namespace cairn::geometry
