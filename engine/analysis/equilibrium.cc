#include "engine/analysis/equilibrium.h"

#include <glpk.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <stdexcept>
#include <tuple>
#include <utility>

#include "engine/core/error.h"
#include "engine/geometry/convex_hull.h"
#include "engine/physics/world.h"
#include "engine/planning/plan.h"
#include "engine/stones/stone_library.h"

namespace cairn::analysis {
namespace {

constexpr double kGravity = 9.81;  // m/s², as physics::WorldOptions
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// An interface within 5° of vertical carries no weight of its own: neither
// block rests on the other through it, and the centre of mass has no
// meaningful vertical projection onto it.
const double kRestingNormalZ = std::sin(5.0 * M_PI / 180.0);
// Points closer than this (m) are one point in the 2-D polygon work: far
// below any gap that matters, far above double rounding at stone scale.
constexpr double kSamePoint = 1e-7;
// At most this many points per convex part, farthest-point sampled: what
// physics::StoneBodyModel::FromStone gives Bullet by default (the planner's
// worlds), so the analysis sees the hulls Bullet settled the stones on.
constexpr int kBulletHullPoints = 96;
// LP coefficients are of order one (rows scaled by weight and size); below
// this they are rounding noise.
constexpr double kNegligibleCoefficient = 1e-12;
constexpr int kSimplexIterationLimit = 200000;

std::string Millimetres(double metres) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.1f mm", metres * 1e3);
  return buffer;
}

std::string Quoted(const std::string& name) {
  return "'" + name + "'";
}

// ------------------------------------------------------------ geometry ----

// One convex part in the world: its hull's corners, edges and outward planes.
struct WorldPart {
  int block = 0;
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::pair<int, int>> edges;
  std::vector<Eigen::Vector4d> planes;  // n, d: n·x <= d inside
  Eigen::AlignedBox3d bounds;
};

WorldPart MakeWorldPart(const RigidBlock& block, int index, size_t part_index) {
  std::vector<Eigen::Vector3d> points;
  points.reserve(block.convex_parts[part_index].size());
  for (const Eigen::Vector3d& p : block.convex_parts[part_index]) points.push_back(block.pose * p);
  const geometry::TriangleMesh hull = geometry::ComputeConvexHull(points);
  if (hull.empty()) {
    throw InputError("block " + Quoted(block.name) + ": convex part " + std::to_string(part_index) +
                     " spans no volume");
  }
  WorldPart part;
  part.block = index;
  // Bullet computes the hull on integer coordinates and returns its corners
  // rounded by ~1e-7 m; each is one of the input points, taken exactly, so
  // that an inclined face keeps its exact normal.
  for (const Eigen::Vector3d& corner : hull.vertices) {
    const Eigen::Vector3d* nearest = &points.front();
    for (const Eigen::Vector3d& p : points) {
      if ((p - corner).squaredNorm() < (*nearest - corner).squaredNorm()) nearest = &p;
    }
    part.vertices.push_back(*nearest);
  }
  for (int f = 0; f < static_cast<int>(hull.faces.size()); ++f) {
    const Eigen::Vector3i& face = hull.faces[static_cast<size_t>(f)];
    const Eigen::Vector3d& first = part.vertices[static_cast<size_t>(face[0])];
    const Eigen::Vector3d cross = (part.vertices[static_cast<size_t>(face[1])] - first)
                                      .cross(part.vertices[static_cast<size_t>(face[2])] - first);
    if (cross.norm() < kSamePoint * kSamePoint) continue;  // degenerate sliver
    const Eigen::Vector3d n = cross.normalized();
    part.planes.emplace_back(n.x(), n.y(), n.z(), n.dot(first));
    for (int k = 0; k < 3; ++k) {
      const int a = face[k];
      const int b = face[(k + 1) % 3];
      if (a < b) part.edges.emplace_back(a, b);  // each edge once (it has two faces)
    }
  }
  for (const auto& v : part.vertices) part.bounds.extend(v);
  return part;
}

// Signed distance of `x` from a convex hull: exact inside and near faces.
double HullDistance(const WorldPart& part, const Eigen::Vector3d& x) {
  double distance = -std::numeric_limits<double>::infinity();
  for (const auto& plane : part.planes)
    distance = std::max(distance, plane.head<3>().dot(x) - plane.w());
  return distance;
}

// Deepest vertex of `a` inside `b`, m (0 when none is inside).
double VertexPenetration(const WorldPart& a, const WorldPart& b) {
  double depth = 0.0;
  for (const auto& v : a.vertices) {
    if (!b.bounds.contains(v)) continue;
    depth = std::max(depth, -HullDistance(b, v));
  }
  return depth;
}

double MinAlong(const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& n) {
  double value = std::numeric_limits<double>::infinity();
  for (const auto& p : points) value = std::min(value, n.dot(p));
  return value;
}
double MaxAlong(const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& n) {
  double value = -std::numeric_limits<double>::infinity();
  for (const auto& p : points) value = std::max(value, n.dot(p));
  return value;
}

// The points of a hull on the side n·x <= level (keep_below) or n·x >= level:
// its vertices there and where its edges cross the level.
std::vector<Eigen::Vector3d> Slice(const WorldPart& part, const Eigen::Vector3d& n, double level,
                                   bool keep_below) {
  const double sign = keep_below ? 1.0 : -1.0;
  std::vector<Eigen::Vector3d> points;
  for (const auto& v : part.vertices) {
    if (sign * (n.dot(v) - level) <= 0.0) points.push_back(v);
  }
  for (const auto& [a, b] : part.edges) {
    const Eigen::Vector3d& pa = part.vertices[static_cast<size_t>(a)];
    const Eigen::Vector3d& pb = part.vertices[static_cast<size_t>(b)];
    const double da = n.dot(pa) - level;
    const double db = n.dot(pb) - level;
    if ((da < 0.0) != (db < 0.0)) points.push_back(pa + (pb - pa) * (da / (da - db)));
  }
  return points;
}

// ------------------------------------------------------ 2-D polygon work ----

using Point2 = Eigen::Vector2d;

double Cross(const Point2& o, const Point2& a, const Point2& b) {
  return (a - o).x() * (b - o).y() - (a - o).y() * (b - o).x();
}

// Convex hull, counter-clockwise, collinear points dropped (Andrew's chain).
// 1 or 2 points for a point or a segment.
std::vector<Point2> ConvexHull2(std::vector<Point2> points) {
  std::sort(points.begin(), points.end(), [](const Point2& a, const Point2& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  std::vector<Point2> unique;
  for (const auto& p : points) {
    if (unique.empty() || (p - unique.back()).norm() > kSamePoint) unique.push_back(p);
  }
  if (unique.size() < 3) return unique;
  std::vector<Point2> hull(2 * unique.size());
  size_t k = 0;
  // Tolerance on the turn: an area of kSamePoint² counts as straight.
  const double straight = kSamePoint * kSamePoint;
  for (const auto& p : unique) {
    while (k >= 2 && Cross(hull[k - 2], hull[k - 1], p) <= straight) --k;
    hull[k++] = p;
  }
  for (size_t i = unique.size() - 1, lower = k + 1; i-- > 0;) {
    while (k >= lower && Cross(hull[k - 2], hull[k - 1], unique[i]) <= straight) --k;
    hull[k++] = unique[i];
  }
  hull.resize(k - 1);
  if (hull.size() < 3) {  // all collinear: the two ends
    return {unique.front(), unique.back()};
  }
  return hull;
}

// `subject` clipped to the left of the directed line a→b (Sutherland–Hodgman).
std::vector<Point2> ClipLeftOf(const std::vector<Point2>& subject, const Point2& a,
                               const Point2& b) {
  std::vector<Point2> out;
  const size_t n = subject.size();
  for (size_t i = 0; i < n; ++i) {
    const Point2& p = subject[i];
    const Point2& q = subject[(i + 1) % n];
    const double dp = Cross(a, b, p);
    const double dq = Cross(a, b, q);
    if (dp >= 0.0) out.push_back(p);
    if ((dp < 0.0) != (dq < 0.0)) out.push_back(p + (q - p) * (dp / (dp - dq)));
  }
  return out;
}

// Intersection of two convex outlines (each a hull from ConvexHull2).
std::vector<Point2> Intersect(const std::vector<Point2>& a, const std::vector<Point2>& b) {
  if (a.empty() || b.empty()) return {};
  const std::vector<Point2>* clipped = &a;
  const std::vector<Point2>* clipper = &b;
  if (b.size() < 3 && a.size() >= 3) std::swap(clipped, clipper);
  if (clipper->size() >= 3) {
    std::vector<Point2> result = *clipped;
    for (size_t i = 0; i < clipper->size() && !result.empty(); ++i) {
      result = ClipLeftOf(result, (*clipper)[i], (*clipper)[(i + 1) % clipper->size()]);
    }
    return ConvexHull2(result);
  }
  // Two points or segments (an edge across an edge): the points of each
  // within the tolerance of the other.
  auto near_segment = [](const Point2& p, const std::vector<Point2>& s) {
    if (s.size() == 1) return (p - s[0]).norm();
    const Point2 d = s[1] - s[0];
    const double t = std::clamp((p - s[0]).dot(d) / d.squaredNorm(), 0.0, 1.0);
    return (p - (s[0] + t * d)).norm();
  };
  std::vector<Point2> result;
  for (const auto& p : a) {
    if (near_segment(p, b) < 1e-4) result.push_back(p);
  }
  for (const auto& p : b) {
    if (near_segment(p, a) < 1e-4) result.push_back(p);
  }
  return ConvexHull2(result);
}

// Signed distance of `p` from the boundary of a convex counter-clockwise
// polygon: positive inside.
double SignedEdgeDistance(const std::vector<Point2>& polygon, const Point2& p) {
  bool inside = true;
  double inside_distance = std::numeric_limits<double>::infinity();
  double outside_distance = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < polygon.size(); ++i) {
    const Point2& a = polygon[i];
    const Point2& b = polygon[(i + 1) % polygon.size()];
    const Point2 d = b - a;
    const double length = d.norm();
    const double side = Cross(a, b, p) / length;  // > 0 left (inside)
    if (side < 0.0) inside = false;
    inside_distance = std::min(inside_distance, side);
    const double t = std::clamp((p - a).dot(d) / (length * length), 0.0, 1.0);
    outside_distance = std::min(outside_distance, (p - (a + t * d)).norm());
  }
  return inside ? inside_distance : -outside_distance;
}

// An orthonormal basis (t1, t2) of the plane normal to unit `n`.
std::pair<Eigen::Vector3d, Eigen::Vector3d> PlaneBasis(const Eigen::Vector3d& n) {
  const Eigen::Vector3d seed =
      std::abs(n.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d t1 = (seed - n * n.dot(seed)).normalized();
  return {t1, n.cross(t1)};
}

// The interface plane's frame: normal, basis, offset along the normal.
struct InterfacePlane {
  Eigen::Vector3d normal;
  Eigen::Vector3d t1;
  Eigen::Vector3d t2;
  double offset = 0.0;
  Point2 Project(const Eigen::Vector3d& x) const { return {t1.dot(x), t2.dot(x)}; }
  Eigen::Vector3d Lift(const Point2& p) const { return normal * offset + t1 * p.x() + t2 * p.y(); }
};

std::vector<Point2> ProjectedHull(const InterfacePlane& plane,
                                  const std::vector<Eigen::Vector3d>& points) {
  std::vector<Point2> projected;
  projected.reserve(points.size());
  for (const auto& p : points) projected.push_back(plane.Project(p));
  return ConvexHull2(std::move(projected));
}

ContactInterface MakeInterface(int lower, int upper, const InterfacePlane& plane,
                               const std::vector<Point2>& outline, double gap, double friction) {
  ContactInterface contact;
  contact.lower = lower;
  contact.upper = upper;
  contact.normal = plane.normal;
  contact.gap = gap;
  contact.friction = friction;
  contact.com_margin = kNaN;
  double area = 0.0;
  Point2 weighted = Point2::Zero();
  Point2 mean = Point2::Zero();
  for (size_t i = 0; i < outline.size(); ++i) {
    contact.polygon.push_back(plane.Lift(outline[i]));
    mean += outline[i];
    if (outline.size() >= 3) {
      const Point2& a = outline[0];
      const Point2& b = outline[i];
      const Point2& c = outline[(i + 1) % outline.size()];
      const double triangle = 0.5 * Cross(a, b, c);
      area += triangle;
      weighted += triangle * (a + b + c) / 3.0;
    }
  }
  contact.area = area;
  contact.centroid = plane.Lift(area > 0.0 ? Point2(weighted / area)
                                           : Point2(mean / static_cast<double>(outline.size())));
  return contact;
}

// The interface between convex parts `p` and `q` of different blocks, if
// they are within the gap tolerance; the normal is the face normal of
// either hull along which they are farthest apart (the separating axis
// among face normals: for a resting contact, the face one lies on), which
// stays defined for a point or an edge on a face, where a plane fitted to
// the contact points would not.
bool PartContact(const WorldPart& p, const WorldPart& q, const BlockStructure& structure,
                 const EquilibriumOptions& options, ContactInterface* out) {
  // n points from q to p; separation along n = min_p n·x − max_q n·x.
  double best = -std::numeric_limits<double>::infinity();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  for (const auto& plane : q.planes) {
    const Eigen::Vector3d n = plane.head<3>();
    const double s = MinAlong(p.vertices, n) - MaxAlong(q.vertices, n);
    if (s > best) best = s, normal = n;
  }
  for (const auto& plane : p.planes) {
    const Eigen::Vector3d n = -plane.head<3>();
    const double s = MinAlong(p.vertices, n) - MaxAlong(q.vertices, n);
    if (s > best) best = s, normal = n;
  }
  if (best > options.gap_tolerance) return false;
  const WorldPart* upper = &p;
  const WorldPart* lower = &q;
  if (normal.z() < 0.0) {
    std::swap(upper, lower);
    normal = -normal;
  }
  const double lower_top = MaxAlong(lower->vertices, normal);
  const double upper_bottom = MinAlong(upper->vertices, normal);
  InterfacePlane plane;
  plane.normal = normal;
  std::tie(plane.t1, plane.t2) = PlaneBasis(normal);
  plane.offset = 0.5 * (lower_top + upper_bottom);
  const std::vector<Point2> upper_outline =
      ProjectedHull(plane, Slice(*upper, normal, lower_top + options.gap_tolerance, true));
  const std::vector<Point2> lower_outline =
      ProjectedHull(plane, Slice(*lower, normal, upper_bottom - options.gap_tolerance, false));
  const std::vector<Point2> outline = Intersect(upper_outline, lower_outline);
  if (outline.empty()) return false;
  const RigidBlock& a = structure.blocks[static_cast<size_t>(lower->block)];
  const RigidBlock& b = structure.blocks[static_cast<size_t>(upper->block)];
  *out = MakeInterface(lower->block, upper->block, plane, outline, upper_bottom - lower_top,
                       std::min(a.friction, b.friction));
  return true;
}

bool GroundContact(const WorldPart& part, const BlockStructure& structure,
                   const EquilibriumOptions& options, ContactInterface* out) {
  const RigidBlock& block = structure.blocks[static_cast<size_t>(part.block)];
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  const double bottom = MinAlong(part.vertices, up);
  if (bottom < -options.max_penetration) {
    throw InputError("block " + Quoted(block.name) + " reaches " + Millimetres(-bottom) +
                     " below the ground (more than " + Millimetres(options.max_penetration) + ")");
  }
  if (bottom > options.gap_tolerance) return false;
  InterfacePlane plane;
  plane.normal = up;
  plane.t1 = Eigen::Vector3d::UnitX();
  plane.t2 = Eigen::Vector3d::UnitY();
  plane.offset = 0.5 * bottom;
  const std::vector<Point2> outline =
      ProjectedHull(plane, Slice(part, up, options.gap_tolerance, true));
  if (outline.empty()) return false;
  *out = MakeInterface(kGroundBlock, part.block, plane, outline, bottom,
                       std::min(block.friction, structure.ground_friction));
  return true;
}

Eigen::Vector3d WorldCom(const RigidBlock& block) {
  return block.pose * block.center_of_mass;
}

// Each block and every mobile block resting on it through interfaces that
// are not near vertical, transitively (the block itself first).
std::vector<std::vector<int>> LoadSets(const BlockStructure& structure,
                                       const std::vector<ContactInterface>& interfaces) {
  const size_t n = structure.blocks.size();
  std::vector<std::vector<int>> resting_on(n);
  for (const auto& c : interfaces) {
    if (c.lower == kGroundBlock || c.normal.z() <= kRestingNormalZ) continue;
    if (structure.blocks[static_cast<size_t>(c.upper)].fixed) continue;
    resting_on[static_cast<size_t>(c.lower)].push_back(c.upper);
  }
  std::vector<std::vector<int>> sets(n);
  for (size_t b = 0; b < n; ++b) {
    std::vector<bool> seen(n, false);
    std::vector<int> queue{static_cast<int>(b)};
    seen[b] = true;
    for (size_t head = 0; head < queue.size(); ++head) {
      for (int up : resting_on[static_cast<size_t>(queue[head])]) {
        if (!seen[static_cast<size_t>(up)]) {
          seen[static_cast<size_t>(up)] = true;
          queue.push_back(up);
        }
      }
    }
    sets[b] = queue;
  }
  return sets;
}

// The centre of mass of the mobile blocks of a load set; false when they
// weigh nothing.
bool LoadCom(const BlockStructure& structure, const std::vector<int>& set, Eigen::Vector3d& com) {
  double mass = 0.0;
  Eigen::Vector3d moment = Eigen::Vector3d::Zero();
  for (int b : set) {
    const RigidBlock& block = structure.blocks[static_cast<size_t>(b)];
    if (block.fixed) continue;
    mass += block.mass;
    moment += block.mass * WorldCom(block);
  }
  if (!(mass > 0.0)) return false;
  com = moment / mass;
  return true;
}

// A block resting on several interfaces (a stone bridging a joint): the
// margin of its load's centre of mass, seen from above, inside the hull of
// all of them. Each alone may not hold it; together they do. NaN when none
// is a resting face.
double CombinedComMargin(const BlockStructure& structure, const std::vector<int>& set,
                         const std::vector<ContactInterface>& interfaces,
                         const std::vector<int>& supports) {
  std::vector<Point2> outline;
  for (int i : supports) {
    const ContactInterface& c = interfaces[static_cast<size_t>(i)];
    if (c.normal.z() <= kRestingNormalZ) continue;
    for (const auto& v : c.polygon) outline.push_back(v.head<2>());
  }
  Eigen::Vector3d com;
  if (outline.size() < 3 || !LoadCom(structure, set, com)) return kNaN;
  return SignedEdgeDistance(ConvexHull2(outline), com.head<2>());
}

void FillComMargins(const BlockStructure& structure, std::vector<ContactInterface>& interfaces) {
  const auto sets = LoadSets(structure, interfaces);
  for (auto& c : interfaces) {
    c.com_margin = kNaN;
    if (c.normal.z() <= kRestingNormalZ || c.polygon.size() < 3) continue;
    Eigen::Vector3d com;
    if (!LoadCom(structure, sets[static_cast<size_t>(c.upper)], com)) continue;
    // Down the vertical onto the plane n·x = n·centroid.
    const Eigen::Vector3d on_plane =
        com - Eigen::Vector3d::UnitZ() * (c.normal.dot(com - c.centroid) / c.normal.z());
    InterfacePlane plane;
    plane.normal = c.normal;
    std::tie(plane.t1, plane.t2) = PlaneBasis(c.normal);
    std::vector<Point2> outline;
    for (const auto& v : c.polygon) outline.push_back(plane.Project(v));
    c.com_margin = SignedEdgeDistance(ConvexHull2(outline), plane.Project(on_plane));
  }
}

void CheckStructure(const BlockStructure& structure, const EquilibriumOptions& options) {
  if (options.friction_facets < 3 || options.load_directions < 1 ||
      !(options.gap_tolerance > 0.0) || !(options.max_penetration >= 0.0) ||
      !(options.max_load_factor > 0.0)) {
    throw std::invalid_argument("AnalyzeEquilibrium: options break a precondition");
  }
  bool any_mobile = false;
  for (const RigidBlock& block : structure.blocks) {
    const std::string name = "block " + Quoted(block.name);
    if (!block.pose.matrix().allFinite() || !block.center_of_mass.allFinite()) {
      throw InputError(name + ": pose or centre of mass is not finite");
    }
    if (block.convex_parts.empty()) throw InputError(name + ": no convex parts");
    if (!(block.friction >= 0.0)) throw InputError(name + ": friction is negative");
    if (block.fixed) continue;
    any_mobile = true;
    if (!(block.mass > 0.0)) {
      throw InputError(name + ": mass " + std::to_string(block.mass) + " kg is not positive");
    }
  }
  if (!any_mobile) throw InputError("structure: no mobile block");
}

// ------------------------------------------------------------------ LP ----

// GLPK keeps an environment per thread (its memory pool, the terminal
// hook), made on the thread's first call and freed only by glp_free_env in
// that thread: every thread that ever solved an LP — each job of the
// studio's and the web console's — left about 5 KiB behind (LeakSanitizer).
// One per thread, freed as the thread ends, after its last problem.
struct GlpkThreadEnvironment {
  ~GlpkThreadEnvironment() { glp_free_env(); }
};

glp_prob* CreateProblem() {
  thread_local GlpkThreadEnvironment environment;
  (void)environment;  // constructed here, destroyed at thread exit
  return glp_create_prob();
}

// The equilibrium LP of the blocks in `mobile` (others fixed): for every
// contact vertex of every interface that touches one of them, a force that
// is a non-negative combination of the friction pyramid's edges; for every
// mobile block, force and moment balance about its centre of mass with its
// weight and λ times its weight along a horizontal direction. Rows are
// scaled to the mean mobile weight and the structure's size so that every
// coefficient is of order one.
class EquilibriumLp {
 public:
  EquilibriumLp(const BlockStructure& structure, const std::vector<ContactInterface>& interfaces,
                const std::vector<int>& mobile, const EquilibriumOptions& options, bool with_slacks)
      : structure_(structure), options_(options), problem_(CreateProblem()) {
    row_of_.assign(structure.blocks.size(), -1);
    double weight = 0.0;
    Eigen::AlignedBox3d extent;
    for (int b : mobile) {
      row_of_[static_cast<size_t>(b)] = 6 * static_cast<int>(mobile_.size());
      mobile_.push_back(b);
      weight += structure.blocks[static_cast<size_t>(b)].mass * kGravity;
      extent.extend(WorldCom(structure.blocks[static_cast<size_t>(b)]));
    }
    for (const auto& c : interfaces) {
      for (const auto& v : c.polygon) extent.extend(v);
    }
    force_unit_ = weight / static_cast<double>(mobile_.size());
    length_unit_ = std::max(extent.diagonal().norm(), 1e-3);

    const int rows = 6 * static_cast<int>(mobile_.size());
    glp_set_obj_dir(problem_.get(), GLP_MAX);
    glp_add_rows(problem_.get(), rows);
    for (size_t k = 0; k < mobile_.size(); ++k) {
      const double w = structure.blocks[static_cast<size_t>(mobile_[k])].mass * kGravity;
      for (int r = 0; r < 6; ++r) {
        const double rhs = r == 2 ? w / force_unit_ : 0.0;  // Σf_z = weight
        glp_set_row_bnds(problem_.get(), static_cast<int>(6 * k) + r + 1, GLP_FX, rhs, rhs);
      }
    }
    std::vector<int> ia{0};
    std::vector<int> ja{0};
    std::vector<double> ar{0.0};
    int column = 0;
    auto add_column = [&](double cost) {
      column = glp_add_cols(problem_.get(), 1);
      glp_set_col_bnds(problem_.get(), column, GLP_LO, 0.0, 0.0);
      glp_set_obj_coef(problem_.get(), column, cost);
    };
    auto put = [&](int row, double value) {
      // Rounding leaves 1e-17 where a coefficient is 0 (cos π/2); kept,
      // it ruins GLPK's scaling (ratios of 1e16).
      if (std::abs(value) < kNegligibleCoefficient) return;
      ia.push_back(row + 1);
      ja.push_back(column);
      ar.push_back(value);
    };
    // Force g (per force unit) at world point x on block b, with `sign`.
    auto apply = [&](int b, const Eigen::Vector3d& x, const Eigen::Vector3d& g, double sign) {
      if (b == kGroundBlock) return;
      const int row = row_of_[static_cast<size_t>(b)];
      if (row < 0) return;
      const Eigen::Vector3d moment =
          (x - WorldCom(structure.blocks[static_cast<size_t>(b)])).cross(g) / length_unit_;
      for (int k = 0; k < 3; ++k) put(row + k, sign * g[k]);
      for (int k = 0; k < 3; ++k) put(row + 3 + k, sign * moment[k]);
    };
    for (const auto& c : interfaces) {
      const bool touches =
          (c.lower != kGroundBlock && row_of_[static_cast<size_t>(c.lower)] >= 0) ||
          row_of_[static_cast<size_t>(c.upper)] >= 0;
      if (!touches) continue;
      const auto [t1, t2] = PlaneBasis(c.normal);
      const int facets = c.friction > 0.0 ? options.friction_facets : 1;
      for (const auto& x : c.polygon) {
        for (int j = 0; j < facets; ++j) {
          const double angle = 2.0 * M_PI * j / facets;
          const Eigen::Vector3d g =
              c.normal + c.friction * (std::cos(angle) * t1 + std::sin(angle) * t2);
          add_column(0.0);
          apply(c.upper, x, g, 1.0);
          apply(c.lower, x, g, -1.0);
        }
      }
    }
    // λ: the lateral load, per weight; its coefficients are set per direction.
    add_column(1.0);
    lambda_column_ = column;
    glp_set_col_bnds(problem_.get(), lambda_column_, GLP_FX, 0.0, 0.0);
    if (with_slacks) {
      glp_set_obj_dir(problem_.get(), GLP_MIN);
      glp_set_obj_coef(problem_.get(), lambda_column_, 0.0);
      for (int r = 0; r < rows; ++r) {
        for (double sign : {1.0, -1.0}) {
          add_column(1.0);
          put(r, sign);
        }
      }
      first_slack_ = lambda_column_ + 1;
    }
    glp_load_matrix(problem_.get(), static_cast<int>(ia.size()) - 1, ia.data(), ja.data(),
                    ar.data());
    glp_term_out(GLP_OFF);  // the scaler reports on stdout otherwise
    glp_scale_prob(problem_.get(), GLP_SF_AUTO);
  }

  int rows() const { return glp_get_num_rows(problem_.get()); }
  int columns() const { return glp_get_num_cols(problem_.get()); }

  // Solves with λ fixed at 0. Returns GLPK's status text; `feasible` set.
  std::string SolveFeasibility(bool* feasible) {
    glp_set_col_bnds(problem_.get(), lambda_column_, GLP_FX, 0.0, 0.0);
    return Solve(feasible);
  }

  // Largest λ along `direction` (horizontal unit), up to max_load_factor.
  std::string SolveLoadFactor(const Eigen::Vector3d& direction, double* load_factor) {
    std::vector<int> index{0};
    std::vector<double> value{0.0};
    for (size_t k = 0; k < mobile_.size(); ++k) {
      const double w = structure_.blocks[static_cast<size_t>(mobile_[k])].mass * kGravity;
      for (int axis = 0; axis < 2; ++axis) {
        if (direction[axis] == 0.0) continue;
        index.push_back(static_cast<int>(6 * k) + axis + 1);
        value.push_back(w / force_unit_ * direction[axis]);
      }
    }
    glp_set_mat_col(problem_.get(), lambda_column_, static_cast<int>(index.size()) - 1,
                    index.data(), value.data());
    glp_set_col_bnds(problem_.get(), lambda_column_, GLP_DB, 0.0, options_.max_load_factor);
    bool feasible = false;
    const std::string status = Solve(&feasible);
    *load_factor = feasible ? glp_get_col_prim(problem_.get(), lambda_column_) : 0.0;
    return status;
  }

  // With slacks: the total residual (per force unit) of each mobile block's
  // rows at the minimum, indexed like `mobile`.
  std::vector<double> Residuals() {
    bool feasible = false;
    Solve(&feasible);
    std::vector<double> residual(mobile_.size(), 0.0);
    for (size_t k = 0; k < mobile_.size(); ++k) {
      for (int r = 0; r < 12; ++r) {
        residual[k] +=
            glp_get_col_prim(problem_.get(), first_slack_ + static_cast<int>(12 * k) + r);
      }
    }
    return residual;
  }

 private:
  struct ProblemDeleter {
    void operator()(glp_prob* p) const { glp_delete_prob(p); }
  };

  std::string Solve(bool* feasible) {
    glp_smcp parameters;
    glp_init_smcp(&parameters);
    parameters.msg_lev = GLP_MSG_OFF;
    parameters.presolve = GLP_OFF;  // keeps the basis between directions (warm start)
    // A guard, never reached by a structure of tens of stones (hundreds of
    // iterations): a cycling solve ends as "glpk error" instead of hanging.
    parameters.it_lim = kSimplexIterationLimit;
    const int code = glp_simplex(problem_.get(), &parameters);
    *feasible = false;
    if (code != 0) {
      // A failed start (singular basis) is retried once from the standard basis.
      glp_std_basis(problem_.get());
      const int again = glp_simplex(problem_.get(), &parameters);
      if (again != 0) return "glpk error " + std::to_string(again);
    }
    switch (glp_get_status(problem_.get())) {
      case GLP_OPT:
        *feasible = true;
        return "optimal";
      case GLP_FEAS:
        *feasible = true;
        return "feasible";
      case GLP_NOFEAS:
      case GLP_INFEAS:
        return "infeasible";
      case GLP_UNBND:
        *feasible = true;
        return "unbounded";
      default:
        return "undefined";
    }
  }

  const BlockStructure& structure_;
  const EquilibriumOptions& options_;
  std::unique_ptr<glp_prob, ProblemDeleter> problem_;
  std::vector<int> mobile_;
  std::vector<int> row_of_;
  double force_unit_ = 1.0;
  double length_unit_ = 1.0;
  int lambda_column_ = 0;
  int first_slack_ = 0;
};

Eigen::Vector3d LoadDirection(int k, int count, double* azimuth) {
  *azimuth = 2.0 * M_PI * k / count;
  return {std::cos(*azimuth), std::sin(*azimuth), 0.0};
}

// The smallest load factor over the options' directions of the blocks in
// `mobile` (others fixed); NaN when they are not in equilibrium.
double MinLoadFactor(const BlockStructure& structure,
                     const std::vector<ContactInterface>& interfaces,
                     const std::vector<int>& mobile, const EquilibriumOptions& options,
                     bool* holds) {
  EquilibriumLp lp(structure, interfaces, mobile, options, false);
  lp.SolveFeasibility(holds);
  if (!*holds) return kNaN;
  double smallest = std::numeric_limits<double>::infinity();
  for (int k = 0; k < options.load_directions; ++k) {
    double azimuth = 0.0;
    double factor = 0.0;
    lp.SolveLoadFactor(LoadDirection(k, options.load_directions, &azimuth), &factor);
    smallest = std::min(smallest, factor);
  }
  return smallest;
}

std::string FailureText(const BlockStructure& structure,
                        const std::vector<ContactInterface>& interfaces, int block,
                        int interface_index, size_t carried) {
  const std::string name = Quoted(structure.blocks[static_cast<size_t>(block)].name);
  const std::string with = carried > 1
                               ? " (with the " + std::to_string(carried - 1) +
                                     (carried == 2 ? " block" : " blocks") + " resting on it)"
                               : "";
  if (interface_index < 0) return "block " + name + with + " rests on nothing";
  const ContactInterface& c = interfaces[static_cast<size_t>(interface_index)];
  const std::string below = c.lower == kGroundBlock
                                ? "the ground"
                                : Quoted(structure.blocks[static_cast<size_t>(c.lower)].name);
  if (c.com_margin < 0.0) {
    return "block " + name + with + " has its centre of mass " + Millimetres(-c.com_margin) +
           " outside its support on " + below;
  }
  return "block " + name + with + " cannot be held by compression and friction on " + below;
}

}  // namespace

// -------------------------------------------------------------- public ----

RigidBlock RigidBlockFromMesh(const std::string& name, const geometry::TriangleMesh& mesh,
                              const Eigen::Isometry3d& pose, double mass,
                              const Eigen::Vector3d& center_of_mass, double friction) {
  if (mesh.vertices.size() < 4) {
    throw InputError("block " + Quoted(name) + ": a mesh of " +
                     std::to_string(mesh.vertices.size()) + " vertices spans no volume");
  }
  RigidBlock block;
  block.name = name;
  block.convex_parts.push_back(mesh.vertices);
  block.pose = pose;
  block.mass = mass;
  block.center_of_mass = center_of_mass;
  block.friction = friction;
  return block;
}

RigidBlock RigidBlockFromStone(const stones::Stone& stone, const Eigen::Isometry3d& mesh_pose,
                               double friction, double collision_margin) {
  if (stone.collision_parts.empty()) throw InputError("no collision shape");
  RigidBlock block;
  block.name = stone.id;
  block.pose = mesh_pose;
  block.mass = stone.mass.mass;
  block.center_of_mass = stone.mass.center_of_mass;
  block.friction = friction;
  // Bullet's hull of each part, as the planner's worlds built it: one part
  // at a time, so the parts stay apart.
  for (const stones::ConvexPart& part : stone.collision_parts) {
    stones::Stone one;
    one.id = stone.id;
    one.mass = stone.mass;
    one.collision_parts = {part};
    try {
      const auto model =
          physics::StoneBodyModel::FromStone(one, collision_margin, kBulletHullPoints);
      std::vector<Eigen::Vector3d> points;
      for (const Eigen::Vector3d& b : model->body_points()) {
        points.push_back(model->mesh_from_body() * b);
      }
      block.convex_parts.push_back(std::move(points));
    } catch (const std::invalid_argument& error) {
      throw InputError(error.what());
    }
  }
  return block;
}

BlockStructure StructureFromPlan(const planning::Plan& plan, const stones::StoneLibrary& library,
                                 const std::string& source) {
  if (plan.placements.empty()) throw InputError(source + ": no placements");
  BlockStructure structure;
  structure.ground = true;
  structure.ground_friction = plan.parameters.friction;
  for (size_t k = 0; k < plan.placements.size(); ++k) {
    const planning::Placement& placement = plan.placements[k];
    const std::string where =
        source + ": placement " + std::to_string(k) + " (stone " + Quoted(placement.stone_id) + ")";
    if (placement.settled_pose.matrix() == Eigen::Matrix4d::Identity() &&
        placement.pose.matrix() != Eigen::Matrix4d::Identity()) {
      throw InputError(where + " has no settled pose");
    }
    const stones::Stone* stone = nullptr;
    try {
      stone = &library.Get(placement.stone_id);
    } catch (const InputError& error) {
      throw InputError(where + ": " + error.what());
    }
    if (stone->status == stones::StoneStatus::kRefused) {
      throw InputError(where + ": the library refused it (" + stone->refusal + ")");
    }
    double friction = stone->friction;
    for (const planning::PlanStone& record : plan.stones) {
      if (record.id == stone->id) friction = record.friction;
    }
    RigidBlock block;
    try {
      block = RigidBlockFromStone(*stone, placement.settled_pose, friction,
                                  plan.parameters.collision_margin);
    } catch (const InputError& error) {
      throw InputError(where + ": " + error.what());
    }
    structure.blocks.push_back(std::move(block));
  }
  return structure;
}

std::vector<ContactInterface> FindContactInterfaces(const BlockStructure& structure,
                                                    const EquilibriumOptions& options) {
  CheckStructure(structure, options);
  std::vector<WorldPart> parts;
  for (size_t b = 0; b < structure.blocks.size(); ++b) {
    for (size_t k = 0; k < structure.blocks[b].convex_parts.size(); ++k) {
      parts.push_back(MakeWorldPart(structure.blocks[b], static_cast<int>(b), k));
    }
  }
  std::vector<ContactInterface> interfaces;
  // With the ground first, then pairs, each in block order: a fixed order.
  if (structure.ground) {
    for (const WorldPart& part : parts) {
      if (structure.blocks[static_cast<size_t>(part.block)].fixed) continue;
      ContactInterface contact;
      if (GroundContact(part, structure, options, &contact)) interfaces.push_back(contact);
    }
  }
  for (size_t i = 0; i < parts.size(); ++i) {
    for (size_t j = i + 1; j < parts.size(); ++j) {
      const WorldPart& p = parts[i];
      const WorldPart& q = parts[j];
      if (p.block == q.block) continue;
      const RigidBlock& a = structure.blocks[static_cast<size_t>(p.block)];
      const RigidBlock& b = structure.blocks[static_cast<size_t>(q.block)];
      if (a.fixed && b.fixed) continue;
      Eigen::AlignedBox3d grown = p.bounds;
      grown.min().array() -= options.gap_tolerance;
      grown.max().array() += options.gap_tolerance;
      if (!grown.intersects(q.bounds)) continue;
      const double depth = std::max(VertexPenetration(p, q), VertexPenetration(q, p));
      if (depth > options.max_penetration) {
        throw InputError("blocks " + Quoted(a.name) + " and " + Quoted(b.name) +
                         " interpenetrate by " + Millimetres(depth) + " (more than " +
                         Millimetres(options.max_penetration) + ")");
      }
      ContactInterface contact;
      if (PartContact(p, q, structure, options, &contact)) interfaces.push_back(contact);
    }
  }
  FillComMargins(structure, interfaces);
  return interfaces;
}

EquilibriumResult AnalyzeEquilibrium(const BlockStructure& structure,
                                     const EquilibriumOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  EquilibriumResult result;
  result.interfaces = FindContactInterfaces(structure, options);
  const auto& interfaces = result.interfaces;
  const auto load_sets = LoadSets(structure, interfaces);

  std::vector<int> mobile;
  for (size_t b = 0; b < structure.blocks.size(); ++b) {
    if (!structure.blocks[b].fixed) mobile.push_back(static_cast<int>(b));
  }
  // Per block: its supports (interfaces to blocks outside its load set, or
  // the ground), their smallest margin.
  for (size_t b = 0; b < structure.blocks.size(); ++b) {
    BlockEquilibrium entry;
    entry.block = static_cast<int>(b);
    entry.min_com_margin = kNaN;
    entry.level_load_factor = kNaN;
    const auto& set = load_sets[b];
    for (size_t i = 0; i < interfaces.size(); ++i) {
      const ContactInterface& c = interfaces[i];
      const bool upper_in = std::find(set.begin(), set.end(), c.upper) != set.end();
      const bool lower_in =
          c.lower != kGroundBlock && std::find(set.begin(), set.end(), c.lower) != set.end();
      // Only the block's own supports: the interfaces it rests on.
      if (c.upper != static_cast<int>(b) || lower_in || !upper_in) continue;
      entry.supports.push_back(static_cast<int>(i));
      if (!std::isnan(c.com_margin) &&
          (std::isnan(entry.min_com_margin) || c.com_margin < entry.min_com_margin)) {
        entry.min_com_margin = c.com_margin;
      }
    }
    if (entry.supports.size() >= 2) {
      const double combined = CombinedComMargin(structure, set, interfaces, entry.supports);
      if (!std::isnan(combined)) entry.min_com_margin = combined;
    }
    result.blocks.push_back(entry);
  }

  EquilibriumLp lp(structure, interfaces, mobile, options, false);
  result.lp_rows = lp.rows();
  result.lp_columns = lp.columns();
  result.lp_status = lp.SolveFeasibility(&result.feasible);

  // Each level: the block with what rests on it, every other block fixed.
  const bool levels = options.level_load_factors || !result.feasible;
  for (BlockEquilibrium& entry : result.blocks) {
    entry.holds = result.feasible;  // fixing the others only helps
    if (structure.blocks[static_cast<size_t>(entry.block)].fixed || !levels) continue;
    std::vector<int> set;
    for (int b : load_sets[static_cast<size_t>(entry.block)]) {
      if (!structure.blocks[static_cast<size_t>(b)].fixed) set.push_back(b);
    }
    if (options.level_load_factors) {
      entry.level_load_factor = MinLoadFactor(structure, interfaces, set, options, &entry.holds);
    } else {
      EquilibriumLp level(structure, interfaces, set, options, false);
      level.SolveFeasibility(&entry.holds);
    }
  }

  if (result.feasible) {
    std::vector<double> values;
    result.min_load_factor = std::numeric_limits<double>::infinity();
    for (int k = 0; k < options.load_directions; ++k) {
      DirectionalLoadFactor entry;
      entry.direction = LoadDirection(k, options.load_directions, &entry.azimuth);
      entry.lp_status = lp.SolveLoadFactor(entry.direction, &entry.load_factor);
      if (entry.load_factor >= options.max_load_factor * (1.0 - 1e-9)) {
        entry.lp_status += " (at the search limit)";
      }
      values.push_back(entry.load_factor);
      if (entry.load_factor < result.min_load_factor) {
        result.min_load_factor = entry.load_factor;
        result.min_load_direction = entry.direction;
        result.min_load_azimuth = entry.azimuth;
      }
      result.load_factors.push_back(entry);
    }
    std::sort(values.begin(), values.end());
    const size_t n = values.size();
    result.median_load_factor =
        n % 2 == 1 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
    result.tilt_angle = std::atan(result.min_load_factor);
  } else {
    for (int k = 0; k < options.load_directions; ++k) {
      DirectionalLoadFactor entry;
      entry.direction = LoadDirection(k, options.load_directions, &entry.azimuth);
      entry.load_factor = 0.0;
      entry.lp_status = "not in equilibrium";
      result.load_factors.push_back(entry);
    }
    // The highest block that cannot be held with everything else fixed.
    double highest = -std::numeric_limits<double>::infinity();
    for (const BlockEquilibrium& entry : result.blocks) {
      const RigidBlock& block = structure.blocks[static_cast<size_t>(entry.block)];
      if (block.fixed || entry.holds) continue;
      const double z = WorldCom(block).z();
      if (z > highest) highest = z, result.failing_block = entry.block;
    }
    if (result.failing_block < 0) {
      // Only the whole fails: the block with the largest force residual.
      EquilibriumLp slack(structure, interfaces, mobile, options, true);
      const std::vector<double> residual = slack.Residuals();
      const auto worst = std::max_element(residual.begin(), residual.end());
      result.failing_block = mobile[static_cast<size_t>(worst - residual.begin())];
    }
    // Its weakest support: the smallest centre-of-mass margin (an interface
    // without one only when none has one).
    const BlockEquilibrium& failing = result.blocks[static_cast<size_t>(result.failing_block)];
    double weakest = std::numeric_limits<double>::infinity();
    for (int i : failing.supports) {
      const double margin = interfaces[static_cast<size_t>(i)].com_margin;
      const double rank = std::isnan(margin) ? std::numeric_limits<double>::max() : margin;
      if (result.failing_interface < 0 || rank < weakest) {
        weakest = rank;
        result.failing_interface = i;
      }
    }
    result.failure =
        FailureText(structure, interfaces, result.failing_block, result.failing_interface,
                    load_sets[static_cast<size_t>(result.failing_block)].size());
  }
  result.solve_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

nlohmann::json EquilibriumToJson(const EquilibriumResult& result, const BlockStructure& structure) {
  auto number = [](double value) -> nlohmann::json {
    if (std::isnan(value)) return nullptr;
    return value;
  };
  auto vector = [](const Eigen::Vector3d& v) {
    return nlohmann::json::array({v.x(), v.y(), v.z()});
  };
  auto name = [&](int block) -> std::string {
    return block == kGroundBlock ? "ground" : structure.blocks[static_cast<size_t>(block)].name;
  };
  nlohmann::json interfaces = nlohmann::json::array();
  for (const ContactInterface& c : result.interfaces) {
    nlohmann::json polygon = nlohmann::json::array();
    for (const auto& v : c.polygon) polygon.push_back(vector(v));
    interfaces.push_back({{"lower", name(c.lower)},
                          {"upper", name(c.upper)},
                          {"normal", vector(c.normal)},
                          {"polygon", polygon},
                          {"area", c.area},
                          {"centroid", vector(c.centroid)},
                          {"gap", c.gap},
                          {"friction", c.friction},
                          {"com_margin", number(c.com_margin)}});
  }
  nlohmann::json blocks = nlohmann::json::array();
  for (const BlockEquilibrium& b : result.blocks) {
    blocks.push_back({{"block", name(b.block)},
                      {"supports", b.supports},
                      {"min_com_margin", number(b.min_com_margin)},
                      {"holds", b.holds},
                      {"level_load_factor", number(b.level_load_factor)}});
  }
  nlohmann::json directions = nlohmann::json::array();
  for (const DirectionalLoadFactor& d : result.load_factors) {
    directions.push_back({{"azimuth", d.azimuth},
                          {"direction", vector(d.direction)},
                          {"load_factor", d.load_factor},
                          {"lp_status", d.lp_status}});
  }
  nlohmann::json json = {{"feasible", result.feasible},
                         {"lp_status", result.lp_status},
                         {"interfaces", interfaces},
                         {"blocks", blocks},
                         {"load_factors", directions},
                         {"min_load_factor", result.min_load_factor},
                         {"median_load_factor", result.median_load_factor},
                         {"min_load_azimuth", result.min_load_azimuth},
                         {"tilt_angle", result.tilt_angle},
                         {"lp_rows", result.lp_rows},
                         {"lp_columns", result.lp_columns},
                         {"solve_time_s", result.solve_time_s}};
  if (!result.feasible) {
    json["failing_block"] = result.failing_block < 0 ? nlohmann::json(nullptr)
                                                     : nlohmann::json(name(result.failing_block));
    json["failing_interface"] = result.failing_interface;
    json["failure"] = result.failure;
  }
  return json;
}

}  // namespace cairn::analysis
