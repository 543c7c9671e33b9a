#include "engine/perception/shape_estimation.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "engine/geometry/convex_hull.h"
#include "engine/geometry/mass_properties.h"
#include "engine/stones/stone_library.h"

namespace cairn::perception {
namespace {

// A camera less than this far off the table's normal (as a share of its
// distance) looks straight down: it sees the whole top, and the back it
// cannot see is the underside, which the resting patch fills.
constexpr double kStraightDown = 0.05;
// A stone at rest bears on the table near the middle of its footprint, not
// on the rim (rounded stones curve in underneath: extruding the whole seen
// outline down to the table made the scanned stones 1.5 times their volume
// on the bench, as a cylinder is of its inscribed ellipsoid). The seen
// points within this share of the footprint's radius of its middle are
// projected onto the table as the patch it rests on (0.2 measured best of
// 0, 0.2, 0.3, 0.4, 0.5, 0.7, 1 on 80 bench scenes; docs/perception.md).
constexpr double kRestingPatch = 0.2;
// The hidden back as deep as this share of the seen front: the full mirror
// (1) bounds the volume from above and overestimated it by 17–35 % (median,
// per 20 scenes); half of it was within 10 %.
constexpr double kBackDepth = 0.5;

struct TableFrame {
  Eigen::Vector3d origin;  ///< on the table, under the points' centroid
  Eigen::Matrix3d axes;    ///< columns x, y, z (z = the table's normal)
  Eigen::Vector3d ToLocal(const Eigen::Vector3d& p) const {
    return axes.transpose() * (p - origin);
  }
};

// z = the table's normal; x = the footprint's longest extent (2D principal
// axis of the points seen from above).
TableFrame MakeTableFrame(const std::vector<Eigen::Vector3d>& points, const Plane& table) {
  const Eigen::Vector3d z = table.normal.normalized();
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : points) centroid += p;
  centroid /= static_cast<double>(points.size());
  TableFrame frame;
  frame.origin = centroid - (z.dot(centroid) + table.d) * z;
  const Eigen::Vector3d seed =
      std::abs(z.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d u = (seed - seed.dot(z) * z).normalized(), v = z.cross(u);
  Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
  for (const Eigen::Vector3d& p : points) {
    const Eigen::Vector2d q((p - centroid).dot(u), (p - centroid).dot(v));
    scatter += q * q.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> solver(scatter);
  const Eigen::Vector2d major = solver.eigenvectors().col(1);
  const Eigen::Vector3d x = (major.x() * u + major.y() * v).normalized();
  frame.axes.col(0) = x;
  frame.axes.col(1) = z.cross(x);
  frame.axes.col(2) = z;
  return frame;
}

double HullVolume(const geometry::TriangleMesh& hull) {
  return hull.faces.empty() ? 0.0 : geometry::ComputeMassProperties(hull, 1.0).volume;
}

}  // namespace

ShapeEstimate EstimateShape(const std::vector<Eigen::Vector3f>& points, const Plane& table,
                            const Eigen::Vector3d& viewpoint,
                            const ShapeEstimationOptions& options) {
  ShapeEstimate estimate;
  std::vector<Eigen::Vector3d> seen;
  seen.reserve(points.size());
  for (const Eigen::Vector3f& p : points) {
    if (p.allFinite()) seen.push_back(p.cast<double>());
  }
  estimate.points = static_cast<int>(seen.size());
  if (estimate.points < options.min_points) {
    char why[120];
    std::snprintf(why, sizeof why, "%d points seen, at least %d needed", estimate.points,
                  options.min_points);
    estimate.refusal = why;
    return estimate;
  }
  if (!(table.normal.norm() > 0.5)) {
    estimate.refusal = "no table under it";
    return estimate;
  }

  // Seen points and the patch they rest on, in the table frame (z up).
  const TableFrame frame = MakeTableFrame(seen, table);
  std::vector<Eigen::Vector3d> local;
  local.reserve(seen.size() * 3);
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : seen) {
    Eigen::Vector3d q = frame.ToLocal(p);
    q.z() = std::max(q.z(), 0.0);  // noise below the table is the table
    local.push_back(q);
    centroid += q;
  }
  centroid /= static_cast<double>(local.size());
  auto from_middle = [&](const Eigen::Vector3d& q) {
    return std::hypot(q.x() - centroid.x(), q.y() - centroid.y());
  };
  double radius = 0.0;
  for (const Eigen::Vector3d& q : local) radius = std::max(radius, from_middle(q));
  const std::size_t seen_count = local.size();
  for (std::size_t i = 0; i < seen_count; ++i) {
    if (from_middle(local[i]) <= kRestingPatch * radius)
      local.push_back({local[i].x(), local[i].y(), 0.0});
  }
  const std::size_t lower_count = local.size();
  estimate.volume_low = HullVolume(geometry::ComputeConvexHull(local));

  // The hidden back: the points in front of the vertical plane through the
  // centroid that faces the camera, mirrored behind it at kBackDepth of
  // their depth (the estimate). The upper bound mirrors every point across
  // it (a stone symmetric about the plane, as deep behind as in front and
  // as far in front as the seen top reaches behind).
  Eigen::Vector3d towards_back = centroid - frame.ToLocal(viewpoint);
  towards_back.z() = 0.0;
  const double camera_distance = (frame.ToLocal(viewpoint) - centroid).norm();
  geometry::TriangleMesh shape;
  if (towards_back.norm() > kStraightDown * camera_distance) {
    const Eigen::Vector3d h = towards_back.normalized();
    std::vector<Eigen::Vector3d> upper = local;
    for (std::size_t i = 0; i < lower_count; ++i) {
      const double depth = (local[i] - centroid).dot(h);  // < 0: in front of the plane
      upper.push_back(local[i] - 2.0 * depth * h);
      if (depth < 0.0) local.push_back(local[i] - (1.0 + kBackDepth) * depth * h);
    }
    shape = geometry::ComputeConvexHull(local);
    estimate.volume_high = HullVolume(geometry::ComputeConvexHull(upper));
  } else {
    shape = geometry::ComputeConvexHull(local);
    estimate.volume_high = estimate.volume_low;
  }
  estimate.volume = HullVolume(shape);
  if (estimate.volume_low <= 0.0 || estimate.volume <= 0.0) {
    estimate.refusal = "what is seen of it spans no volume";
    return estimate;
  }

  // The object frame: origin at the shape's centroid, axes the table frame's.
  const Eigen::Vector3d center = geometry::ComputeMassProperties(shape, 1.0).center_of_mass;
  for (Eigen::Vector3d& vertex : shape.vertices) vertex -= center;
  estimate.mesh = std::move(shape);
  estimate.extents = estimate.mesh.Bounds().sizes();
  estimate.pose.linear() = frame.axes;
  estimate.pose.translation() = frame.origin + frame.axes * center;
  estimate.valid = true;
  return estimate;
}

stones::Stone MakeEstimatedStone(const std::string& id, const ShapeEstimate& estimate,
                                 double density, const std::string& source) {
  stones::ImportOptions import;
  import.unit = "m";
  import.density = density;
  stones::Stone stone = stones::BuildStone(id, source + " (estimated)", estimate.mesh, import);
  stone.estimate = stones::StoneEstimate{kShapeEstimationMethod, estimate.volume_low,
                                         estimate.volume_high, source};
  return stone;
}

}  // namespace cairn::perception
