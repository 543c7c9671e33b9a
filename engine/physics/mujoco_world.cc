// MuJoCo 2.2 behind RigidWorld (see mujoco_world.h for what differs from
// Bullet). MuJoCo's headers stay in this file.
#include "engine/physics/mujoco_world.h"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <map>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

#include "engine/geometry/convex_hull.h"

namespace cairn::physics {

namespace {

// ------------------------------------------------------------ settings ----
// Chosen by measurement on the textbook cases (tests/physics/engines_test.cc)
// and a planned 4-stone tower of scanned stones; docs/stability.md has the
// table. "Sink" is how far a resting 1 kg box stone sits below its rest
// height, "creep" how far it moves in 3 s on a fixed 15° incline (μ = 0.6),
// "stack" how far the worst of 4 stacked box stones moves in 3 s.

// MuJoCo integrates one Step of options.time_step in substeps no longer than
// this. MuJoCo keeps a contact's time constant >= 2 substeps, so the substep
// bounds how stiff contacts can be. Measured at 1/240, 1/480, 1/720, 1/1000,
// 1/2000 s: sink 3.8, 1.0, 0.4, 0.15, 0.05 µm; stack 38, 10, 4, 1.5, 0.5 µm;
// the tower costs 0.07, 0.13, 0.20, 0.33, 0.59 s per 3 s. 1/480 s (two
// substeps of Bullet's 1/240 s) keeps all of it 50× inside the judge's
// 0.5 mm at about twice Bullet's cost.
constexpr double kMaxSubstep = 1.0 / 480.0;
// Contact time constant in substeps (solref[0] = this × substep): how fast a
// contact's spring-damper pulls a penetration back. Measured at 2, 3, 5, 10:
// sink 0.4, 1.0, 2.7, 10.6 µm, stack 4, 10, 27, 106 µm. 2 is the limit
// below which MuJoCo's semi-implicit integration of the contact goes
// unstable (MuJoCo clamps to it); 3 keeps a margin from it.
constexpr double kContactTimeConstantSubsteps = 3.0;
// Critical damping: a stone landing on a stone should not bounce (stones'
// restitution is ~0, which MuJoCo cannot set per contact), and more damping
// only slows settling. A box dropped 1 cm is at rest after 0.11 s.
constexpr double kContactDampingRatio = 1.0;
// Impedance (the share of a constraint MuJoCo enforces, the rest is
// softness), equal at every penetration depth (dmin = dmax): measured at
// 0.9 (MuJoCo's default), 0.95, 0.99, 0.995: sink 9.6, 4.8, 1.0, 0.5 µm,
// stack 96, 48, 10, 5 µm. Past 0.99 the gain is small.
constexpr double kImpedance = 0.99;
constexpr double kImpedanceWidth = 0.001;   // m; irrelevant when dmin = dmax
constexpr double kImpedanceMidpoint = 0.5;  // MuJoCo's default shape
constexpr double kImpedancePower = 2.0;     // MuJoCo's default shape
// Elliptic friction cones are Coulomb's circular cone; MuJoCo's pyramidal
// cone (4 facets for condim 3) limits friction to between μ/√2 and μ
// depending on the direction of sliding.
constexpr int kCone = mjCONE_ELLIPTIC;
// Friction impedance relative to the normal one (elliptic cones only).
// MuJoCo's friction is soft: a loaded contact slips at a small steady
// speed. Measured at 1, 10, 100: creep 60, 6, 1.1 µm, at the same cost and
// the same sliding on 40° (within 0.2% of Coulomb).
constexpr double kImpratio = 100.0;
// MuJoCo's noslip post-solver (friction without softness): off. 5
// iterations cut the creep at impratio 10 from 6 to 0.9 µm for 25% more
// time; impratio 100 does as well for nothing.
constexpr int kNoslipIterations = 0;
// Newton converges in a handful of iterations on a stack; 100 is a cap.
constexpr int kSolverIterations = 100;
// Newton's relative tolerance: results were the same at 1e-6, 1e-8 and
// 1e-10 (quadratic convergence), and so was the time; 1e-10 costs nothing.
constexpr double kSolverTolerance = 1e-10;
// A point of one polytope inside another presses on the face it is least
// inside; faces within this distance (m) of that count as tied, and the one
// closest to the pair's separating direction wins. Larger than the ~µm a
// resting contact sinks, so the corner of a box on an equal box (lying on
// the lower box's side plane too) presses on the top face, and well below
// the size of any face.
constexpr double kFaceTieTolerance = 2e-4;
// Contacts reach this far (m) beyond the inflated shapes (a contact's
// distance is reported this much smaller). Bodies placed exactly touching
// (a pose settled elsewhere, equal boxes stacked by hand) then touch at
// every corner from the first step, not only at the corners that rounding
// puts a hair inside: two 40-gon prisms stacked so started on one ground
// contact and dropped 90 µm. Far below any physical gap and MuJoCo's ~1 µm
// resting penetration.
constexpr double kTouchTolerance = 1e-9;
// Initial contact buffer, contacts per body: a stone in a tower has ~10–20
// (two interfaces); the buffer doubles when full. MuJoCo 2.2 allocates a
// dense rows² matrix per world, so this is kept small (8 stones: ~3 MB).
constexpr int kContactsPerBody = 24;
// Condim 3 (normal + 2 friction directions) in an elliptic cone: 3 rows.
constexpr int kRowsPerContact = 3;

// A marker in each MuJoCo geom's user data saying that this module's hull
// data describes it, so the collision functions installed below leave other
// models' geoms to MuJoCo's own functions. 16: issue 16.
constexpr double kCairnGeomMarker = 16.0e6 + 0.1616;
constexpr int kUserFieldsPerGeom = 2;  // marker, index of the hull numeric
// MuJoCo 2.2's largest numeric field (values).
constexpr size_t kNumericChunk = 500;

// ----------------------------------------------------- collision data ----

// Hull data of one convex part, stored in an mjModel numeric field so that
// the (global) collision functions find it from the model alone, in the
// frame of the geom's body:
// [inflation radius, vertex count, plane count, edge count, aabb lo (3),
//  aabb hi (3), vertices (3 each), planes (n, d: n·x <= d inside; 4 each),
//  edges (two vertex indices each)].
constexpr int kHullHeader = 10;

// A convex polytope, inflated by `radius`, placed in the world.
struct ConvexView {
  const double* vertices = nullptr;
  int vertex_count = 0;
  const double* planes = nullptr;
  int plane_count = 0;
  const double* edges = nullptr;
  int edge_count = 0;
  const double* lo = nullptr;  // local bounding box of the vertices
  const double* hi = nullptr;
  double radius = 0.0;               // the shape is the polytope inflated by this (m)
  const double* rotation = nullptr;  // world from local, row-major 3×3
  const double* position = nullptr;  // world origin of the local frame
  double box_data[8 * 3 + 6 * 4 + 6];
};

// A box's 12 edges as vertex index pairs (vertex i has coordinate k positive
// when bit k of i is set).
constexpr double kBoxEdges[24] = {0, 1, 2, 3, 4, 5, 6, 7, 0, 2, 1, 3,
                                  4, 6, 5, 7, 0, 4, 1, 5, 2, 6, 3, 7};

// The numeric layout above for one part, from its `points` (body frame).
// The hull's structure (which points are corners, which triangles and
// edges) comes from geometry::ComputeConvexHull, but its output vertices are
// rounded to Bullet's integer grid (up to 1.6e-5 m on a 20 cm box, more
// than a resting contact sinks), so each corner is mapped back to its input
// point and every face plane is computed from those in double precision.
// Coplanar triangles make one face; an edge is a triangle side between two
// different faces.
std::vector<double> HullData(const std::vector<Eigen::Vector3d>& points, double radius) {
  const geometry::TriangleMesh hull = geometry::ComputeConvexHull(points);
  if (hull.empty()) {
    throw std::invalid_argument("physics::MujocoWorld: a collision part spans no volume");
  }
  double scale = 0.0;
  for (const Eigen::Vector3d& p : points) scale = std::max(scale, p.cwiseAbs().maxCoeff());
  // Planes from exact input points agree to rounding (~1e-16 relative).
  const double same_plane = 1e-12 * std::max(scale, 1.0);
  std::vector<int> input_of(hull.vertices.size());
  for (size_t v = 0; v < hull.vertices.size(); ++v) {
    double nearest = std::numeric_limits<double>::infinity();
    for (size_t i = 0; i < points.size(); ++i) {
      const double d2 = (points[i] - hull.vertices[v]).squaredNorm();
      if (d2 < nearest) {
        nearest = d2;
        input_of[v] = static_cast<int>(i);
      }
    }
  }
  // Corners: the input points that are hull vertices, in input order.
  std::vector<int> corner_of_input(points.size(), -1);
  for (int i : input_of) corner_of_input[static_cast<size_t>(i)] = 0;
  std::vector<Eigen::Vector3d> corners;
  for (size_t i = 0; i < points.size(); ++i) {
    if (corner_of_input[i] == 0) {
      corner_of_input[i] = static_cast<int>(corners.size());
      corners.push_back(points[i]);
    }
  }
  std::vector<Eigen::Vector4d> faces;
  std::vector<int> face_of_triangle;
  for (const Eigen::Vector3i& t : hull.faces) {
    const Eigen::Vector3d& a = points[static_cast<size_t>(input_of[static_cast<size_t>(t[0])])];
    const Eigen::Vector3d& b = points[static_cast<size_t>(input_of[static_cast<size_t>(t[1])])];
    const Eigen::Vector3d& c = points[static_cast<size_t>(input_of[static_cast<size_t>(t[2])])];
    Eigen::Vector3d normal = (b - a).cross(c - a);
    if (!(normal.norm() > 0.0)) {
      face_of_triangle.push_back(-1);
      continue;
    }
    normal.normalize();  // outward: the hull's triangles wind outward
    double offset = -std::numeric_limits<double>::infinity();  // supporting: all points inside
    for (const Eigen::Vector3d& p : points) offset = std::max(offset, normal.dot(p));
    int face = -1;
    for (size_t f = 0; f < faces.size() && face < 0; ++f) {
      if ((faces[f].head<3>() - normal).norm() < 1e-9 &&
          std::abs(faces[f][3] - offset) < same_plane) {
        face = static_cast<int>(f);
      }
    }
    if (face < 0) {
      face = static_cast<int>(faces.size());
      faces.emplace_back(normal.x(), normal.y(), normal.z(), offset);
    }
    face_of_triangle.push_back(face);
  }
  std::map<std::pair<int, int>, std::vector<int>> faces_of_side;
  for (size_t t = 0; t < hull.faces.size(); ++t) {
    for (int k = 0; k < 3; ++k) {
      int a = corner_of_input[static_cast<size_t>(input_of[static_cast<size_t>(hull.faces[t][k])])];
      int b = corner_of_input[static_cast<size_t>(
          input_of[static_cast<size_t>(hull.faces[t][(k + 1) % 3])])];
      if (a > b) std::swap(a, b);
      faces_of_side[{a, b}].push_back(face_of_triangle[t]);
    }
  }
  std::vector<std::pair<int, int>> edges;
  for (const auto& [side, sharing] : faces_of_side) {
    if (side.first == side.second) continue;
    bool crease = false;
    for (int f : sharing) crease = crease || f != sharing.front();
    if (crease) edges.push_back(side);
  }
  Eigen::Vector3d lo = corners.front();
  Eigen::Vector3d hi = corners.front();
  for (const Eigen::Vector3d& p : corners) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  std::vector<double> data = {radius,
                              static_cast<double>(corners.size()),
                              static_cast<double>(faces.size()),
                              static_cast<double>(edges.size()),
                              lo.x(),
                              lo.y(),
                              lo.z(),
                              hi.x(),
                              hi.y(),
                              hi.z()};
  for (const Eigen::Vector3d& p : corners) data.insert(data.end(), {p.x(), p.y(), p.z()});
  for (const Eigen::Vector4d& f : faces) data.insert(data.end(), {f[0], f[1], f[2], f[3]});
  for (const auto& [a, b] : edges) {
    data.insert(data.end(), {static_cast<double>(a), static_cast<double>(b)});
  }
  return data;
}

bool IsCairnGeom(const mjModel* m, int g) {
  return m->nuser_geom == kUserFieldsPerGeom &&
         m->geom_user[kUserFieldsPerGeom * g] == kCairnGeomMarker;
}

// The hull of a mesh geom made by this module (its body's frame).
void MeshView(const mjModel* m, const mjData* d, int g, ConvexView* view) {
  const int numeric = static_cast<int>(m->geom_user[kUserFieldsPerGeom * g + 1]);
  const double* data = m->numeric_data + m->numeric_adr[numeric];
  view->radius = data[0];
  view->vertex_count = static_cast<int>(data[1]);
  view->plane_count = static_cast<int>(data[2]);
  view->edge_count = static_cast<int>(data[3]);
  view->lo = data + 4;
  view->hi = data + 7;
  view->vertices = data + kHullHeader;
  view->planes = view->vertices + 3 * view->vertex_count;
  view->edges = view->planes + 4 * view->plane_count;
  const int body = m->geom_bodyid[g];
  view->rotation = d->xmat + 9 * body;
  view->position = d->xpos + 3 * body;
}

// A box geom as a polytope in its own frame, exact (no inflation: Bullet's
// boxes keep their margin inside).
void BoxView(const mjModel* m, const mjData* d, int g, ConvexView* view) {
  const double* half = m->geom_size + 3 * g;
  double* vertices = view->box_data;
  for (int i = 0; i < 8; ++i) {
    for (int k = 0; k < 3; ++k) vertices[3 * i + k] = (i & (1 << k) ? 1 : -1) * half[k];
  }
  double* planes = vertices + 24;
  for (int axis = 0; axis < 3; ++axis) {
    for (int side = 0; side < 2; ++side) {
      double* plane = planes + 4 * (2 * axis + side);
      plane[0] = plane[1] = plane[2] = 0.0;
      plane[axis] = side ? 1.0 : -1.0;
      plane[3] = half[axis];
    }
  }
  double* bounds = planes + 24;
  for (int k = 0; k < 3; ++k) {
    bounds[k] = -half[k];
    bounds[3 + k] = half[k];
  }
  view->vertices = vertices;
  view->vertex_count = 8;
  view->planes = planes;
  view->plane_count = 6;
  view->edges = kBoxEdges;
  view->edge_count = 12;
  view->lo = bounds;
  view->hi = bounds + 3;
  view->radius = 0.0;
  view->rotation = d->geom_xmat + 9 * g;
  view->position = d->geom_xpos + 3 * g;
}

// One contact: distance between the inflated shapes (negative: overlap),
// midpoint, normal from geom1 towards geom2 (MuJoCo's convention).
struct Candidate {
  double dist;
  double pos[3];
  double normal[3];
};

// `local` of a world point in `view`'s frame.
void ToLocal(const ConvexView& view, const double world[3], double local[3]) {
  const double dx[3] = {world[0] - view.position[0], world[1] - view.position[1],
                        world[2] - view.position[2]};
  const double* r = view.rotation;
  for (int c = 0; c < 3; ++c) local[c] = r[c] * dx[0] + r[3 + c] * dx[1] + r[6 + c] * dx[2];
}

void ToWorld(const ConvexView& view, const double local[3], double world[3]) {
  const double* r = view.rotation;
  for (int k = 0; k < 3; ++k) {
    world[k] =
        r[3 * k] * local[0] + r[3 * k + 1] * local[1] + r[3 * k + 2] * local[2] + view.position[k];
  }
}

// Writes at most mjMAXCONPAIR of `candidates` to `con`: all of them, or the
// deepest and then, each time, the one farthest from those chosen (the
// outline of the patch is what holds a body up).
int EmitContacts(const std::vector<Candidate>& candidates, mjContact* con) {
  const int count = static_cast<int>(candidates.size());
  thread_local std::vector<int> chosen;
  chosen.clear();
  if (count <= mjMAXCONPAIR) {
    for (int i = 0; i < count; ++i) chosen.push_back(i);
  } else {
    int deepest = 0;
    for (int i = 1; i < count; ++i) {
      if (candidates[i].dist < candidates[deepest].dist) deepest = i;
    }
    thread_local std::vector<double> gap;
    gap.assign(static_cast<size_t>(count), std::numeric_limits<double>::infinity());
    int next = deepest;
    while (static_cast<int>(chosen.size()) < mjMAXCONPAIR) {
      chosen.push_back(next);
      double farthest = -1.0;
      for (int i = 0; i < count; ++i) {
        double d2 = 0.0;
        for (int r = 0; r < 3; ++r) {
          const double e = candidates[i].pos[r] - candidates[next].pos[r];
          d2 += e * e;
        }
        gap[i] = std::min(gap[i], d2);
        if (gap[i] > farthest) {
          farthest = gap[i];
          next = i;
        }
      }
      if (farthest <= 0.0) break;
    }
  }
  for (size_t k = 0; k < chosen.size(); ++k) {
    const Candidate& c = candidates[chosen[k]];
    mjContact& out = con[k];
    out.dist = c.dist;
    mju_copy3(out.pos, c.pos);
    mju_copy3(out.frame, c.normal);
    mju_zero3(out.frame + 3);
  }
  return static_cast<int>(chosen.size());
}

// The largest n·p − d over `b`'s faces: a local point's signed distance from
// the polytope, exact inside and near a face, a lower bound near an edge.
// Stops as soon as it exceeds `stop` (the point is then farther out), trying
// face `first` first.
double PolytopeDistance(const ConvexView& b, const double p[3], double stop, int first) {
  const double* f = b.planes + 4 * first;
  double best = f[0] * p[0] + f[1] * p[1] + f[2] * p[2] - f[3];
  for (int j = 0; j < b.plane_count && best <= stop; ++j) {
    const double* plane = b.planes + 4 * j;
    best = std::max(best, plane[0] * p[0] + plane[1] * p[1] + plane[2] * p[2] - plane[3]);
  }
  return best;
}

// The face of `b` a local point `p` inside it presses on: the face it is
// least inside (the shortest way out), or, among faces within
// kFaceTieTolerance of that, the one whose normal is closest to `toward`
// (the pair's separating direction in b's frame). Without the tie rule the
// corner of a box standing on an equal box, which lies on the lower box's
// side plane too, would push sideways. Sets `s` to n·p − d of the face.
int PressedFace(const ConvexView& b, const double p[3], const double toward[3], double* s) {
  const double out = PolytopeDistance(b, p, std::numeric_limits<double>::infinity(), 0);
  int face = -1;
  double alignment = -std::numeric_limits<double>::infinity();
  for (int j = 0; j < b.plane_count; ++j) {
    const double* plane = b.planes + 4 * j;
    const double sj = plane[0] * p[0] + plane[1] * p[1] + plane[2] * p[2] - plane[3];
    if (sj < out - kFaceTieTolerance) continue;
    const double a = plane[0] * toward[0] + plane[1] * toward[1] + plane[2] * toward[2];
    if (a > alignment) {
      alignment = a;
      face = j;
      *s = sj;
    }
  }
  return face;
}

// The face of `b` whose normal is closest to local direction `dir`.
int FacingFace(const ConvexView& b, const double dir[3]) {
  int face = 0;
  double best = -std::numeric_limits<double>::infinity();
  for (int j = 0; j < b.plane_count; ++j) {
    const double* plane = b.planes + 4 * j;
    const double a = plane[0] * dir[0] + plane[1] * dir[1] + plane[2] * dir[2];
    if (a > best) {
      best = a;
      face = j;
    }
  }
  return face;
}

bool OutsideBox(const ConvexView& b, const double p[3], double reach) {
  for (int c = 0; c < 3; ++c) {
    if (p[c] < b.lo[c] - reach || p[c] > b.hi[c] + reach) return true;
  }
  return false;
}

// `a`'s vertices in the world and in `b`'s frame.
struct Placed {
  std::vector<double> world;
  std::vector<double> in_other;
};

void Place(const ConvexView& a, const ConvexView& b, Placed* placed) {
  placed->world.resize(3 * static_cast<size_t>(a.vertex_count));
  placed->in_other.resize(3 * static_cast<size_t>(a.vertex_count));
  for (int i = 0; i < a.vertex_count; ++i) {
    ToWorld(a, a.vertices + 3 * i, placed->world.data() + 3 * i);
    ToLocal(b, placed->world.data() + 3 * i, placed->in_other.data() + 3 * i);
  }
}

// Along `b`'s face `face`, the least n·p − d of `a`'s vertices: how far the
// polytopes are apart along that normal (negative: overlap depth), or, once
// it is known to be at most `beat`, any value at most `beat`.
double Separation(const ConvexView& b, const Placed& a_placed, int a_vertices, int face,
                  double beat) {
  const double* plane = b.planes + 4 * face;
  double sep = std::numeric_limits<double>::infinity();
  for (int i = 0; i < a_vertices && sep > beat; ++i) {
    const double* p = a_placed.in_other.data() + 3 * i;
    sep = std::min(sep, plane[0] * p[0] + plane[1] * p[1] + plane[2] * p[2] - plane[3]);
  }
  return sep;
}

// The face of `b` along whose normal `a` overlaps it least (SAT over b's
// face normals), starting from face `first`; sets `best` and `best_face`
// when it beats `best`.
void LeastOverlapFace(const ConvexView& b, const Placed& a_placed, int a_vertices, int first,
                      double* best, int* best_face) {
  auto consider = [&](int j) {
    const double sep = Separation(b, a_placed, a_vertices, j, *best);
    if (sep > *best) {
      *best = sep;
      *best_face = j;
    }
  };
  consider(first);
  for (int j = 0; j < b.plane_count; ++j) {
    if (j != first) consider(j);
  }
}

// A point of `a` inside `b` (inflated by both radii): a vertex, or an end of
// the piece of an edge inside; `probe` (b's frame) decides which face of b it
// presses on: the point itself, or the middle of its edge piece.
struct OverlapPoint {
  double world[3];
  double local[3];
  double probe[3];
};

// Every vertex of `a` inside `b` inflated by both radii, and both ends of
// every piece of an edge of `a` inside it (where an edge crosses a face or
// another edge). Together with the same from `b` onto `a` these are the
// corners of the region where the inflated polytopes overlap: a face on a
// face gets its patch's outline, which is what holds a body up or lets it
// tip. `facing` is b's face towards a, tested first (it rejects most of a).
void OverlapPoints(const ConvexView& a, const ConvexView& b, const Placed& placed, int facing,
                   std::vector<OverlapPoint>* out) {
  const double reach = a.radius + b.radius;
  const double limit = reach + kTouchTolerance;
  const double* front = b.planes + 4 * facing;
  thread_local std::vector<double> front_s;  // n·p − d − limit of the facing face
  front_s.resize(static_cast<size_t>(a.vertex_count));
  for (int i = 0; i < a.vertex_count; ++i) {
    const double* p = placed.in_other.data() + 3 * i;
    front_s[i] = front[0] * p[0] + front[1] * p[1] + front[2] * p[2] - front[3] - limit;
    if (front_s[i] > 0.0 || OutsideBox(b, p, reach)) continue;
    if (PolytopeDistance(b, p, limit, facing) > limit) continue;
    OverlapPoint o;
    mju_copy3(o.world, placed.world.data() + 3 * i);
    mju_copy3(o.local, p);
    mju_copy3(o.probe, p);
    out->push_back(o);
  }
  for (int e = 0; e < a.edge_count; ++e) {
    const int i0 = static_cast<int>(a.edges[2 * e]);
    const int i1 = static_cast<int>(a.edges[2 * e + 1]);
    if (front_s[i0] > 0.0 && front_s[i1] > 0.0) continue;  // beyond b's facing face
    const double* p0 = placed.in_other.data() + 3 * i0;
    const double* p1 = placed.in_other.data() + 3 * i1;
    bool apart = false;  // the edge's bounding box misses b's
    for (int c = 0; c < 3 && !apart; ++c) {
      apart = std::max(p0[c], p1[c]) < b.lo[c] - reach || std::min(p0[c], p1[c]) > b.hi[c] + reach;
    }
    if (apart) continue;
    // Clip p0 + t (p1 − p0), t in [0, 1], to every inflated face plane.
    const double dir[3] = {p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]};
    double enter = 0.0;
    double leave = 1.0;
    for (int j = 0; j < b.plane_count && enter <= leave; ++j) {
      const double* plane = b.planes + 4 * j;
      const double start =
          plane[0] * p0[0] + plane[1] * p0[1] + plane[2] * p0[2] - plane[3] - limit;
      const double rate = plane[0] * dir[0] + plane[1] * dir[1] + plane[2] * dir[2];
      if (rate == 0.0) {
        if (start > 0.0) leave = -1.0;  // parallel and outside
      } else if (rate > 0.0) {
        leave = std::min(leave, -start / rate);
      } else {
        enter = std::max(enter, -start / rate);
      }
    }
    if (!(enter < leave)) continue;
    const double middle = 0.5 * (enter + leave);
    const double probe[3] = {p0[0] + middle * dir[0], p0[1] + middle * dir[1],
                             p0[2] + middle * dir[2]};
    const double* w0 = placed.world.data() + 3 * i0;
    const double* w1 = placed.world.data() + 3 * i1;
    for (double t : {enter, leave}) {
      if (t == 0.0 || t == 1.0) continue;  // a vertex, found above
      OverlapPoint o;
      for (int k = 0; k < 3; ++k) {
        o.world[k] = w0[k] + t * (w1[k] - w0[k]);
        o.local[k] = p0[k] + t * dir[k];
        o.probe[k] = probe[k];
      }
      out->push_back(o);
    }
  }
}

// MuJoCo's own functions for the pairs replaced below, for other models.
mjfCollision g_mujoco_plane_mesh = nullptr;
mjfCollision g_mujoco_plane_box = nullptr;
mjfCollision g_mujoco_box_box = nullptr;
mjfCollision g_mujoco_box_mesh = nullptr;
mjfCollision g_mujoco_mesh_mesh = nullptr;

thread_local std::vector<Candidate> t_candidates;

void View(const mjModel* m, const mjData* d, int g, ConvexView* view) {
  if (m->geom_type[g] == mjGEOM_BOX) {
    BoxView(m, d, g, view);
  } else {
    MeshView(m, d, g, view);
  }
}

// World direction of local vector `v` of `view`, and back.
void DirectionToWorld(const ConvexView& view, const double v[3], double w[3]) {
  const double* r = view.rotation;
  for (int k = 0; k < 3; ++k) w[k] = r[3 * k] * v[0] + r[3 * k + 1] * v[1] + r[3 * k + 2] * v[2];
}
void DirectionToLocal(const ConvexView& view, const double w[3], double v[3]) {
  const double* r = view.rotation;
  for (int c = 0; c < 3; ++c) v[c] = r[c] * w[0] + r[3 + c] * w[1] + r[6 + c] * w[2];
}

// Contacts for the overlap points of `a` in `b`: each at the face of b it
// presses on, with Bullet's margin model (both shapes inflated by their
// radius). `toward_a` (world) is the pair's separating direction from b to a.
void PointContacts(const ConvexView& a, const ConvexView& b, bool a_is_geom1,
                   const std::vector<OverlapPoint>& points, const double toward_a[3],
                   std::vector<Candidate>* out) {
  double toward_local[3];
  DirectionToLocal(b, toward_a, toward_local);
  const double sign = a_is_geom1 ? -1.0 : 1.0;  // MuJoCo's normal points geom1 → geom2
  for (const OverlapPoint& o : points) {
    double s_probe = 0.0;
    const int face = PressedFace(b, o.probe, toward_local, &s_probe);
    if (face < 0) continue;
    const double* plane = b.planes + 4 * face;
    const double s =
        plane[0] * o.local[0] + plane[1] * o.local[1] + plane[2] * o.local[2] - plane[3];
    Candidate c;
    c.dist = s - a.radius - b.radius - kTouchTolerance;
    if (!(c.dist < 0.0)) continue;
    double n[3];  // b's outward face normal, world: from b towards a
    DirectionToWorld(b, plane, n);
    // Midpoint of a's inflated surface (x − r_a n) and b's (x − (s − r_b) n).
    const double back = 0.5 * (a.radius + s - b.radius);
    for (int r = 0; r < 3; ++r) {
      c.pos[r] = o.world[r] - back * n[r];
      c.normal[r] = sign * n[r];
    }
    out->push_back(c);
  }
}

// Polytope–polytope (box or hull): the overlap region's corners both ways,
// each pressing on a face chosen with the pair's separating direction.
int CollidePolytopes(const mjModel* m, const mjData* d, mjContact* con, int g1, int g2) {
  ConvexView a;
  ConvexView b;
  View(m, d, g1, &a);
  View(m, d, g2, &b);
  const double reach = a.radius + b.radius;
  thread_local Placed a_placed;
  thread_local Placed b_placed;
  Place(a, b, &a_placed);
  Place(b, a, &b_placed);
  // Separating axis over both polytopes' face normals, starting from the
  // faces that face each other: when the pair is apart along one of them by
  // more than the inflation, nothing touches.
  const double centre_dir[3] = {a.position[0] - b.position[0], a.position[1] - b.position[1],
                                a.position[2] - b.position[2]};
  double dir_in_b[3];
  double dir_in_a[3];
  DirectionToLocal(b, centre_dir, dir_in_b);
  DirectionToLocal(a, centre_dir, dir_in_a);
  for (double& x : dir_in_a) x = -x;
  const int b_facing = FacingFace(b, dir_in_b);
  const int a_facing = FacingFace(a, dir_in_a);
  double best_b = -std::numeric_limits<double>::infinity();
  int face_b = -1;
  LeastOverlapFace(b, a_placed, a.vertex_count, b_facing, &best_b, &face_b);
  if (best_b > reach + kTouchTolerance) return 0;
  double best_a = best_b;  // only a face of a that beats b's counts
  int face_a = -1;
  LeastOverlapFace(a, b_placed, b.vertex_count, a_facing, &best_a, &face_a);
  if (best_a > reach + kTouchTolerance) return 0;
  double toward_a[3];  // world, from b towards a
  if (face_a < 0) {
    DirectionToWorld(b, b.planes + 4 * face_b, toward_a);
  } else {
    double n[3];
    DirectionToWorld(a, a.planes + 4 * face_a, n);
    for (int k = 0; k < 3; ++k) toward_a[k] = -n[k];
  }
  // The faces of each that face the other along that direction reject most
  // vertices and edges at once.
  double toward_in_b[3];
  double toward_in_a[3];
  DirectionToLocal(b, toward_a, toward_in_b);
  DirectionToLocal(a, toward_a, toward_in_a);
  for (double& x : toward_in_a) x = -x;
  thread_local std::vector<OverlapPoint> a_points;  // of a, inside b
  thread_local std::vector<OverlapPoint> b_points;
  a_points.clear();
  b_points.clear();
  OverlapPoints(a, b, a_placed, FacingFace(b, toward_in_b), &a_points);
  OverlapPoints(b, a, b_placed, FacingFace(a, toward_in_a), &b_points);
  std::vector<Candidate>& candidates = t_candidates;
  candidates.clear();
  const double toward_b[3] = {-toward_a[0], -toward_a[1], -toward_a[2]};
  PointContacts(a, b, true, a_points, toward_a, &candidates);
  PointContacts(b, a, false, b_points, toward_b, &candidates);
  return EmitContacts(candidates, con);
}

// Plane–polytope: every vertex closer to the plane than its inflation.
int CollidePlaneConvex(const mjModel* m, const mjData* d, mjContact* con, int g1, int g2) {
  ConvexView hull;
  View(m, d, g2, &hull);
  const double* plane_mat = d->geom_xmat + 9 * g1;
  const double normal[3] = {plane_mat[2], plane_mat[5], plane_mat[8]};
  const double* origin = d->geom_xpos + 3 * g1;
  std::vector<Candidate>& candidates = t_candidates;
  candidates.clear();
  for (int i = 0; i < hull.vertex_count; ++i) {
    double x[3];
    ToWorld(hull, hull.vertices + 3 * i, x);
    const double s = normal[0] * (x[0] - origin[0]) + normal[1] * (x[1] - origin[1]) +
                     normal[2] * (x[2] - origin[2]);
    Candidate c;
    c.dist = s - hull.radius - kTouchTolerance;
    if (!(c.dist < 0.0)) continue;
    const double back = 0.5 * (hull.radius + s);
    for (int r = 0; r < 3; ++r) {
      c.pos[r] = x[r] - back * normal[r];
      c.normal[r] = normal[r];  // plane (geom1) → the other (geom2)
    }
    candidates.push_back(c);
  }
  return EmitContacts(candidates, con);
}

int CollidePlaneMesh(const mjModel* m, const mjData* d, mjContact* con, int g1, int g2,
                     mjtNum margin) {
  if (!IsCairnGeom(m, g2)) return g_mujoco_plane_mesh(m, d, con, g1, g2, margin);
  return CollidePlaneConvex(m, d, con, g1, g2);
}

// Plane–box of this module's models too, so that boxes and hulls meet the
// ground by the same rule.
int CollidePlaneBox(const mjModel* m, const mjData* d, mjContact* con, int g1, int g2,
                    mjtNum margin) {
  if (!IsCairnGeom(m, g2)) return g_mujoco_plane_box(m, d, con, g1, g2, margin);
  return CollidePlaneConvex(m, d, con, g1, g2);
}

// Box–box of this module's models too: MuJoCo 2.2's box–box collider sent
// a stack of equal boxes (coincident edges) flying.
int CollideBoxBox(const mjModel* m, const mjData* d, mjContact* con, int g1, int g2,
                  mjtNum margin) {
  if (!IsCairnGeom(m, g1) || !IsCairnGeom(m, g2))
    return g_mujoco_box_box(m, d, con, g1, g2, margin);
  return CollidePolytopes(m, d, con, g1, g2);
}

int CollideBoxMesh(const mjModel* m, const mjData* d, mjContact* con, int g1, int g2,
                   mjtNum margin) {
  if (!IsCairnGeom(m, g2)) return g_mujoco_box_mesh(m, d, con, g1, g2, margin);
  return CollidePolytopes(m, d, con, g1, g2);
}

int CollideMeshMesh(const mjModel* m, const mjData* d, mjContact* con, int g1, int g2,
                    mjtNum margin) {
  if (!IsCairnGeom(m, g1) || !IsCairnGeom(m, g2)) {
    return g_mujoco_mesh_mesh(m, d, con, g1, g2, margin);
  }
  return CollidePolytopes(m, d, con, g1, g2);
}

void QuietWarning(const char*) {
  // MujocoWorld reads the warning counters in mjData itself; MuJoCo's default
  // handler would write MUJOCO_LOG.TXT into the working directory.
}

[[noreturn]] void FatalError(const char* message) {
  // MuJoCo cannot continue after an error; its default handler waits for
  // Enter and exits. Abort with the message instead.
  std::fprintf(stderr, "MuJoCo error: %s\n", message);
  std::abort();
}

// Installs the collision functions and handlers, once per process. The table
// is MuJoCo's documented extension point for near-phase collision.
void InstallMujocoHooks() {
  static std::once_flag once;
  std::call_once(once, [] {
    g_mujoco_plane_mesh = mjCOLLISIONFUNC[mjGEOM_PLANE][mjGEOM_MESH];
    g_mujoco_plane_box = mjCOLLISIONFUNC[mjGEOM_PLANE][mjGEOM_BOX];
    g_mujoco_box_box = mjCOLLISIONFUNC[mjGEOM_BOX][mjGEOM_BOX];
    g_mujoco_box_mesh = mjCOLLISIONFUNC[mjGEOM_BOX][mjGEOM_MESH];
    g_mujoco_mesh_mesh = mjCOLLISIONFUNC[mjGEOM_MESH][mjGEOM_MESH];
    mjCOLLISIONFUNC[mjGEOM_PLANE][mjGEOM_MESH] = CollidePlaneMesh;
    mjCOLLISIONFUNC[mjGEOM_PLANE][mjGEOM_BOX] = CollidePlaneBox;
    mjCOLLISIONFUNC[mjGEOM_BOX][mjGEOM_BOX] = CollideBoxBox;
    mjCOLLISIONFUNC[mjGEOM_BOX][mjGEOM_MESH] = CollideBoxMesh;
    mjCOLLISIONFUNC[mjGEOM_MESH][mjGEOM_MESH] = CollideMeshMesh;
    mju_user_warning = QuietWarning;
    mju_user_error = FatalError;
  });
}

// ------------------------------------------------------------- helpers ----

// Shortest text that parses back to the same double, independent of locale.
void AppendNumber(std::string* out, double value) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  out->append(buffer, result.ptr);
}

