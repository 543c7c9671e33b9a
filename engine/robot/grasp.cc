#include "engine/robot/grasp.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <stdexcept>

#include "engine/robot/gripper.h"

namespace cairn::robot {
namespace {

constexpr double kGravity = 9.81;  // m/s², the planner's world (physics::WorldOptions)
constexpr double kRadToDeg = 180.0 / M_PI;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Finger samples every 5 mm across and along the inner face: half the
// smallest feature a 30 mm pad can bear on, and ~150 samples per finger.
constexpr double kFingerSamplePitch = 0.005;
// The score's hold term saturates here: beyond 4× the weight more grip
// margin buys nothing a slow transfer needs.
constexpr double kHoldSaturation = 4.0;

std::string Format(const char* format, double a, double b = 0.0, double c = 0.0) {
  char buffer[160];
  std::snprintf(buffer, sizeof buffer, format, a, b, c);
  return buffer;
}

// Fibonacci lattice on the unit sphere: n nearly even directions.
std::vector<Eigen::Vector3d> FibonacciSphere(int n) {
  std::vector<Eigen::Vector3d> directions;
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double z = 1.0 - (2.0 * i + 1.0) / n;
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    directions.emplace_back(r * std::cos(golden * i), r * std::sin(golden * i), z);
  }
  return directions;
}

// Two unit vectors completing `axis` to an orthonormal right-handed basis.
void PlaneBasis(const Eigen::Vector3d& axis, Eigen::Vector3d* e1, Eigen::Vector3d* e2) {
  const Eigen::Vector3d helper =
      std::abs(axis.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  *e1 = axis.cross(helper).normalized();
  *e2 = axis.cross(*e1);
}

// The stone's surface seen along one closing direction `a`: for every pixel
// of the plane (e1, e2) perpendicular to it, the outermost surface point
// towards +a (`front`) and towards -a (`back`) as t = p·a, with the face
// hit. A finger closing along -a touches the front map's largest t over its
// footprint; one closing along +a the back map's smallest.
class DepthMaps {
 public:
  DepthMaps(const geometry::TriangleMesh& mesh, const std::vector<Eigen::Vector3d>& normals,
            const Eigen::Vector3d& a, double pixel)
      : a_(a), pixel_(pixel) {
    PlaneBasis(a, &e1_, &e2_);
    std::vector<Eigen::Vector3d> projected;
    projected.reserve(mesh.vertices.size());
    Eigen::Vector2d low(1e300, 1e300), high(-1e300, -1e300);
    for (const Eigen::Vector3d& p : mesh.vertices) {
      projected.emplace_back(p.dot(e1_), p.dot(e2_), p.dot(a));
      low = low.cwiseMin(projected.back().head<2>());
      high = high.cwiseMax(projected.back().head<2>());
    }
    origin_ = low - Eigen::Vector2d::Constant(pixel);
    nu_ = static_cast<int>(std::ceil((high.x() - origin_.x()) / pixel)) + 2;
    nv_ = static_cast<int>(std::ceil((high.y() - origin_.y()) / pixel)) + 2;
    front_.assign(static_cast<size_t>(nu_) * nv_, -1e300);
    back_.assign(front_.size(), 1e300);
    front_face_.assign(front_.size(), -1);
    back_face_.assign(front_.size(), -1);
    for (size_t f = 0; f < mesh.faces.size(); ++f) {
      const Eigen::Vector3i& face = mesh.faces[f];
      const Eigen::Vector3d& p0 = projected[static_cast<size_t>(face[0])];
      const Eigen::Vector3d& p1 = projected[static_cast<size_t>(face[1])];
      const Eigen::Vector3d& p2 = projected[static_cast<size_t>(face[2])];
      const double area =
          (p1.x() - p0.x()) * (p2.y() - p0.y()) - (p2.x() - p0.x()) * (p1.y() - p0.y());
      if (std::abs(area) < 1e-18) continue;  // edge-on: its neighbours cover the pixels
      const double facing = normals[f].dot(a);
      const int i0 = std::max(
          0,
          static_cast<int>(std::floor((std::min({p0.x(), p1.x(), p2.x()}) - origin_.x()) / pixel)));
      const int i1 = std::min(
          nu_ - 1,
          static_cast<int>(std::ceil((std::max({p0.x(), p1.x(), p2.x()}) - origin_.x()) / pixel)));
      const int j0 = std::max(
          0,
          static_cast<int>(std::floor((std::min({p0.y(), p1.y(), p2.y()}) - origin_.y()) / pixel)));
      const int j1 = std::min(
          nv_ - 1,
          static_cast<int>(std::ceil((std::max({p0.y(), p1.y(), p2.y()}) - origin_.y()) / pixel)));
      for (int j = j0; j <= j1; ++j) {
        const double v = origin_.y() + (j + 0.5) * pixel;
        for (int i = i0; i <= i1; ++i) {
          const double u = origin_.x() + (i + 0.5) * pixel;
          const double w1 =
              ((u - p0.x()) * (p2.y() - p0.y()) - (p2.x() - p0.x()) * (v - p0.y())) / area;
          const double w2 =
              ((p1.x() - p0.x()) * (v - p0.y()) - (u - p0.x()) * (p1.y() - p0.y())) / area;
          const double w0 = 1.0 - w1 - w2;
          constexpr double kEdge = -1e-9;  // shared edges count for both faces
          if (w0 < kEdge || w1 < kEdge || w2 < kEdge) continue;
          const double t = w0 * p0.z() + w1 * p1.z() + w2 * p2.z();
          const size_t k = static_cast<size_t>(j) * nu_ + i;
          // The outermost point towards +a lies on a face turned towards +a.
          if (facing > 0 && t > front_[k]) {
            front_[k] = t;
            front_face_[k] = static_cast<int>(f);
          }
          if (facing < 0 && t < back_[k]) {
            back_[k] = t;
            back_face_[k] = static_cast<int>(f);
          }
        }
      }
    }
  }

  const Eigen::Vector3d& e1() const { return e1_; }
  const Eigen::Vector3d& e2() const { return e2_; }

  // The surface at plane point (u, v) seen from side +1 (front) or -1
  // (back): its t and face, false where the stone is not.
  bool Sample(double u, double v, int side, double* t, int* face) const {
    const int i = static_cast<int>(std::floor((u - origin_.x()) / pixel_));
    const int j = static_cast<int>(std::floor((v - origin_.y()) / pixel_));
    if (i < 0 || j < 0 || i >= nu_ || j >= nv_) return false;
    const size_t k = static_cast<size_t>(j) * nu_ + i;
    *face = side > 0 ? front_face_[k] : back_face_[k];
    if (*face < 0) return false;
    *t = side > 0 ? front_[k] : back_[k];
    return true;
  }

  // The point of the plane pixel (u, v) at depth t, in the stone frame.
  Eigen::Vector3d Point(double u, double v, double t) const { return u * e1_ + v * e2_ + t * a_; }

 private:
  Eigen::Vector3d a_, e1_, e2_;
  double pixel_;
  Eigen::Vector2d origin_;
  int nu_ = 0, nv_ = 0;
  std::vector<double> front_, back_;
  std::vector<int> front_face_, back_face_;
};

// Where a candidate stopped, in check order. The set's reason is the one of
// the farthest stage any candidate reached.
enum Stage { kMisses = 0, kStroke, kFriction, kPalm, kHold, kKept };

double AngleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

}  // namespace

bool GraspCandidate::operator==(const GraspCandidate& other) const {
  const GraspQuality& q = quality;
  const GraspQuality& o = other.quality;
  return stone_to_tcp.matrix() == other.stone_to_tcp.matrix() && width == other.width &&
         contacts == other.contacts && q.friction_margin == o.friction_margin &&
         q.com_offset == o.com_offset && q.gravity_torque == o.gravity_torque &&
         q.hold_margin == o.hold_margin && q.contact_patch == o.contact_patch &&
         q.width_margin == o.width_margin && q.score == o.score;
}

GraspSet ComputeGraspCandidates(const stones::Stone& stone, const Gripper& gripper,
                                const GraspOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  const geometry::TriangleMesh& mesh = stone.mesh.empty() ? stone.simulation_mesh : stone.mesh;
  if (mesh.empty() || !(stone.mass.mass > 0)) {
    throw std::invalid_argument("stone '" + stone.id + "': no mesh or no mass");
  }
  GraspSet set;
  auto finish = [&] {
    set.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return set;
  };
  const double mass = stone.mass.mass;
  if (mass > gripper.max_payload) {
    set.reason =
        Format("stone %.1f kg is heavier than the payload %.1f kg", mass, gripper.max_payload);
    return finish();
  }

  std::vector<Eigen::Vector3d> normals;
  normals.reserve(mesh.faces.size());
  for (const Eigen::Vector3i& f : mesh.faces) {
    const Eigen::Vector3d& p0 = mesh.vertices[static_cast<size_t>(f[0])];
    const Eigen::Vector3d n = (mesh.vertices[static_cast<size_t>(f[1])] - p0)
                                  .cross(mesh.vertices[static_cast<size_t>(f[2])] - p0);
    normals.push_back(n.norm() > 0 ? Eigen::Vector3d(n.normalized()) : Eigen::Vector3d::Zero());
  }
  // The palm is checked against the collision hull's points (few, and
  // outermost): a palm clear of the hull is clear of the stone.
  std::vector<Eigen::Vector3d> hull;
  for (const stones::ConvexPart& part : stone.collision_parts) {
    hull.insert(hull.end(), part.points.begin(), part.points.end());
  }
  if (hull.empty()) hull = mesh.vertices;

  const Eigen::Vector3d com = stone.mass.center_of_mass;
  const std::vector<FingerPlacement> fingers = FingerLayout(gripper);
  const bool parallel = gripper.kind == Gripper::Kind::kParallel;
  const double friction_angle = std::atan(gripper.friction);
  const double weight = mass * kGravity;
  const double force_margin = 2.0 * gripper.friction * gripper.max_grip_force / weight;
  // Torque about the grasp axis is resisted by friction only: a parallel
  // gripper's two pads twist against the stone (a uniformly pressed pad of
  // width w resists mu F w/3), the three-finger's B and C push tangentially
  // in opposite senses on the lever finger_spacing/2 each (mu F/2 each).
  const double torque_capacity =
      parallel ? 2.0 * gripper.friction * gripper.max_grip_force * gripper.finger_width / 3.0
               : gripper.friction * gripper.max_grip_force * gripper.finger_spacing / 2.0;

  // Finger inner-face samples in the TCP's (y, z): across the width, along
  // the finger from the tip back to the palm face.
  const int across =
      std::max(2, static_cast<int>(std::ceil(gripper.finger_width / kFingerSamplePitch))) + 1;
  const int along =
      std::max(2, static_cast<int>(std::ceil(gripper.finger_depth / kFingerSamplePitch))) + 1;

  std::vector<Eigen::Vector3d> axes;
  if (parallel) {
    for (const Eigen::Vector3d& d : FibonacciSphere(2 * options.closing_directions)) {
      if (d.z() > 0) axes.push_back(d);
    }
  } else {
    axes = FibonacciSphere(options.closing_directions);
  }
  // The principal axes too: a boxy stone's faces are perpendicular to them,
  // and a lattice direction would meet those faces a little askew.
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d axis = stone.mass.principal_axes.col(i).normalized();
    axes.push_back(axis);
    if (!parallel) axes.push_back(-axis);
  }

