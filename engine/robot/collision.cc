#include "engine/robot/collision.h"

#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/capsule.h>
#include <fcl/geometry/shape/convex.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/distance.h>

#include <cmath>
#include <limits>
#include <stdexcept>

#include "engine/geometry/convex_hull.h"

namespace cairn::robot {
namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();

// GJK's stopping tolerance on the distance (m): a thousandth of a scan's
// accuracy; a tighter one only costs iterations in the planner's inner loop.
constexpr double kDistanceTolerance = 1e-6;
// FCL's own GJK (GST_INDEP), not libccd's: on a capsule over a box libccd
// stops 3e-6 m off the exact distance at any tolerance; FCL's is within 1e-6.
constexpr fcl::GJKSolverType kSolver = fcl::GST_INDEP;

using Geometry = std::shared_ptr<const fcl::CollisionGeometryd>;

// One solid ready for FCL: its geometry, its pose and its cell-frame bounds.
struct Body {
  std::string name;
  Geometry geometry;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  Eigen::Vector3d local_centre = Eigen::Vector3d::Zero();  // of the local AABB
  Eigen::Vector3d local_half = Eigen::Vector3d::Zero();
  Eigen::AlignedBox3d bounds;  // cell frame, refreshed by SetPose
  bool enabled = true;