void AppendNumbers(std::string* out, const double* values, int count) {
  for (int i = 0; i < count; ++i) {
    if (i) out->push_back(' ');
    AppendNumber(out, values[i]);
  }
}

using QposArray = std::array<double, 7>;  // position (3), quaternion w x y z (4)
using QvelArray = std::array<double, 6>;  // world linear (3), body-frame angular (3)

QposArray QposFromPose(const Eigen::Isometry3d& pose) {
  QposArray q;
  const Eigen::Matrix3d r = pose.linear();
  double mat[9];
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) mat[3 * i + j] = r(i, j);
  }
  for (int k = 0; k < 3; ++k) q[k] = pose.translation()[k];
  mju_mat2Quat(q.data() + 3, mat);
  mju_normalize4(q.data() + 3);
  return q;
}

Eigen::Matrix3d RotationOf(const double* qpos) {
  double quat[4] = {qpos[3], qpos[4], qpos[5], qpos[6]};
  mju_normalize4(quat);  // as MuJoCo's kinematics uses it
  double mat[9];
  mju_quat2Mat(mat, quat);
  Eigen::Matrix3d r;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) r(i, j) = mat[3 * i + j];
  }
  return r;
}

bool SameBits(const double* a, const double* b, int count) {
  return std::memcmp(a, b, sizeof(double) * static_cast<size_t>(count)) == 0;
}