  struct Scored {
    GraspCandidate candidate;
    int depth;  // index into options.tip_depths
  };
  std::vector<Scored> kept;
  int farthest = kMisses;
  for (const Eigen::Vector3d& a : axes) {
    const DepthMaps maps(mesh, normals, a, options.sample_spacing);
    const Eigen::Vector2d com_plane(com.dot(maps.e1()), com.dot(maps.e2()));
    for (int k = 0; k < options.approach_angles; ++k) {
      const double theta = 2.0 * M_PI * k / options.approach_angles;
      // TCP axes in the stone frame and in the map's plane coordinates.
      const Eigen::Vector2d z2(std::cos(theta), std::sin(theta));
      const Eigen::Vector2d y2(-z2.y(), z2.x());  // y = z × x in the plane (e1, e2, a)
      const Eigen::Vector3d z = z2.x() * maps.e1() + z2.y() * maps.e2();
      const Eigen::Vector3d y = z.cross(a);
      for (double lateral : options.lateral_offsets) {
        for (size_t depth_index = 0; depth_index < options.tip_depths.size(); ++depth_index) {
          const double depth = options.tip_depths[depth_index];
          ++set.evaluated;
          const Eigen::Vector2d tip = com_plane + lateral * y2 + depth * z2;
          // Each finger's contact: the outermost sample of its inner face.
          std::vector<double> contact_t(fingers.size(), kNaN);
          std::vector<Eigen::Vector3d> contact(fingers.size());
          std::vector<int> contact_face(fingers.size(), -1);
          std::vector<std::vector<double>> samples(fingers.size());
          bool misses = false;
          for (size_t f = 0; f < fingers.size() && !misses; ++f) {
            const FingerPlacement& finger = fingers[f];
            for (int iy = 0; iy < across; ++iy) {
              const double sy = finger.y + gripper.finger_width * (iy / (across - 1.0) - 0.5);
              for (int iz = 0; iz < along; ++iz) {
                const double sz = -gripper.finger_depth * iz / (along - 1.0);
                const Eigen::Vector2d q = tip + sy * y2 + sz * z2;
                double t = 0;
                int face = -1;
                if (!maps.Sample(q.x(), q.y(), finger.side, &t, &face)) continue;
                samples[f].push_back(t);
                if (std::isnan(contact_t[f]) || finger.side * (t - contact_t[f]) > 0) {
                  contact_t[f] = t;
                  contact[f] = maps.Point(q.x(), q.y(), t);
                  contact_face[f] = face;
                }
              }
            }
            misses = samples[f].empty();
          }
          if (misses) continue;
          // The width: finger A (or 1) to the outermost finger opposite.
          double outer = contact_t[1];
          for (size_t f = 2; f < fingers.size(); ++f) outer = std::min(outer, contact_t[f]);
          const double width = contact_t[0] - outer;
          if (!(width > 0) || width > gripper.stroke) {
            farthest = std::max(farthest, static_cast<int>(kStroke));
            continue;
          }
          // Friction cones.
          double worst_angle = 0;
          if (parallel) {
            const Eigen::Vector3d line = (contact[0] - contact[1]).normalized();
            worst_angle = std::max(AngleBetween(normals[contact_face[0]], line),
                                   AngleBetween(normals[contact_face[1]], -line));
          } else {
            for (size_t f = 0; f < fingers.size(); ++f) {
              worst_angle = std::max(worst_angle,
                                     AngleBetween(normals[contact_face[f]], fingers[f].side * a));
            }
          }
          if (worst_angle > friction_angle) {
            farthest = std::max(farthest, static_cast<int>(kFriction));
            continue;
          }
          // The TCP: centred between A (or 1) and the outermost opposite finger.
          Eigen::Isometry3d tcp = Eigen::Isometry3d::Identity();
          tcp.linear().col(0) = a;
          tcp.linear().col(1) = y;
          tcp.linear().col(2) = z;
          tcp.translation() = maps.Point(tip.x(), tip.y(), (contact_t[0] + outer) / 2);
          // The palm clears the stone.
          const Eigen::Isometry3d to_tcp = tcp.inverse();
          bool palm_hits = false;
          for (const Eigen::Vector3d& p : hull) {
            const Eigen::Vector3d local = to_tcp * p;
            if (local.z() < -gripper.finger_depth + options.palm_clearance &&
                std::abs(local.x()) <= gripper.palm_size.x() / 2 + options.palm_clearance &&
                std::abs(local.y()) <= gripper.palm_size.y() / 2 + options.palm_clearance) {
              palm_hits = true;
              break;
            }
          }
          if (palm_hits) {
            farthest = std::max(farthest, static_cast<int>(kPalm));
            continue;
          }
          // Holding: the centre of mass between the fingers, the grip
          // stronger than gravity's pull and its torque about the grasp axis.
          const Eigen::Vector3d axis_point = parallel ? contact[1] : (contact[1] + contact[2]) / 2;
          const Eigen::Vector3d axis_direction = (contact[0] - axis_point).normalized();
          const double com_offset = (com - axis_point).cross(axis_direction).norm();
          const double com_t = com.dot(a);
          const double torque = weight * com_offset;
          const double hold =
              torque > 0 ? std::min(force_margin, torque_capacity / torque) : force_margin;
          if (com_t <= outer || com_t >= contact_t[0] || hold < 1.0) {
            farthest = std::max(farthest, static_cast<int>(kHold));
            continue;
          }
          farthest = kKept;
          GraspCandidate candidate;
          candidate.stone_to_tcp = tcp;
          candidate.width = width;
          candidate.contacts = contact;
          GraspQuality& quality = candidate.quality;
          quality.friction_margin = friction_angle - worst_angle;
          quality.com_offset = com_offset;
          quality.gravity_torque = torque;
          quality.hold_margin = hold;
          double patch = 0;
          for (size_t f = 0; f < fingers.size(); ++f) {
            int bearing = 0;
            for (double t : samples[f]) bearing += std::abs(t - contact_t[f]) <= options.patch_band;
            patch += static_cast<double>(bearing) / (across * along);
          }
          quality.contact_patch = patch / static_cast<double>(fingers.size());
          quality.width_margin = gripper.stroke - width;
          quality.score = quality.friction_margin / friction_angle +
                          std::min(hold, kHoldSaturation) / kHoldSaturation +
                          0.5 * quality.contact_patch + 0.5 * quality.width_margin / gripper.stroke;
          kept.push_back({std::move(candidate), static_cast<int>(depth_index)});
        }
      }
    }
  }

