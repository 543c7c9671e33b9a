#pragma once

#include <Eigen/Geometry>
#include <vector>

namespace cairn::geometry {

/// An indexed triangle mesh in metres. Faces wind counter-clockwise seen from
/// outside (outward normals by the right-hand rule) once validated.
struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> faces;
  /// Optional per-vertex colour, linear RGB in 0..1; empty or one per vertex.
  std::vector<Eigen::Vector3f> colors;

  bool empty() const { return faces.empty(); }
  /// Axis-aligned bounds of the vertices (empty box when there are none).
  Eigen::AlignedBox3d Bounds() const;
  /// Sum of face areas, m².
  double SurfaceArea() const;
  /// Signed volume by the divergence theorem, m³; positive for a closed mesh
  /// with outward normals.
  double SignedVolume() const;
  /// Applies `transform` to every vertex.
  void Transform(const Eigen::Isometry3d& transform);
  /// Unit normal of face `f` (zero for a degenerate face).
  Eigen::Vector3d FaceNormal(int f) const;
};

/// A closed axis-aligned box centred at the origin, 12 faces.
/// @throws std::invalid_argument unless all sizes are > 0.
TriangleMesh MakeBox(const Eigen::Vector3d& size);

/// A closed UV-ellipsoid centred at the origin with `rings` latitude bands and
/// `segments` longitude segments. @throws std::invalid_argument for radii <= 0,
/// rings < 2 or segments < 3.
TriangleMesh MakeEllipsoid(const Eigen::Vector3d& radii, int rings = 24, int segments = 48);

}  // namespace cairn::geometry
