#include "engine/geometry/convex_hull.h"

#include <HACD/hacdHACD.h>
#include <LinearMath/btConvexHullComputer.h>

#include <algorithm>
#include <vector>

namespace cairn::geometry {

TriangleMesh ComputeConvexHull(const std::vector<Eigen::Vector3d>& points) {
  TriangleMesh hull;
  if (points.size() < 4) return hull;
  std::vector<double> coords;
  coords.reserve(points.size() * 3);
  for (const auto& p : points) coords.insert(coords.end(), {p.x(), p.y(), p.z()});
  btConvexHullComputer computer;
  // No shrink: the hull is exact (Bullet computes it with integer arithmetic).
  computer.compute(coords.data(), static_cast<int>(3 * sizeof(double)),
                   static_cast<int>(points.size()), 0.0, 0.0);
  if (computer.faces.size() < 4) return hull;
  hull.vertices.reserve(static_cast<size_t>(computer.vertices.size()));
  for (int i = 0; i < computer.vertices.size(); ++i) {
    const btVector3& v = computer.vertices[i];
    hull.vertices.emplace_back(v.x(), v.y(), v.z());
  }
  for (int f = 0; f < computer.faces.size(); ++f) {
    const btConvexHullComputer::Edge* first = &computer.edges[computer.faces[f]];
    std::vector<int> corners;
    const btConvexHullComputer::Edge* edge = first;
    do {
      corners.push_back(edge->getSourceVertex());
      edge = edge->getNextEdgeOfFace();
    } while (edge != first && corners.size() <= static_cast<size_t>(computer.vertices.size()));
    for (size_t k = 1; k + 1 < corners.size(); ++k) {
      hull.faces.emplace_back(corners[0], corners[k], corners[k + 1]);
    }
  }
  if (hull.SignedVolume() < 0.0) {
    for (auto& face : hull.faces) std::swap(face[1], face[2]);
  }
  if (!(hull.SignedVolume() > 0.0)) return TriangleMesh{};  // flat: no volume
  return hull;
}

std::vector<std::vector<Eigen::Vector3d>> DecomposeConvex(
    const TriangleMesh& mesh, const ConvexDecompositionOptions& options) {
  std::vector<HACD::Vec3<HACD::Real>> points;
  points.reserve(mesh.vertices.size());
  for (const auto& v : mesh.vertices) points.emplace_back(v.x(), v.y(), v.z());
  std::vector<HACD::Vec3<long>> triangles;
  triangles.reserve(mesh.faces.size());
  for (const auto& f : mesh.faces) triangles.emplace_back(f[0], f[1], f[2]);

  HACD::HACD hacd;
  hacd.SetPoints(points.data());
  hacd.SetNPoints(points.size());
  hacd.SetTriangles(triangles.data());
  hacd.SetNTriangles(triangles.size());
  hacd.SetCompacityWeight(0.1);
  hacd.SetVolumeWeight(0.0);
  hacd.SetNClusters(static_cast<size_t>(std::max(1, options.min_parts)));
  hacd.SetNVerticesPerCH(static_cast<size_t>(std::max(4, options.max_vertices_per_part)));
  hacd.SetConcavity(options.max_concavity * 1000.0);
  hacd.SetAddExtraDistPoints(true);
  hacd.SetAddNeighboursDistPoints(false);
  hacd.SetAddFacesPoints(true);

  std::vector<std::vector<Eigen::Vector3d>> parts;
  if (hacd.Compute() && hacd.GetNClusters() > 0 && hacd.GetPartition() != nullptr) {
    // HACD rescales its copy of the points; the partition of the triangles is
    // what we take, and each part is the hull of its triangles' original
    // vertices, so the parts stay exactly in the mesh frame.
    const long* partition = hacd.GetPartition();
    std::vector<std::vector<Eigen::Vector3d>> clusters(hacd.GetNClusters());
    std::vector<std::vector<bool>> seen(hacd.GetNClusters(),
                                        std::vector<bool>(mesh.vertices.size(), false));
    for (size_t t = 0; t < mesh.faces.size(); ++t) {
      const long cluster = partition[t];
      if (cluster < 0 || static_cast<size_t>(cluster) >= clusters.size()) continue;
      for (int k = 0; k < 3; ++k) {
        const int v = mesh.faces[t][k];
        if (!seen[static_cast<size_t>(cluster)][static_cast<size_t>(v)]) {
          seen[static_cast<size_t>(cluster)][static_cast<size_t>(v)] = true;
          clusters[static_cast<size_t>(cluster)].push_back(mesh.vertices[static_cast<size_t>(v)]);
        }
      }
    }
    for (const auto& cluster : clusters) {
      TriangleMesh hull = ComputeConvexHull(cluster);
      if (!hull.empty()) parts.push_back(std::move(hull.vertices));
    }
  }
  if (parts.empty()) {
    TriangleMesh hull = ComputeConvexHull(mesh.vertices);
    if (!hull.empty()) parts.push_back(std::move(hull.vertices));
  }
  return parts;
}

}  // namespace cairn::geometry