  if (kept.empty()) {
    switch (farthest) {
      case kMisses:
        set.reason = "no grasp: the fingers miss the stone";
        break;
      case kStroke:
        set.reason = Format("no antipodal pair within the %.3g m stroke", gripper.stroke);
        break;
      case kFriction:
        set.reason = Format("no antipodal pair inside the friction cone (mu %.2g, %.1f°)",
                            gripper.friction, friction_angle * kRadToDeg);
        break;
      case kPalm:
        set.reason = "no grasp keeps the palm clear of the stone";
        break;
      default:
        set.reason =
            Format("no grasp holds the stone against gravity (%.1f kg; mu %.2g, %.0f N a side)",
                   mass, gripper.friction, gripper.max_grip_force);
        break;
    }
    return finish();
  }

  // Best first; the best few per approach direction and fingertip depth, so
  // that every resting pose of the stone, thick or thin, keeps some grasp
  // from above whose fingertips clear the table.
  std::stable_sort(kept.begin(), kept.end(), [](const Scored& l, const Scored& r) {
    return l.candidate.quality.score > r.candidate.quality.score;
  });
  const std::vector<Eigen::Vector3d> bins = FibonacciSphere(options.approach_bins);
  const size_t depths = options.tip_depths.size();
  std::vector<int> per_bin(bins.size() * depths, 0);
  for (const Scored& s : kept) {
    const Eigen::Vector3d z = s.candidate.stone_to_tcp.linear().col(2);
    size_t best = 0;
    for (size_t b = 1; b < bins.size(); ++b) {
      if (bins[b].dot(z) > bins[best].dot(z)) best = b;
    }
    int& count = per_bin[best * depths + static_cast<size_t>(s.depth)];
    if (count >= options.keep_per_bin) continue;
    ++count;
    set.candidates.push_back(s.candidate);
  }
  return finish();
}