struct BodyRecord {
  bool is_box = false;
  Eigen::Vector3d half_extents = Eigen::Vector3d::Zero();  // boxes
  std::shared_ptr<const StoneBodyModel> model;             // stones
  double mass = 0.0;
  Eigen::Vector3d moments = Eigen::Vector3d::Zero();
  Eigen::Isometry3d mesh_from_body = Eigen::Isometry3d::Identity();
  Material material;
  bool mobile = true;
  // The state while no model is compiled (then mjData holds it).
  QposArray qpos{};
  QvelArray qvel{};
  // The pose of an immobile body, rewritten after every substep.
  QposArray pinned{};
  // Exact read-back: the transform last set and the qpos it became.
  std::array<double, 12> set_transform{};
  QposArray set_qpos{};
  bool has_set_pose = false;
  // The world angular velocity last set, with the quaternion and qvel then.
  std::array<double, 3> set_angular{};
  std::array<double, 4> set_quat{};
  QvelArray set_qvel{};
  bool has_set_velocity = false;
};

}  // namespace

// --------------------------------------------------------------- world ----

struct MujocoWorld::Impl {
  WorldOptions options;
  int substeps = 1;
  double substep = 0.0;
  std::vector<BodyRecord> bodies;
  mjModel* model = nullptr;
  mjData* data = nullptr;
  int contact_capacity = 0;          // nconmax of the next compile
  std::vector<BodyId> geom_owner;    // logical body of each MuJoCo geom
  std::vector<int> free_geom_begin;  // first geom of body i's free body
  std::vector<int> twin_geom_begin;  // first geom of body i's mocap twin
  std::vector<int> geom_count;       // geoms per body (free and twin alike)
  long long steps = 0;
  int compiles = 0;

