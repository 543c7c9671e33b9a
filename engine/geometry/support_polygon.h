#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

namespace cairn::geometry {

/// The region through which a stone bears on what is below it: the convex
/// outline of its contact points in their best-fit (PCA) plane. World frame,
/// metres.
struct SupportPolygon {
  /// Boundary points in the world, counter-clockwise seen from `normal`.
  std::vector<Eigen::Vector3d> points;
  double area = 0.0;                                   ///< m², 0 when degenerate
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();   ///< unit, oriented to +z (against gravity)
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  ///< area centroid (mean point if degenerate)
  int contact_count = 0;                               ///< contact points after simplification

  /// True when the projection of `point` along `direction` onto the polygon's
  /// plane lies inside the polygon (boundary included, `tolerance` m outward).
  /// A degenerate polygon (area 0) contains nothing.
  bool ContainsProjection(const Eigen::Vector3d& point, const Eigen::Vector3d& direction,
                          double tolerance = 0.0) const;

  /// The polygon carried along with its stone by the rigid `motion` (world
  /// frame): a stone measured or settled away from where it was planned.
  SupportPolygon Moved(const Eigen::Isometry3d& motion) const;
};

/// Builds the support polygon of `contacts` (world points, metres): merges
/// points closer than `merge_distance`, fits a plane by PCA, projects onto it,
/// triangulates in 2-D (CGAL Delaunay) and sums the triangles' area and
/// centroid. Fewer than 3 distinct points or collinear points give area 0.
SupportPolygon ComputeSupportPolygon(const std::vector<Eigen::Vector3d>& contacts,
                                     double merge_distance);

/// The flattest broad top of a body given its (collision) points in the world:
/// what a next stone can rest on. For the vertical and for directions tilted
/// up to `max_tilt` rad (every 5° of tilt, 16 azimuths), the points within
/// `band` m of the body's supporting plane in that direction form a candidate
/// plateau (ComputeSupportPolygon of them), taken once more along that
/// plateau's own normal; the one with the largest area wins, ties to the
/// smaller tilt. Area 0 when the top is a point or an edge.
SupportPolygon ComputeTopPlateau(const std::vector<Eigen::Vector3d>& points, double band,
                                 double max_tilt, double merge_distance);

}  // namespace cairn::geometry