CollisionScene CellScene(const Cell& cell, const std::vector<PlacedStone>& stones) {
  CollisionScene scene;
  PlacedSolid table;
  table.name = "table";
  table.solid = Solid::Box(cell.table.size);
  table.pose.translation() = cell.table.centre;
  scene.Add(table);
  for (const PlacedStone& placed : stones) {
    for (const stones::ConvexPart& part : placed.stone->collision_parts) {
      PlacedSolid solid;
      solid.name = placed.stone->id;
      solid.solid = Solid::Convex(part.points);
      solid.pose = placed.pose;
      scene.Add(solid);
    }
  }
  return scene;
}

namespace {

constexpr int kChecksPerSite = 6;

// Checks one site; returns "" or the reason, and how many checks passed.
std::string CheckSite(const Cell& cell, const stones::Stone& stone, const GraspCandidate& candidate,
                      const GraspSite& site, const ReachOptions& options, int* passed, Joints* at,
                      Joints* above) {
  const std::string where = " at the " + site.name + " pose";
  const Eigen::Isometry3d tcp = site.stone_pose * candidate.stone_to_tcp;
  const Eigen::Isometry3d approach =
      Eigen::Translation3d(-options.approach_distance * tcp.linear().col(2)) * tcp;

  const double tilt = AngleBetween(tcp.linear().col(2), -Eigen::Vector3d::UnitZ()) * kRadToDeg;
  if (tilt > options.max_tilt_deg) {
    return Format("approach %.0f° from vertical", tilt) + where +
           Format(" (at most %.0f°)", options.max_tilt_deg);
  }
  ++*passed;
  const IkResult grasp_ik = JointsForTcp(cell.model, cell.mount, tcp, options.home);
  if (grasp_ik.solutions.empty()) return "unreachable" + where + ": " + grasp_ik.reason;
  ++*passed;
  const IkResult approach_ik =
      JointsForTcp(cell.model, cell.mount, approach, grasp_ik.solutions.front());
  if (approach_ik.solutions.empty()) {
    return "unreachable at the " + site.name + " approach pose: " + approach_ik.reason;
  }
  ++*passed;
  *at = grasp_ik.solutions.front();
  *above = approach_ik.solutions.front();
  for (const Eigen::Isometry3d* pose : {&tcp, &approach}) {
    const Eigen::Vector3d p = pose->translation();
    if ((p.array() < cell.workspace_min.array()).any() ||
        (p.array() > cell.workspace_max.array()).any()) {
      return std::string("TCP outside the workspace box") +
             (pose == &tcp ? where : " at the " + site.name + " approach pose");
    }
  }
  ++*passed;

  const Gripper& gripper = cell.gripper;
  const double open = std::min(gripper.stroke, candidate.width + 2 * options.opening_clearance);
  const std::vector<PlacedSolid> opened = GripperSolids(gripper, open);
  const std::vector<PlacedSolid> closed = GripperSolids(gripper, candidate.width);
  // The fingertips above the stone's lowest point.
  double bottom = std::numeric_limits<double>::infinity();
  for (const stones::ConvexPart& part : stone.collision_parts) {
    for (const Eigen::Vector3d& p : part.points)
      bottom = std::min(bottom, (site.stone_pose * p).z());
  }
  double tips = std::numeric_limits<double>::infinity();
  for (const std::vector<PlacedSolid>* solids : {&opened, &closed}) {
    for (const PlacedSolid& solid : *solids) {
      if (solid.name == "palm") continue;
      const Eigen::Isometry3d pose = tcp * solid.pose;
      for (int corner = 0; corner < 8; ++corner) {
        const Eigen::Vector3d sign(corner & 1 ? 1 : -1, corner & 2 ? 1 : -1, corner & 4 ? 1 : -1);
        tips = std::min(tips, (pose * (sign.cwiseProduct(solid.solid.box_size) / 2)).z());
      }
    }
  }
  if (tips < bottom + options.support_clearance) {
    return Format("fingertips %.1f mm below the stone's bottom", 1000 * (bottom - tips)) + where;
  }
  ++*passed;
  // Open before closing and after releasing, closed while carrying; at the
  // grasp and at the approach pose (their union covers the straight descent,
  // since approach_distance <= finger_depth).
  for (const Eigen::Isometry3d* pose : {&tcp, &approach}) {
    for (const std::vector<PlacedSolid>* solids : {&opened, &closed}) {
      const std::optional<CollisionHit> hit =
          site.scene->FirstHit(PlaceSolids(*solids, *pose), options.clearance);
      if (hit) {
        return "gripper hits " + hit->obstacle +
               (pose == &tcp ? where : " at the " + site.name + " approach pose") + " (" +
               hit->moving + (solids == &opened ? ", open" : ", closed") + ")";
      }
    }
  }
  ++*passed;
  return "";
}

const char* StageName(int stage) {
  static const char* const kNames[2 * kChecksPerSite] = {
      "tilt at the tray",       "IK at the tray",          "IK above the tray",
      "workspace at the tray",  "fingertips at the tray",  "collision at the tray",
      "tilt at the tower",      "IK at the tower",         "IK above the tower",
      "workspace at the tower", "fingertips at the tower", "collision at the tower"};
  return stage < 2 * kChecksPerSite ? kNames[stage] : "ok";
}

}  // namespace