  ~Impl() { Release(); }

  void Release() {
    if (data) mj_deleteData(data);
    if (model) mj_deleteModel(model);
    data = nullptr;
    model = nullptr;
  }

  BodyRecord& Record(BodyId id) {
    if (id < 0 || id >= static_cast<int>(bodies.size())) {
      throw std::out_of_range("physics::MujocoWorld: unknown body id " + std::to_string(id));
    }
    return bodies[static_cast<size_t>(id)];
  }
  const BodyRecord& Record(BodyId id) const { return const_cast<Impl*>(this)->Record(id); }

  // Where body `id`'s state lives now.
  double* Qpos(BodyId id) {
    return data ? data->qpos + 7 * id : bodies[static_cast<size_t>(id)].qpos.data();
  }
  const double* Qpos(BodyId id) const { return const_cast<Impl*>(this)->Qpos(id); }
  double* Qvel(BodyId id) {
    return data ? data->qvel + 6 * id : bodies[static_cast<size_t>(id)].qvel.data();
  }
  const double* Qvel(BodyId id) const { return const_cast<Impl*>(this)->Qvel(id); }

  // ---- model building ----

  std::string BuildXml(std::vector<std::vector<double>>* hulls) const {
    std::map<const StoneBodyModel*, int> first_mesh;  // model → first mesh index
    std::string assets;
    std::string custom;
    std::vector<std::string> body_geoms(bodies.size());
    int mesh_count = 0;
    for (size_t i = 0; i < bodies.size(); ++i) {
      const BodyRecord& r = bodies[i];
      std::string& geoms = body_geoms[i];
      if (r.is_box) {
        geoms += "<geom type=\"box\" size=\"";
        AppendNumbers(&geoms, r.half_extents.data(), 3);
        geoms += "\"/>";
        continue;
      }
      auto [it, added] = first_mesh.emplace(r.model.get(), mesh_count);
      const auto& parts = r.model->part_points();
      for (size_t p = 0; p < parts.size(); ++p) {
        const int index = it->second + static_cast<int>(p);
        if (added) {
          assets += "<mesh name=\"hull" + std::to_string(index) + "\" vertex=\"";
          bool first = true;
          for (const Eigen::Vector3d& v : parts[p]) {
            if (!first) assets.push_back(' ');
            first = false;
            AppendNumbers(&assets, v.data(), 3);
          }
          assets += "\"/>";
          std::vector<double> hull = HullData(parts[p], options.collision_margin);
          // MuJoCo 2.2 caps a numeric field at 500 values: consecutive
          // chunks, which MuJoCo lays out back to back (checked in Compile).
          for (size_t begin = 0, chunk = 0; begin < hull.size(); begin += kNumericChunk, ++chunk) {
            const size_t size = std::min(kNumericChunk, hull.size() - begin);
            custom += "<numeric name=\"hull" + std::to_string(index) + "_" + std::to_string(chunk) +
                      "\" size=\"" + std::to_string(size) + "\"/>";
          }
          hulls->push_back(std::move(hull));
        }
        geoms += "<geom type=\"mesh\" mesh=\"hull" + std::to_string(index) + "\"/>";
      }
      if (added) mesh_count += static_cast<int>(parts.size());
    }
    const int n = static_cast<int>(bodies.size());
    const int rows = kRowsPerContact * contact_capacity;
    const long long nv = 6LL * n;
    // MuJoCo's own stack heuristic is quadratic in rows (for its dense dual
    // solvers, unused here); Newton, the constraint projection and the
    // broadphase need O(rows · nv + nv² + bodies²).
    const long long stack =
        8 * (rows + 1) * (nv + 8) + 20 * nv * nv + (2LL * n + 1) * (2LL * n + 1) + 100000;
    std::string xml = "<mujoco model=\"cairn\">";
    xml += "<compiler angle=\"radian\" inertiafromgeom=\"false\"/>";
    xml += "<size njmax=\"" + std::to_string(rows) + "\" nconmax=\"" +
           std::to_string(contact_capacity) + "\" nstack=\"" + std::to_string(stack) +
           "\" nuser_geom=\"" + std::to_string(kUserFieldsPerGeom) + "\"/>";
    if (!custom.empty()) xml += "<custom>" + custom + "</custom>";
    if (!assets.empty()) xml += "<asset>" + assets + "</asset>";
    xml += "<worldbody><geom name=\"ground\" type=\"plane\" size=\"0 0 1\"/>";
    if (options.plinth) {
      const Eigen::Vector3d& h = options.plinth_half_extents;
      xml += "<geom name=\"plinth\" type=\"box\" pos=\"0 0 ";
      AppendNumber(&xml, h.z());
      xml += "\" size=\"";
      AppendNumbers(&xml, h.data(), 3);
      xml += "\"/>";
    }
    // The model does not depend on the poses (every body at the origin; the
    // state is written after compiling), so two worlds with the same bodies
    // compile the same model.
    for (int i = 0; i < n; ++i) {
      const BodyRecord& r = bodies[static_cast<size_t>(i)];
      xml += "<body name=\"body" + std::to_string(i) + "\"><joint type=\"free\"/>";
      xml += "<inertial pos=\"0 0 0\" mass=\"";
      AppendNumber(&xml, r.mass);
      xml += "\" diaginertia=\"";
      AppendNumbers(&xml, r.moments.data(), 3);
      xml += "\"/>" + body_geoms[static_cast<size_t>(i)] + "</body>";
    }
    for (int i = 0; i < n; ++i) {
      xml += "<body name=\"twin" + std::to_string(i) + "\" mocap=\"true\">" +
             body_geoms[static_cast<size_t>(i)] + "</body>";
    }
    xml += "</worldbody></mujoco>";
    return xml;
  }