  void SetPose(const Eigen::Isometry3d& new_pose) {
    pose = new_pose;
    // The box of a rotated box: centre moves, half extents through |R|.
    const Eigen::Vector3d centre = pose * local_centre;
    const Eigen::Vector3d half = pose.linear().cwiseAbs() * local_half;
    bounds = Eigen::AlignedBox3d(centre - half, centre + half);
  }
};

bool Finite(const Eigen::Isometry3d& pose) {
  return pose.matrix().allFinite();
}

void CheckPose(const Eigen::Isometry3d& pose, const std::string& name) {
  if (!Finite(pose)) throw std::invalid_argument("solid '" + name + "': pose is not finite");
}

void CheckClearance(double clearance) {
  if (!(clearance >= 0) || !std::isfinite(clearance)) {
    throw std::invalid_argument("clearance must be finite and >= 0");
  }
}

Geometry MakeGeometry(const Solid& solid, const std::string& name) {
  const std::string what = "solid '" + name + "': ";
  switch (solid.kind) {
    case Solid::Kind::kBox: {
      const Eigen::Vector3d& s = solid.box_size;
      if (!s.allFinite() || !(s.minCoeff() > 0)) {
        throw std::invalid_argument(what + "box sizes must be finite and > 0");
      }
      auto box = std::make_shared<fcl::Boxd>(s.x(), s.y(), s.z());
      box->computeLocalAABB();
      return box;
    }
    case Solid::Kind::kCapsule: {
      if (!(solid.radius > 0) || !std::isfinite(solid.radius) || !(solid.length >= 0) ||
          !std::isfinite(solid.length)) {
        throw std::invalid_argument(what + "capsule needs radius > 0 and length >= 0");
      }
      auto capsule = std::make_shared<fcl::Capsuled>(solid.radius, solid.length);
      capsule->computeLocalAABB();
      return capsule;
    }
    case Solid::Kind::kConvex: {
      for (const Eigen::Vector3d& p : solid.points) {
        if (!p.allFinite()) throw std::invalid_argument(what + "convex point is not finite");
      }
      // FCL's Convex wants the faces; the project's exact hull (Bullet) gives
      // them wound outward, as FCL requires.
      const geometry::TriangleMesh hull = geometry::ComputeConvexHull(solid.points);
      if (hull.empty()) {
        throw std::invalid_argument(what + "convex points span no volume (need 4 not coplanar)");
      }
      auto vertices =
          std::make_shared<std::vector<fcl::Vector3d>>(hull.vertices.begin(), hull.vertices.end());
      auto faces = std::make_shared<std::vector<int>>();
      faces->reserve(hull.faces.size() * 4);
      for (const Eigen::Vector3i& f : hull.faces) {
        faces->insert(faces->end(), {3, f[0], f[1], f[2]});
      }
      auto convex =
          std::make_shared<fcl::Convexd>(vertices, static_cast<int>(hull.faces.size()), faces);
      convex->computeLocalAABB();
      return convex;
    }
  }
  throw std::invalid_argument(what + "unknown kind");
}

Body MakeBody(const PlacedSolid& placed) {
  CheckPose(placed.pose, placed.name);
  Body body;
  body.name = placed.name;
  body.geometry = MakeGeometry(placed.solid, placed.name);
  const fcl::AABBd& box = body.geometry->aabb_local;
  body.local_centre = (box.min_ + box.max_) / 2;
  body.local_half = (box.max_ - box.min_) / 2;
  body.SetPose(placed.pose);
  return body;
}

// Lower bound of the distance between two boxes (0 when they overlap).
double BoundsGap(const Eigen::AlignedBox3d& a, const Eigen::AlignedBox3d& b) {
  const Eigen::Vector3d gap =
      (a.min() - b.max()).cwiseMax(b.min() - a.max()).cwiseMax(Eigen::Vector3d::Zero());
  return gap.norm();
}

bool Collide(const Body& a, const Body& b) {
  fcl::CollisionRequestd request;  // one contact, no contact points: a yes/no
  request.gjk_solver_type = kSolver;
  fcl::CollisionResultd result;
  fcl::collide(a.geometry.get(), a.pose, b.geometry.get(), b.pose, request, result);
  return result.isCollision();
}

// The penetration depth (m, >= 0) of two solids that collide, from FCL's
// contact (boxes: the exact box-box test; others: libccd's EPA). EPA can
// throw on degenerate simplices (faces flush with each other); then the
// pair is reported as touching (depth 0): still a hit, never a NaN.
double PenetrationDepth(const Body& a, const Body& b) {
  // libccd's EPA here: FCL's own solver gives no depth for these pairs.
  fcl::CollisionRequestd request(1, /*enable_contact=*/true);
  fcl::CollisionResultd result;
  try {
    fcl::collide(a.geometry.get(), a.pose, b.geometry.get(), b.pose, request, result);
  } catch (const std::exception&) {
    return 0.0;
  }
  double depth = 0.0;
  for (std::size_t i = 0; i < result.numContacts(); ++i) {
    const double d = result.getContact(i).penetration_depth;
    if (std::isfinite(d)) depth = std::max(depth, d);
  }
  return depth;
}

// Distance (m) of two separate solids by GJK; negative (FCL returns -1) when
// they penetrate. FCL's signed distance (libccd EPA) is not used: it throws
// on flush faces, the common case of a box on a table.
double UnsignedDistance(const Body& a, const Body& b) {
  fcl::DistanceRequestd request;
  request.distance_tolerance = kDistanceTolerance;
  request.gjk_solver_type = kSolver;
  fcl::DistanceResultd result;
  double d = -1.0;
  try {
    d = fcl::distance(a.geometry.get(), a.pose, b.geometry.get(), b.pose, request, result);
  } catch (const std::exception&) {
    d = Collide(a, b) ? -1.0 : 0.0;
  }
  return std::isfinite(d) ? d : (Collide(a, b) ? -1.0 : 0.0);
}

// Signed distance: the GJK distance when apart, minus the penetration depth
// when they collide.
double SignedDistance(const Body& a, const Body& b) {
  const double d = UnsignedDistance(a, b);
  if (d > 0) return d;
  return Collide(a, b) ? -PenetrationDepth(a, b) : std::max(d, 0.0);
}

// The distance of a pair when it is within `clearance`, else nullopt.
std::optional<double> Within(const Body& a, const Body& b, double clearance) {
  if (BoundsGap(a.bounds, b.bounds) > clearance) return std::nullopt;
  if (clearance == 0) {
    if (!Collide(a, b)) return std::nullopt;
    return -PenetrationDepth(a, b);
  }
  const double d = UnsignedDistance(a, b);
  if (d >= clearance) return std::nullopt;
  if (d > 0) return d;
  return Collide(a, b) ? -PenetrationDepth(a, b) : 0.0;
}

}  // namespace

