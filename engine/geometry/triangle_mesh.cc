#include "engine/geometry/triangle_mesh.h"

#include <cmath>
#include <stdexcept>

namespace cairn::geometry {

Eigen::AlignedBox3d TriangleMesh::Bounds() const {
  Eigen::AlignedBox3d box;
  for (const auto& v : vertices) box.extend(v);
  return box;
}

double TriangleMesh::SurfaceArea() const {
  double area = 0.0;
  for (const auto& f : faces) {
    area += 0.5 * (vertices[f[1]] - vertices[f[0]]).cross(vertices[f[2]] - vertices[f[0]]).norm();
  }
  return area;
}

double TriangleMesh::SignedVolume() const {
  // Tetrahedra from a point near the mesh keep the sum well conditioned for
  // meshes far from the origin.
  const Eigen::Vector3d origin = vertices.empty() ? Eigen::Vector3d::Zero() : vertices.front();
  double six_volume = 0.0;
  for (const auto& f : faces) {
    six_volume +=
        (vertices[f[0]] - origin).dot((vertices[f[1]] - origin).cross(vertices[f[2]] - origin));
  }
  return six_volume / 6.0;
}

void TriangleMesh::Transform(const Eigen::Isometry3d& transform) {
  for (auto& v : vertices) v = transform * v;
}

Eigen::Vector3d TriangleMesh::FaceNormal(int f) const {
  const auto& face = faces[static_cast<size_t>(f)];
  const Eigen::Vector3d n =
      (vertices[face[1]] - vertices[face[0]]).cross(vertices[face[2]] - vertices[face[0]]);
  const double length = n.norm();
  return length > 0.0 ? Eigen::Vector3d(n / length) : Eigen::Vector3d::Zero();
}

TriangleMesh MakeBox(const Eigen::Vector3d& size) {
  if (!(size.minCoeff() > 0.0)) throw std::invalid_argument("MakeBox: sizes must be positive");
  const Eigen::Vector3d h = size / 2.0;
  TriangleMesh mesh;
  for (int i = 0; i < 8; ++i) {
    mesh.vertices.emplace_back((i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(),
                               (i & 4) ? h.z() : -h.z());
  }
  // Two triangles per face, counter-clockwise seen from outside.
  mesh.faces = {{0, 2, 3}, {0, 3, 1},   // -z
                {4, 5, 7}, {4, 7, 6},   // +z
                {0, 1, 5}, {0, 5, 4},   // -y
                {2, 6, 7}, {2, 7, 3},   // +y
                {0, 4, 6}, {0, 6, 2},   // -x
                {1, 3, 7}, {1, 7, 5}};  // +x
  return mesh;
}

TriangleMesh MakeEllipsoid(const Eigen::Vector3d& radii, int rings, int segments) {
  if (!(radii.minCoeff() > 0.0) || rings < 2 || segments < 3) {
    throw std::invalid_argument("MakeEllipsoid: need radii > 0, rings >= 2, segments >= 3");
  }
  TriangleMesh mesh;
  mesh.vertices.emplace_back(0, 0, radii.z());  // north pole
  for (int r = 1; r < rings; ++r) {
    const double theta = M_PI * r / rings;
    for (int s = 0; s < segments; ++s) {
      const double phi = 2.0 * M_PI * s / segments;
      mesh.vertices.emplace_back(radii.x() * std::sin(theta) * std::cos(phi),
                                 radii.y() * std::sin(theta) * std::sin(phi),
                                 radii.z() * std::cos(theta));
    }
  }
  mesh.vertices.emplace_back(0, 0, -radii.z());  // south pole
  const int south = static_cast<int>(mesh.vertices.size()) - 1;
  auto ring_vertex = [segments](int r, int s) { return 1 + (r - 1) * segments + (s % segments); };
  for (int s = 0; s < segments; ++s)
    mesh.faces.emplace_back(0, ring_vertex(1, s), ring_vertex(1, s + 1));
  for (int r = 1; r < rings - 1; ++r) {
    for (int s = 0; s < segments; ++s) {
      const int a = ring_vertex(r, s), b = ring_vertex(r, s + 1);
      const int c = ring_vertex(r + 1, s), d = ring_vertex(r + 1, s + 1);
      mesh.faces.emplace_back(a, c, d);
      mesh.faces.emplace_back(a, d, b);
    }
  }
  for (int s = 0; s < segments; ++s) {
    mesh.faces.emplace_back(south, ring_vertex(rings - 1, s + 1), ring_vertex(rings - 1, s));
  }
  return mesh;
}

}  // namespace cairn::geometry