  void Compile() {
    InstallMujocoHooks();
    std::vector<std::vector<double>> hulls;
    const std::string xml = BuildXml(&hulls);
    auto vfs = std::make_unique<mjVFS>();
    mj_defaultVFS(vfs.get());
    const char* name = "cairn.xml";
    if (mj_makeEmptyFileVFS(vfs.get(), name, static_cast<int>(xml.size())) != 0) {
      throw std::runtime_error("physics::MujocoWorld: cannot make the model file in MuJoCo's VFS");
    }
    const int file = mj_findFileVFS(vfs.get(), name);
    std::memcpy(vfs->filedata[file], xml.data(), xml.size());
    char error[1024] = "";
    mjModel* m = mj_loadXML(name, vfs.get(), error, sizeof error);
    mj_deleteVFS(vfs.get());
    if (!m) throw std::runtime_error(std::string("physics::MujocoWorld: MuJoCo: ") + error);
    Release();
    model = m;
    ++compiles;

    // Options, exact (not through text).
    mjOption& opt = m->opt;
    opt.timestep = substep;
    for (int k = 0; k < 3; ++k) opt.gravity[k] = options.gravity[k];
    opt.integrator = mjINT_EULER;
    opt.cone = kCone;
    opt.solver = mjSOL_NEWTON;
    opt.iterations = kSolverIterations;
    opt.tolerance = kSolverTolerance;
    opt.impratio = kImpratio;
    opt.noslip_iterations = kNoslipIterations;

    // Hull data for the collision functions: hull h starts at numeric
    // field first_numeric[h] and runs on through its chunks.
    std::vector<int> first_numeric;
    int field = 0;
    for (const std::vector<double>& hull : hulls) {
      first_numeric.push_back(field);
      const int start = m->numeric_adr[field];
      int stored = 0;
      while (stored < static_cast<int>(hull.size())) {
        if (field >= m->nnumeric || m->numeric_adr[field] != start + stored) {
          throw std::logic_error("physics::MujocoWorld: hull data is not contiguous in mjModel");
        }
        stored += m->numeric_size[field++];
      }
      if (stored != static_cast<int>(hull.size())) {
        throw std::logic_error("physics::MujocoWorld: hull data size mismatch");
      }
      std::copy(hull.begin(), hull.end(), m->numeric_data + start);
    }

    // Geoms: owner, friction, contact softness, hull data, margins.
    const int n = static_cast<int>(bodies.size());
    geom_owner.assign(static_cast<size_t>(m->ngeom), kGround);
    free_geom_begin.assign(static_cast<size_t>(n), 0);
    twin_geom_begin.assign(static_cast<size_t>(n), 0);
    geom_count.assign(static_cast<size_t>(n), 0);
    for (int g = 0; g < m->ngeom; ++g) {
      const int body = m->geom_bodyid[g];
      BodyId owner = kGround;
      double friction = options.ground.friction;
      if (body == 0) {
        owner = (m->geom_type[g] == mjGEOM_PLANE) ? kGround : kPlinth;
      } else {
        owner = (body <= n) ? body - 1 : body - 1 - n;
        friction = bodies[static_cast<size_t>(owner)].material.friction;
        if (body <= n) {
          if (geom_count[owner]++ == 0) free_geom_begin[owner] = g;
        } else if (g - m->body_geomadr[body] == 0) {
          twin_geom_begin[owner] = g;
        }
      }
      geom_owner[static_cast<size_t>(g)] = owner;
      m->geom_friction[3 * g] = friction;
      m->geom_solref[mjNREF * g] = kContactTimeConstantSubsteps * substep;
      m->geom_solref[mjNREF * g + 1] = kContactDampingRatio;
      double* imp = m->geom_solimp + mjNIMP * g;
      imp[0] = imp[1] = kImpedance;
      imp[2] = kImpedanceWidth;
      imp[3] = kImpedanceMidpoint;
      imp[4] = kImpedancePower;
      m->geom_condim[g] = 3;
      m->geom_priority[g] = 0;
      double* user = m->geom_user + kUserFieldsPerGeom * g;
      user[0] = 0.0;
      user[1] = -1.0;
      m->geom_margin[g] = 0.0;
      m->geom_gap[g] = 0.0;
      if (m->geom_type[g] == mjGEOM_BOX) {
        user[0] = kCairnGeomMarker;  // collides by CollidePolytopes (from geom_size)
        user[1] = -2.0;
      }
      if (m->geom_type[g] == mjGEOM_MESH) {
        user[0] = kCairnGeomMarker;
        user[1] = first_numeric[static_cast<size_t>(m->geom_dataid[g])];  // mesh i: hull i
        // Detect contacts as far as the inflation reaches (broadphase and
        // bounding spheres use the margin) but hand the solver only
        // overlapping ones (gap = margin): the resting distance is the
        // inflation, as in Bullet.
        m->geom_margin[g] = options.collision_margin;
        m->geom_gap[g] = options.collision_margin;
      }
    }
    data = mj_makeData(m);
    if (!data) throw std::runtime_error("physics::MujocoWorld: cannot allocate mjData");
  }