GraspReach CheckGrasp(const Cell& cell, const stones::Stone& stone, const GraspCandidate& candidate,
                      const GraspSite& tray, const GraspSite& tower, const ReachOptions& options) {
  if (tray.scene == nullptr || tower.scene == nullptr) {
    throw std::invalid_argument("CheckGrasp: both sites need a collision scene");
  }
  GraspReach reach;
  int passed = 0;
  reach.reason =
      CheckSite(cell, stone, candidate, tray, options, &passed, &reach.tray, &reach.tray_approach);
  if (reach.reason.empty()) {
    int at_tower = 0;
    reach.reason = CheckSite(cell, stone, candidate, tower, options, &at_tower, &reach.tower,
                             &reach.tower_approach);
    passed = kChecksPerSite + at_tower;
  }
  reach.stage = passed;
  return reach;
}

std::string PickableAsItLies(const GraspSet& grasps, const Eigen::Matrix3d& lying,
                             const ReachOptions& options, double settle_allowance_deg) {
  if (grasps.candidates.empty()) {
    return grasps.reason.empty() ? std::string("no grasp candidates") : grasps.reason;
  }
  const double limit = options.max_tilt_deg - settle_allowance_deg;
  double best = 180.0;
  for (const GraspCandidate& candidate : grasps.candidates) {
    const Eigen::Vector3d approach = lying * candidate.stone_to_tcp.linear().col(2);
    best = std::min(best, AngleBetween(approach, -Eigen::Vector3d::UnitZ()) * kRadToDeg);
    if (best <= limit) return "";
  }
  return Format("its best approach is %.0f° from vertical as it lies (at most %.0f°)", best, limit);
}