Solid Solid::Box(const Eigen::Vector3d& size) {
  Solid solid;
  solid.kind = Kind::kBox;
  solid.box_size = size;
  return solid;
}

Solid Solid::Capsule(double radius, double length) {
  Solid solid;
  solid.kind = Kind::kCapsule;
  solid.radius = radius;
  solid.length = length;
  return solid;
}

Solid Solid::Convex(std::vector<Eigen::Vector3d> points) {
  Solid solid;
  solid.kind = Kind::kConvex;
  solid.points = std::move(points);
  return solid;
}

std::vector<Eigen::Vector3d> HullPoints(const Solid& solid, int segments) {
  if (segments < 3) throw std::invalid_argument("HullPoints: fewer than 3 segments");
  std::vector<Eigen::Vector3d> points;
  switch (solid.kind) {
    case Solid::Kind::kBox:
      for (int corner = 0; corner < 8; ++corner) {
        const Eigen::Vector3d sign((corner & 1) ? 1 : -1, (corner & 2) ? 1 : -1,
                                   (corner & 4) ? 1 : -1);
        points.push_back(0.5 * solid.box_size.cwiseProduct(sign));
      }
      break;
    case Solid::Kind::kCapsule: {
      const double half = 0.5 * solid.length;
      const double r = solid.radius;
      // The end circles, then each cap's ring at 45° and its pole.
      for (const double end : {-1.0, 1.0}) {
        for (const double latitude : {0.0, M_PI / 4}) {
          const double ring = r * std::cos(latitude);
          const double z = end * (half + r * std::sin(latitude));
          for (int k = 0; k < segments; ++k) {
            const double a = 2.0 * M_PI * k / segments;
            points.emplace_back(ring * std::cos(a), ring * std::sin(a), z);
          }
        }
        points.emplace_back(0.0, 0.0, end * (half + r));
      }
      break;
    }
    case Solid::Kind::kConvex:
      points = solid.points;
      break;
  }
  return points;
}

// ---- PreparedSolids ----

struct PreparedSolids::Impl {
  std::vector<Body> bodies;
};

PreparedSolids::PreparedSolids(const std::vector<PlacedSolid>& solids)
    : impl_(std::make_unique<Impl>()) {
  impl_->bodies.reserve(solids.size());
  for (const PlacedSolid& solid : solids) impl_->bodies.push_back(MakeBody(solid));
}
PreparedSolids::~PreparedSolids() = default;
PreparedSolids::PreparedSolids(PreparedSolids&&) noexcept = default;
PreparedSolids& PreparedSolids::operator=(PreparedSolids&&) noexcept = default;

int PreparedSolids::size() const {
  return static_cast<int>(impl_->bodies.size());
}
const std::string& PreparedSolids::name(int index) const {
  return impl_->bodies.at(index).name;
}
const Eigen::Isometry3d& PreparedSolids::pose(int index) const {
  return impl_->bodies.at(index).pose;
}

void PreparedSolids::SetPose(int index, const Eigen::Isometry3d& pose) {
  Body& body = impl_->bodies.at(index);
  CheckPose(pose, body.name);
  body.SetPose(pose);
}

std::optional<CollisionHit> PreparedSolids::FirstHitBetween(
    const std::vector<std::pair<int, int>>& pairs, double clearance) const {
  CheckClearance(clearance);
  for (const auto& [i, j] : pairs) {
    const Body& a = impl_->bodies.at(i);
    const Body& b = impl_->bodies.at(j);
    if (auto d = Within(a, b, clearance)) return CollisionHit{a.name, b.name, *d};
  }
  return std::nullopt;
}