  // Copies the records' state into freshly reset mjData and sets each
  // body's collision geoms (free or twin) by mobility.
  void WriteRecordsToData() {
    mj_resetData(model, data);
    for (size_t i = 0; i < bodies.size(); ++i) {
      const BodyRecord& r = bodies[i];
      std::copy(r.qpos.begin(), r.qpos.end(), data->qpos + 7 * i);
      std::copy(r.qvel.begin(), r.qvel.end(), data->qvel + 6 * i);
      ApplyMobility(static_cast<BodyId>(i));
    }
  }

  void EnsureCompiled() {
    if (model) return;
    if (contact_capacity == 0) {
      contact_capacity = kContactsPerBody * (static_cast<int>(bodies.size()) + 1);
    }
    Compile();
    WriteRecordsToData();
  }

  // Drops the model, keeping the state in the records (to add a body). The
  // state goes through SaveState's form, so the world continues as a fresh
  // world restored from SaveState would.
  void Decompile() {
    if (!model) return;
    const WorldState state = Save();
    Release();
    contact_capacity = 0;
    for (size_t i = 0; i < bodies.size(); ++i)
      ApplyBodyState(static_cast<BodyId>(i), state.bodies[i]);
  }

  WorldState Save() const {
    WorldState state;
    for (size_t i = 0; i < bodies.size(); ++i) {
      const BodyId id = static_cast<BodyId>(i);
      const BodyRecord& r = bodies[i];
      BodyState s;
      s.transform = Transform(id);
      const double* v = Qvel(id);
      const Eigen::Vector3d angular = AngularOf(id);
      for (int k = 0; k < 3; ++k) {
        s.linear_velocity[k] = v[k];
        s.angular_velocity[k] = angular[k];
      }
      s.mobile = r.mobile;
      s.friction = r.material.friction;
      s.restitution = r.material.restitution;
      state.bodies.push_back(s);
    }
    return state;
  }

