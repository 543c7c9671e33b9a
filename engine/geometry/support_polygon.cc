// The only translation unit that includes CGAL for the support polygon: CGAL
// headers compile slowly, so they stay out of every header.
#include "engine/geometry/support_polygon.h"

#include <CGAL/Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

namespace cairn::geometry {

namespace {
using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Delaunay = CGAL::Delaunay_triangulation_2<Kernel>;
using Point2 = Kernel::Point_2;
}  // namespace

SupportPolygon SupportPolygon::Moved(const Eigen::Isometry3d& motion) const {
  SupportPolygon moved = *this;
  for (Eigen::Vector3d& p : moved.points) p = motion * p;
  moved.centroid = motion * centroid;
  moved.normal = (motion.linear() * normal).normalized();
  return moved;
}

bool SupportPolygon::ContainsProjection(const Eigen::Vector3d& point,
                                        const Eigen::Vector3d& direction, double tolerance) const {
  if (!(area > 0.0) || points.size() < 3) return false;
  const double along = direction.dot(normal);
  if (std::abs(along) < 1e-9) return false;  // parallel to the plane: no projection
  const double t = (centroid - point).dot(normal) / along;
  const Eigen::Vector3d q = point + t * direction;
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d& a = points[i];
    const Eigen::Vector3d& b = points[(i + 1) % points.size()];
    const Eigen::Vector3d edge = b - a;
    const double length = edge.norm();
    if (length <= 0.0) continue;
    // Signed distance of q to the left of the edge (counter-clockwise about normal).
    const double side = edge.cross(q - a).dot(normal) / length;
    if (side < -tolerance) return false;
  }
  return true;
}

SupportPolygon ComputeSupportPolygon(const std::vector<Eigen::Vector3d>& contacts,
                                     double merge_distance) {
  SupportPolygon polygon;
  // 1. Simplify: greedily merge points closer than merge_distance (in input
  //    order, so the result is deterministic).
  std::vector<Eigen::Vector3d> points;
  std::vector<int> weights;
  const double merge2 = merge_distance * merge_distance;
  for (const Eigen::Vector3d& c : contacts) {
    bool merged = false;
    for (size_t i = 0; i < points.size(); ++i) {
      if ((points[i] / weights[i] - c).squaredNorm() <= merge2) {
        points[i] += c;
        ++weights[i];
        merged = true;
        break;
      }
    }
    if (!merged) {
      points.push_back(c);
      weights.push_back(1);
    }
  }
  for (size_t i = 0; i < points.size(); ++i) points[i] /= weights[i];
  polygon.contact_count = static_cast<int>(points.size());
  if (points.empty()) return polygon;

  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  polygon.centroid = mean;
  if (points.size() < 3) {
    polygon.points = points;
    return polygon;
  }

  // 2. PCA plane: the normal is the direction of least spread, turned up.
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (const auto& p : points) covariance += (p - mean) * (p - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(covariance);
  Eigen::Vector3d normal = solver.eigenvectors().col(0).normalized();
  if (normal.z() < 0.0) normal = -normal;
  polygon.normal = normal;
  Eigen::Vector3d u = solver.eigenvectors().col(2).normalized();
  u = (u - u.dot(normal) * normal).normalized();
  const Eigen::Vector3d v = normal.cross(u);

  // 3. Project to 2-D and triangulate (Delaunay): area and area centroid.
  std::vector<Point2> projected;
  projected.reserve(points.size());
  for (const auto& p : points) projected.emplace_back((p - mean).dot(u), (p - mean).dot(v));
  Delaunay triangulation(projected.begin(), projected.end());
  if (triangulation.dimension() < 2) {  // collinear
    polygon.points = points;
    return polygon;
  }
  double area = 0.0;
  double cx = 0.0;
  double cy = 0.0;
  for (auto face = triangulation.finite_faces_begin(); face != triangulation.finite_faces_end();
       ++face) {
    const Point2& a = face->vertex(0)->point();
    const Point2& b = face->vertex(1)->point();
    const Point2& c = face->vertex(2)->point();
    const double twice = (b.x() - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (b.y() - a.y());
    const double triangle = 0.5 * std::abs(twice);
    area += triangle;
    cx += triangle * (a.x() + b.x() + c.x()) / 3.0;
    cy += triangle * (a.y() + b.y() + c.y()) / 3.0;
  }
  polygon.area = area;
  if (area > 0.0) polygon.centroid = mean + (cx / area) * u + (cy / area) * v;

  // 4. Boundary: the triangulation's convex hull, counter-clockwise about the
  //    normal (u, v, normal is right-handed), starting from the lowest index
  //    vertex order CGAL gives; sorted by angle to be independent of it.
  std::vector<std::pair<double, Eigen::Vector2d>> hull;
  auto circulator = triangulation.incident_vertices(triangulation.infinite_vertex());
  const auto start = circulator;
  do {
    const Point2& p = circulator->point();
    hull.push_back({0.0, Eigen::Vector2d(p.x(), p.y())});
  } while (++circulator != start);
  const Eigen::Vector2d c2(cx / area, cy / area);
  for (auto& h : hull) h.first = std::atan2(h.second.y() - c2.y(), h.second.x() - c2.x());
  std::sort(hull.begin(), hull.end(), [](const auto& a, const auto& b) {
    if (a.first != b.first) return a.first < b.first;
    return a.second.x() < b.second.x();
  });
  for (const auto& h : hull) polygon.points.push_back(mean + h.second.x() * u + h.second.y() * v);
  return polygon;
}

SupportPolygon ComputeTopPlateau(const std::vector<Eigen::Vector3d>& points, double band,
                                 double max_tilt, double merge_distance) {
  std::vector<Eigen::Vector3d> directions{Eigen::Vector3d::UnitZ()};
  const double tilt_step = 5.0 * M_PI / 180.0;
  for (double tilt = tilt_step; tilt <= max_tilt + 1e-9; tilt += tilt_step) {
    for (int k = 0; k < 16; ++k) {
      const double azimuth = k * M_PI / 8.0;
      directions.emplace_back(std::sin(tilt) * std::cos(azimuth),
                              std::sin(tilt) * std::sin(azimuth), std::cos(tilt));
    }
  }
  std::vector<Eigen::Vector3d> plateau;
  auto plateau_along = [&](const Eigen::Vector3d& n) {
    double top = -std::numeric_limits<double>::infinity();
    for (const auto& p : points) top = std::max(top, n.dot(p));
    plateau.clear();
    for (const auto& p : points) {
      if (n.dot(p) >= top - band) plateau.push_back(p);
    }
    return ComputeSupportPolygon(plateau, merge_distance);
  };
  SupportPolygon best;
  bool have = false;
  for (const Eigen::Vector3d& n : directions) {
    SupportPolygon candidate = plateau_along(n);
    // A sampled direction is up to 2.5° off the face; once more along the
    // face's own (PCA) normal picks up the whole face.
    if (candidate.area > 0.0 && std::acos(std::min(1.0, candidate.normal.z())) <= max_tilt) {
      SupportPolygon refined = plateau_along(candidate.normal);
      if (refined.area > candidate.area) candidate = std::move(refined);
    }
    // Strictly larger only: directions are in order of increasing tilt.
    if (!have || candidate.area > best.area + 1e-12) {
      best = std::move(candidate);
      have = true;
    }
  }
  return best;
}

}  // namespace cairn::geometry