GraspAnswer BestReachableGrasp(const Cell& cell, const stones::Stone& stone, const GraspSet& grasps,
                               const GraspSite& tray, const GraspSite& tower,
                               const ReachOptions& options) {
  GraspAnswer answer;
  if (grasps.candidates.empty()) {
    answer.reason = grasps.reason.empty() ? "no grasp candidates" : grasps.reason;
    return answer;
  }
  GraspReach closest;
  closest.stage = -1;
  for (size_t i = 0; i < grasps.candidates.size(); ++i) {
    GraspReach reach = CheckGrasp(cell, stone, grasps.candidates[i], tray, tower, options);
    ++answer.checked;
    if (reach.ok()) {
      answer.grasp = grasps.candidates[i];
      answer.index = static_cast<int>(i);
      answer.reach = reach;
      return answer;
    }
    ++answer.refusals[StageName(reach.stage)];
    if (reach.stage > closest.stage) closest = reach;
  }
  answer.reach = closest;
  answer.reason = closest.reason;
  return answer;
}

GraspAnswer GraspableAndReachable(const Cell& cell, const stones::Stone& stone,
                                  const GraspSet& grasps, const Eigen::Isometry3d& table_pose,
                                  const std::vector<PlacedStone>& table_stones,
                                  const Eigen::Isometry3d& tower_pose,
                                  const std::vector<PlacedStone>& stack_below,
                                  const ReachOptions& options) {
  const CollisionScene tray_scene = CellScene(cell, table_stones);
  const CollisionScene tower_scene = CellScene(cell, stack_below);
  return BestReachableGrasp(cell, stone, grasps, GraspSite{"tray", table_pose, &tray_scene},
                            GraspSite{"tower", tower_pose, &tower_scene}, options);
}

}  // namespace cairn::robot