  void ApplyBodyState(BodyId id, const BodyState& s) {
    BodyRecord& r = bodies[static_cast<size_t>(id)];
    r.material.friction = s.friction;
    r.material.restitution = s.restitution;
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) pose.linear()(a, b) = s.transform[3 * a + b];
      pose.translation()[a] = s.transform[9 + a];
    }
    r.mobile = s.mobile;
    SetPoseExact(id, pose);
    std::fill(Qvel(id), Qvel(id) + 6, 0.0);
    r.has_set_velocity = false;
    if (s.mobile) {
      SetVelocityExact(
          id, Eigen::Vector3d(s.linear_velocity[0], s.linear_velocity[1], s.linear_velocity[2]),
          Eigen::Vector3d(s.angular_velocity[0], s.angular_velocity[1], s.angular_velocity[2]));
    }
    if (model) {
      for (int g = free_geom_begin[id]; g < free_geom_begin[id] + geom_count[id]; ++g) {
        model->geom_friction[3 * g] = s.friction;
      }
      for (int g = twin_geom_begin[id]; g < twin_geom_begin[id] + geom_count[id]; ++g) {
        model->geom_friction[3 * g] = s.friction;
      }
    }
    ApplyMobility(id);
  }

  // ---- mobility ----

  void SetGeoms(int first, int count, bool on) {
    for (int g = first; g < first + count; ++g) {
      model->geom_contype[g] = on ? 1 : 0;
      model->geom_conaffinity[g] = on ? 1 : 0;
    }
  }

  // Pins an immobile body's free body and twin to `pinned`; switches geoms.
  void ApplyMobility(BodyId id) {
    BodyRecord& r = bodies[static_cast<size_t>(id)];
    double* q = Qpos(id);
    if (!r.mobile) {
      std::copy(r.pinned.begin(), r.pinned.end(), q);
      std::fill(Qvel(id), Qvel(id) + 6, 0.0);
    }
    if (!model) return;
    mju_copy3(data->mocap_pos + 3 * id, q);
    mju_copy4(data->mocap_quat + 4 * id, q + 3);
    SetGeoms(free_geom_begin[id], geom_count[id], r.mobile);
    SetGeoms(twin_geom_begin[id], geom_count[id], !r.mobile);
  }

  // ---- pose and velocity ----

  void SetPoseExact(BodyId id, const Eigen::Isometry3d& pose) {
    BodyRecord& r = bodies[static_cast<size_t>(id)];
    const QposArray q = QposFromPose(pose);
    std::copy(q.begin(), q.end(), Qpos(id));
    r.set_qpos = q;
    const Eigen::Matrix3d rot = pose.linear();
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) r.set_transform[3 * i + j] = rot(i, j);
      r.set_transform[9 + i] = pose.translation()[i];
    }
    r.has_set_pose = true;
    if (!r.mobile) r.pinned = q;
    if (model) {
      mju_copy3(data->mocap_pos + 3 * id, q.data());
      mju_copy4(data->mocap_quat + 4 * id, q.data() + 3);
    }
  }

  std::array<double, 12> Transform(BodyId id) const {
    const BodyRecord& r = Record(id);
    const double* q = Qpos(id);
    if (r.has_set_pose && SameBits(q, r.set_qpos.data(), 7)) return r.set_transform;
    std::array<double, 12> t;
    const Eigen::Matrix3d rot = RotationOf(q);
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) t[3 * i + j] = rot(i, j);
      t[9 + i] = q[i];
    }
    return t;
  }

  Eigen::Isometry3d PoseOf(BodyId id) const {
    const std::array<double, 12> t = Transform(id);
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) pose.linear()(i, j) = t[3 * i + j];
      pose.translation()[i] = t[9 + i];
    }
    return pose;
  }

  Eigen::Vector3d AngularOf(BodyId id) const {
    const BodyRecord& r = Record(id);
    const double* q = Qpos(id);
    const double* v = Qvel(id);
    if (r.has_set_velocity && SameBits(q + 3, r.set_quat.data(), 4) &&
        SameBits(v, r.set_qvel.data(), 6)) {
      return Eigen::Vector3d(r.set_angular[0], r.set_angular[1], r.set_angular[2]);
    }
    return RotationOf(q) * Eigen::Vector3d(v[3], v[4], v[5]);
  }

  void SetVelocityExact(BodyId id, const Eigen::Vector3d& linear, const Eigen::Vector3d& angular) {
    BodyRecord& r = bodies[static_cast<size_t>(id)];
    double* q = Qpos(id);
    double* v = Qvel(id);
    const Eigen::Vector3d local = RotationOf(q).transpose() * angular;
    for (int k = 0; k < 3; ++k) {
      v[k] = linear[k];
      v[3 + k] = local[k];
      r.set_angular[k] = angular[k];
    }
    std::copy(q + 3, q + 7, r.set_quat.begin());
    std::copy(v, v + 6, r.set_qvel.begin());
    r.has_set_velocity = true;
  }

  // ---- stepping ----

  void CheckWarnings(const char* when) {
    for (int w : {mjWARN_BADQPOS, mjWARN_BADQVEL, mjWARN_BADQACC}) {
      if (data->warning[w].number > 0) {
        throw std::runtime_error(std::string("physics::MujocoWorld: the simulation diverged ") +
                                 when + " (MuJoCo warning " + std::to_string(w) + ")");
      }
    }
  }

  bool ContactBufferOverflowed() const {
    return data->warning[mjWARN_CONTACTFULL].number > 0 ||
           data->warning[mjWARN_CNSTRFULL].number > 0;
  }

  // One MuJoCo substep; when its contact buffer overflowed, grows it and
  // repeats the substep from the same state (including the warm start), so
  // the result is what a large enough buffer gives.
  void Substep() {
    const int nq = model->nq;
    const int nv = model->nv;
    std::vector<double> qpos(data->qpos, data->qpos + nq);
    std::vector<double> qvel(data->qvel, data->qvel + nv);
    std::vector<double> warm(data->qacc_warmstart, data->qacc_warmstart + nv);
    mj_step(model, data);
    while (ContactBufferOverflowed()) {
      contact_capacity *= 2;
      Compile();
      WriteRecordsToData();  // mobility and mocap; the state comes next
      std::copy(qpos.begin(), qpos.end(), data->qpos);
      std::copy(qvel.begin(), qvel.end(), data->qvel);
      std::copy(warm.begin(), warm.end(), data->qacc_warmstart);
      for (BodyId id = 0; id < static_cast<int>(bodies.size()); ++id) ApplyMobility(id);
      mj_step(model, data);
    }
    CheckWarnings("in a step");
    // Immobile bodies back to their pins; mocap twins follow mobile bodies
    // so the model state is a function of the bodies' state alone.
    for (BodyId id = 0; id < static_cast<int>(bodies.size()); ++id) {
      const BodyRecord& r = bodies[static_cast<size_t>(id)];
      double* q = data->qpos + 7 * id;
      if (!r.mobile) {
        std::copy(r.pinned.begin(), r.pinned.end(), q);
        std::fill(data->qvel + 6 * id, data->qvel + 6 * id + 6, 0.0);
      }
      mju_copy3(data->mocap_pos + 3 * id, q);
      mju_copy4(data->mocap_quat + 4 * id, q + 3);
    }
  }
};

MujocoWorld::MujocoWorld(const WorldOptions& options) : impl_(std::make_unique<Impl>()) {
  if (!(options.time_step > 0.0)) {
    throw std::invalid_argument("physics::MujocoWorld: time step must be positive");
  }
  if (!(options.collision_margin > 0.0)) {
    throw std::invalid_argument("physics::MujocoWorld: collision margin must be positive");
  }
  if (options.plinth && !(options.plinth_half_extents.minCoeff() > 0.0)) {
    throw std::invalid_argument("physics::MujocoWorld: plinth half extents must be positive");
  }
  if (!(options.ground.friction >= 0.0)) {
    throw std::invalid_argument("physics::MujocoWorld: ground friction must be >= 0");
  }
  impl_->options = options;
  impl_->substeps =
      std::max(1, static_cast<int>(std::ceil(options.time_step / kMaxSubstep - 1e-9)));
  impl_->substep = options.time_step / impl_->substeps;
}

MujocoWorld::~MujocoWorld() = default;

const WorldOptions& MujocoWorld::options() const {
  return impl_->options;
}

namespace {
void CheckMaterial(const Material& material) {
  if (!(material.friction >= 0.0)) {
    throw std::invalid_argument("physics::MujocoWorld: friction must be >= 0");
  }
}
}  // namespace