CollisionHit PreparedSolids::NearestBetween(const std::vector<std::pair<int, int>>& pairs) const {
  CollisionHit best{"", "", kInfinity};
  for (const auto& [i, j] : pairs) {
    const Body& a = impl_->bodies.at(i);
    const Body& b = impl_->bodies.at(j);
    if (BoundsGap(a.bounds, b.bounds) >= best.distance) continue;
    const double d = SignedDistance(a, b);
    if (d < best.distance) best = {a.name, b.name, d};
  }
  return best;
}

// ---- CollisionScene ----

struct CollisionScene::Impl {
  std::vector<Body> obstacles;

  std::optional<CollisionHit> FirstHit(const std::vector<Body>& moving, double clearance) const {
    CheckClearance(clearance);
    for (const Body& m : moving) {
      for (const Body& o : obstacles) {
        if (!o.enabled) continue;
        if (auto d = Within(m, o, clearance)) return CollisionHit{m.name, o.name, *d};
      }
    }
    return std::nullopt;
  }

  CollisionHit Nearest(const std::vector<Body>& moving) const {
    CollisionHit best{"", "", kInfinity};
    for (const Body& m : moving) {
      for (const Body& o : obstacles) {
        if (!o.enabled) continue;
        // The box gap is a lower bound: a pair that cannot beat the best is skipped.
        if (BoundsGap(m.bounds, o.bounds) >= best.distance) continue;
        const double d = SignedDistance(m, o);
        if (d < best.distance) best = {m.name, o.name, d};
      }
    }
    return best;
  }
};

namespace {
std::vector<Body> MakeBodies(const std::vector<PlacedSolid>& solids) {
  std::vector<Body> bodies;
  bodies.reserve(solids.size());
  for (const PlacedSolid& solid : solids) bodies.push_back(MakeBody(solid));
  return bodies;
}
}  // namespace

CollisionScene::CollisionScene() : impl_(std::make_unique<Impl>()) {}
CollisionScene::~CollisionScene() = default;
CollisionScene::CollisionScene(CollisionScene&&) noexcept = default;
CollisionScene& CollisionScene::operator=(CollisionScene&&) noexcept = default;

int CollisionScene::Add(const PlacedSolid& obstacle) {
  impl_->obstacles.push_back(MakeBody(obstacle));
  return static_cast<int>(impl_->obstacles.size()) - 1;
}

void CollisionScene::SetPose(int index, const Eigen::Isometry3d& pose) {
  Body& body = impl_->obstacles.at(index);
  CheckPose(pose, body.name);
  body.SetPose(pose);
}

void CollisionScene::SetEnabled(int index, bool enabled) {
  impl_->obstacles.at(index).enabled = enabled;
}
bool CollisionScene::enabled(int index) const {
  return impl_->obstacles.at(index).enabled;
}

int CollisionScene::size() const {
  return static_cast<int>(impl_->obstacles.size());
}

const std::string& CollisionScene::name(int index) const {
  return impl_->obstacles.at(index).name;
}

std::optional<CollisionHit> CollisionScene::FirstHit(const std::vector<PlacedSolid>& moving,
                                                     double clearance) const {
  CheckClearance(clearance);
  return impl_->FirstHit(MakeBodies(moving), clearance);
}

CollisionHit CollisionScene::Nearest(const std::vector<PlacedSolid>& moving) const {
  return impl_->Nearest(MakeBodies(moving));
}

std::optional<CollisionHit> CollisionScene::FirstHit(const PreparedSolids& moving,
                                                     double clearance) const {
  return impl_->FirstHit(moving.impl_->bodies, clearance);
}

CollisionHit CollisionScene::Nearest(const PreparedSolids& moving) const {
  return impl_->Nearest(moving.impl_->bodies);
}

}  // namespace cairn::robot