BodyId MujocoWorld::AddBox(const Eigen::Vector3d& half_extents, double mass,
                           const Eigen::Isometry3d& pose, const Material& material) {
  if (!(half_extents.minCoeff() > 0.0)) {
    throw std::invalid_argument("physics::MujocoWorld::AddBox: half extents must be positive");
  }
  if (!(mass > 0.0)) {
    throw std::invalid_argument("physics::MujocoWorld::AddBox: mass must be positive");
  }
  CheckMaterial(material);
  Impl& m = *impl_;
  m.Decompile();
  BodyRecord r;
  r.is_box = true;
  r.half_extents = half_extents;
  r.mass = mass;
  const Eigen::Vector3d size = 2.0 * half_extents;
  r.moments = mass / 12.0 *
              Eigen::Vector3d(size.y() * size.y() + size.z() * size.z(),
                              size.x() * size.x() + size.z() * size.z(),
                              size.x() * size.x() + size.y() * size.y());
  r.material = material;
  m.bodies.push_back(r);
  const BodyId id = static_cast<BodyId>(m.bodies.size()) - 1;
  m.SetPoseExact(id, pose);
  return id;
}

BodyId MujocoWorld::AddStone(std::shared_ptr<const StoneBodyModel> model,
                             const Eigen::Isometry3d& mesh_pose, const Material& material) {
  if (!model) throw std::invalid_argument("physics::MujocoWorld::AddStone: null model");
  CheckMaterial(material);
  Impl& m = *impl_;
  m.Decompile();
  BodyRecord r;
  r.mass = model->mass();
  r.moments = model->principal_moments();
  r.mesh_from_body = model->mesh_from_body();
  r.material = material;
  r.model = std::move(model);
  const Eigen::Isometry3d body_pose = mesh_pose * r.mesh_from_body;
  m.bodies.push_back(r);
  const BodyId id = static_cast<BodyId>(m.bodies.size()) - 1;
  m.SetPoseExact(id, body_pose);
  return id;
}

int MujocoWorld::body_count() const {
  return static_cast<int>(impl_->bodies.size());
}

Eigen::Isometry3d MujocoWorld::Pose(BodyId body) const {
  impl_->Record(body);
  return impl_->PoseOf(body);
}

void MujocoWorld::SetPose(BodyId body, const Eigen::Isometry3d& pose) {
  impl_->Record(body);
  impl_->SetPoseExact(body, pose);
}

Eigen::Isometry3d MujocoWorld::MeshPose(BodyId body) const {
  return Pose(body) * impl_->Record(body).mesh_from_body.inverse();
}

void MujocoWorld::SetMeshPose(BodyId body, const Eigen::Isometry3d& mesh_pose) {
  SetPose(body, mesh_pose * impl_->Record(body).mesh_from_body);
}

Eigen::Vector3d MujocoWorld::CenterOfMass(BodyId body) const {
  impl_->Record(body);
  const double* q = impl_->Qpos(body);
  return Eigen::Vector3d(q[0], q[1], q[2]);
}

double MujocoWorld::Mass(BodyId body) const {
  return impl_->Record(body).mass;
}

std::vector<Eigen::Vector3d> MujocoWorld::WorldPoints(BodyId body) const {
  const BodyRecord& r = impl_->Record(body);
  const Eigen::Isometry3d pose = impl_->PoseOf(body);
  std::vector<Eigen::Vector3d> points;
  if (r.is_box) {
    for (int i = 0; i < 8; ++i) {
      points.push_back(pose * Eigen::Vector3d((i & 1 ? 1 : -1) * r.half_extents.x(),
                                              (i & 2 ? 1 : -1) * r.half_extents.y(),
                                              (i & 4 ? 1 : -1) * r.half_extents.z()));
    }
    return points;
  }
  for (const Eigen::Vector3d& p : r.model->body_points()) points.push_back(pose * p);
  return points;
}

Eigen::Vector3d MujocoWorld::LinearVelocity(BodyId body) const {
  impl_->Record(body);
  const double* v = impl_->Qvel(body);
  return Eigen::Vector3d(v[0], v[1], v[2]);
}

Eigen::Vector3d MujocoWorld::AngularVelocity(BodyId body) const {
  impl_->Record(body);
  return impl_->AngularOf(body);
}

void MujocoWorld::SetVelocity(BodyId body, const Eigen::Vector3d& linear,
                              const Eigen::Vector3d& angular) {
  if (!impl_->Record(body).mobile) return;  // an immobile body does not move
  impl_->SetVelocityExact(body, linear, angular);
}

void MujocoWorld::SetMobile(BodyId body, bool mobile) {
  Impl& m = *impl_;
  BodyRecord& r = m.Record(body);
  if (r.mobile == mobile) return;
  r.mobile = mobile;
  if (!mobile) std::copy(m.Qpos(body), m.Qpos(body) + 7, r.pinned.begin());
  std::fill(m.Qvel(body), m.Qvel(body) + 6, 0.0);  // pinned, or starting at rest
  m.ApplyMobility(body);
}

bool MujocoWorld::IsMobile(BodyId body) const {
  return impl_->Record(body).mobile;
}

void MujocoWorld::Step(int steps) {
  if (steps < 0) throw std::invalid_argument("physics::MujocoWorld::Step: negative step count");
  Impl& m = *impl_;
  if (steps == 0) return;
  m.EnsureCompiled();
  for (int i = 0; i < steps; ++i) {
    for (int s = 0; s < m.substeps; ++s) m.Substep();
    ++m.steps;
  }
}

long long MujocoWorld::steps_taken() const {
  return impl_->steps;
}

std::vector<Contact> MujocoWorld::Contacts() const {
  const Impl& m = *impl_;
  std::vector<Contact> contacts;
  if (!m.data) return contacts;
  for (int i = 0; i < m.data->ncon; ++i) {
    const mjContact& con = m.data->contact[i];
    if (con.exclude || con.efc_address < 0) continue;
    const BodyId owner1 = m.geom_owner[static_cast<size_t>(con.geom1)];
    const BodyId owner2 = m.geom_owner[static_cast<size_t>(con.geom2)];
    const Eigen::Vector3d pos(con.pos[0], con.pos[1], con.pos[2]);
    const Eigen::Vector3d n12(con.frame[0], con.frame[1], con.frame[2]);  // geom1 → geom2
    const Eigen::Vector3d on1 = pos - 0.5 * con.dist * n12;
    const Eigen::Vector3d on2 = pos + 0.5 * con.dist * n12;
    mjtNum force[6];
    mj_contactForce(m.model, m.data, i, force);
    Contact c;
    const bool first_is_a = owner1 > owner2;
    c.body_a = first_is_a ? owner1 : owner2;
    c.body_b = first_is_a ? owner2 : owner1;
    c.point_on_a = first_is_a ? on1 : on2;
    c.point_on_b = first_is_a ? on2 : on1;
    c.normal_on_b = first_is_a ? Eigen::Vector3d(-n12) : n12;
    c.position = pos;
    c.distance = con.dist;
    c.impulse = force[0] * m.options.time_step;
    contacts.push_back(c);
  }
  return contacts;
}

std::vector<Contact> MujocoWorld::ContactsOf(BodyId body) const {
  impl_->Record(body);
  std::vector<Contact> out;
  for (const Contact& c : Contacts()) {
    if (c.body_a == body || c.body_b == body) out.push_back(c);
  }
  return out;
}

double MujocoWorld::KineticEnergy() const {
  double energy = 0.0;
  for (BodyId id = 0; id < body_count(); ++id) {
    const BodyRecord& r = impl_->Record(id);
    if (!r.mobile) continue;
    const double* v = impl_->Qvel(id);
    energy += 0.5 * r.mass * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    for (int k = 0; k < 3; ++k) energy += 0.5 * r.moments[k] * v[3 + k] * v[3 + k];
  }
  return energy;
}

WorldState MujocoWorld::SaveState() const {
  return impl_->Save();
}

void MujocoWorld::RestoreState(const WorldState& state) {
  Impl& m = *impl_;
  if (state.bodies.size() != m.bodies.size()) {
    throw std::invalid_argument("physics::MujocoWorld::RestoreState: state has " +
                                std::to_string(state.bodies.size()) + " bodies, world has " +
                                std::to_string(m.bodies.size()));
  }
  for (const BodyState& s : state.bodies) {
    for (double f : s.applied_force) {
      if (f != 0.0) {
        throw std::invalid_argument(
            "physics::MujocoWorld::RestoreState: applied forces are not supported");
      }
    }
    if (!(s.friction >= 0.0)) {
      throw std::invalid_argument("physics::MujocoWorld::RestoreState: negative friction");
    }
  }
  // A reset clears the warm start, contacts, time and warnings: what a
  // freshly compiled world has.
  if (m.data) mj_resetData(m.model, m.data);
  for (size_t i = 0; i < m.bodies.size(); ++i) {
    m.ApplyBodyState(static_cast<BodyId>(i), state.bodies[i]);
  }
}

int MujocoWorld::substeps() const {
  return impl_->substeps;
}

int MujocoWorld::compile_count() const {
  return impl_->compiles;
}

}  // namespace cairn::physics
