#include "engine/robot/arm_geometry.h"

#include <cmath>
#include <stdexcept>

namespace cairn::robot {
namespace {

constexpr double kPi = 3.14159265358979323846;

// The capsule radii are read off Universal Robots' dimension drawings (the
// joint housings and tubes, outer diameter / 2) and rounded up to the next
// 5 mm: a collision model must not be smaller than the arm, and 5 mm is
// below the clearance a planner asks for anyway.
struct ArmDimensions {
  double base;       // base joint housing (the foot flange below it is wider, but fixed)
  double shoulder;   // shoulder joint housing
  double upper_arm;  // upper arm tube with its joint ends
  double elbow;      // elbow joint housing
  double forearm;    // forearm tube
  double wrist;      // wrist 1..3 housings
  // Offsets along the shoulder axis (z1) that the DH table folds into d4:
  // the upper arm's plane and the forearm's plane (UR's URDF,
  // shoulder_offset and shoulder_offset + elbow_offset).
  double upper_arm_offset;
  double forearm_offset;
};

// UR10 (CB3): housings Ø150 (base, shoulder), tube Ø~120, elbow Ø~115,
// forearm Ø~95, wrists Ø~90; URDF shoulder_offset 0.220941, elbow_offset -0.1719.
constexpr ArmDimensions kUr10{0.080, 0.080, 0.065, 0.060, 0.050, 0.050, 0.220941, 0.049041};
// UR5e: housings Ø~120 (base, shoulder), tube Ø~100, elbow Ø~95, forearm
// Ø~80, wrists Ø~75; URDF shoulder_offset 0.138, elbow_offset -0.131.
constexpr ArmDimensions kUr5e{0.065, 0.065, 0.055, 0.050, 0.045, 0.040, 0.138, 0.007};

// The base's foot sits on the mount (a pedestal, or the table the scene
// contains); its capsule starts this far above the mounting plane so that
// the mount itself is not a hit at the planner's default 1 cm clearance. The
// foot below cannot move, so nothing is lost.
constexpr double kBaseLift = 0.02;  // m

// One standard DH link Rz(theta) Tz(d) Tx(a) Rx(alpha), as ur_kinematics.cc.
Eigen::Isometry3d DhLink(double theta, double d, double a, double alpha) {
  Eigen::Isometry3d link = Eigen::Isometry3d::Identity();
  link.rotate(Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitZ()));
  link.translate(Eigen::Vector3d(a, 0, d));
  link.rotate(Eigen::AngleAxisd(alpha, Eigen::Vector3d::UnitX()));
  return link;
}

// Frames 0..6 of `q` in the base frame.
std::array<Eigen::Isometry3d, 7> DhFrames(const ArmModel& m, const Joints& q) {
  static constexpr double kAlpha[6] = {kPi / 2, 0, 0, kPi / 2, -kPi / 2, 0};
  const double d[6] = {m.d1, 0, 0, m.d4, m.d5, m.d6};
  const double a[6] = {0, m.a2, m.a3, 0, 0, 0};
  std::array<Eigen::Isometry3d, 7> frames;
  frames[0] = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 6; ++i) frames[i + 1] = frames[i] * DhLink(q[i], d[i], a[i], kAlpha[i]);
  return frames;
}

// The capsule's own frame (axis along z, centred) in its DH frame.
Eigen::Isometry3d CapsuleOffset(const LinkCapsule& link) {
  Eigen::Isometry3d offset = Eigen::Isometry3d::Identity();
  offset.translation() = (link.from + link.to) / 2;
  const Eigen::Vector3d axis = link.to - link.from;
  if (axis.norm() > 0) {
    offset.linear() =
        Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis).toRotationMatrix();
  }
  return offset;
}

}  // namespace

std::vector<LinkCapsule> ArmLinkCapsules(const ArmModel& m) {
  ArmDimensions r;
  if (m.name == "ur10") {
    r = kUr10;
  } else if (m.name == "ur5e") {
    r = kUr5e;
  } else {
    throw std::invalid_argument("no collision model for robot '" + m.name + "' (ur10 or ur5e)");
  }
  using V = Eigen::Vector3d;
  // Frame 1 has z along the shoulder axis at height d1; frames 2 and 3 sit at
  // the elbow and at wrist 1 with z parallel to it, and x along the link
  // (a2, a3 < 0: the previous joint is at -a along x); frame 4's z is wrist
  // 2's axis, frame 5's wrist 3's, whose flange is d6 along it.
  return {
      {"base", 0, V(0, 0, kBaseLift + r.base), V(0, 0, m.d1), r.base},
      {"shoulder", 1, V(0, 0, 0), V(0, 0, r.upper_arm_offset), r.shoulder},
      {"upper_arm", 2, V(-m.a2, 0, r.upper_arm_offset), V(0, 0, r.upper_arm_offset), r.upper_arm},
      {"elbow", 2, V(0, 0, r.forearm_offset), V(0, 0, r.upper_arm_offset), r.elbow},
      {"forearm", 3, V(-m.a3, 0, r.forearm_offset), V(0, 0, r.forearm_offset), r.forearm},
      {"wrist_1", 3, V(0, 0, r.forearm_offset), V(0, 0, m.d4), r.wrist},
      {"wrist_2", 4, V(0, 0, 0), V(0, 0, m.d5), r.wrist},
      // Ends a radius short of the flange face: the tool's solids start there.
      {"wrist_3", 5, V(0, 0, 0), V(0, 0, std::max(0.0, m.d6 - r.wrist)), r.wrist},
  };
}

std::vector<PlacedSolid> ArmSolids(const ArmModel& model, const ArmMount& mount, const Joints& q,
                                   const ToolGeometry& tool) {
  for (double angle : q) {
    if (!std::isfinite(angle)) throw std::invalid_argument("ArmSolids: joint is not finite");
  }
  const std::vector<LinkCapsule> links = ArmLinkCapsules(model);
  const auto frames = DhFrames(model, q);
  std::vector<PlacedSolid> solids;
  for (const LinkCapsule& link : links) {
    solids.push_back({link.name, Solid::Capsule(link.radius, (link.to - link.from).norm()),
                      mount.base_in_cell * frames[link.frame] * CapsuleOffset(link)});
  }
  const Eigen::Isometry3d tcp = mount.base_in_cell * frames[6] * mount.flange_to_tcp;
  for (const PlacedSolid& part : tool.tool) {
    solids.push_back({part.name, part.solid, tcp * part.pose});
  }
  if (tool.stone) {
    solids.push_back(
        {tool.stone->name, Solid::Convex(tool.stone->hull_points), tcp * tool.stone->tcp_to_stone});
  }
  return solids;
}

ArmBody::ArmBody(const ArmModel& model, const ArmMount& mount, const ToolGeometry& tool)
    : model_(model),
      mount_(mount),
      links_(ArmLinkCapsules(model)),
      solids_(ArmSolids(model, mount, Joints{}, tool)) {
  for (const LinkCapsule& link : links_) link_offsets_.push_back(CapsuleOffset(link));
  for (const PlacedSolid& part : tool.tool) tool_offsets_.push_back(part.pose);
  if (tool.stone) tool_offsets_.push_back(tool.stone->tcp_to_stone);

  const int n_links = static_cast<int>(links_.size());
  const int n_tool = static_cast<int>(tool.tool.size());
  // Links: every pair two or more apart in the chain.
  for (int i = 0; i < n_links; ++i) {
    for (int j = i + 2; j < n_links; ++j) self_pairs_.emplace_back(j, i);
  }
  // The tool against the links up to the forearm and wrist 1 (wrist 2 and 3
  // hold it); the stone against every link.
  const int wrist_2 = n_links - 2;
  for (int t = 0; t < n_tool; ++t) {
    for (int i = 0; i < wrist_2; ++i) self_pairs_.emplace_back(n_links + t, i);
  }
  if (tool.stone) {
    for (int i = 0; i < n_links; ++i) self_pairs_.emplace_back(n_links + n_tool, i);
  }
}

void ArmBody::SetJoints(const Joints& q) {
  for (double angle : q) {
    if (!std::isfinite(angle)) throw std::invalid_argument("ArmBody: joint is not finite");
  }
  const auto frames = DhFrames(model_, q);
  const int n_links = static_cast<int>(links_.size());
  for (int i = 0; i < n_links; ++i) {
    solids_.SetPose(i, mount_.base_in_cell * frames[links_[i].frame] * link_offsets_[i]);
  }
  const Eigen::Isometry3d tcp = mount_.base_in_cell * frames[6] * mount_.flange_to_tcp;
  for (std::size_t t = 0; t < tool_offsets_.size(); ++t) {
    solids_.SetPose(n_links + static_cast<int>(t), tcp * tool_offsets_[t]);
  }
}

std::optional<CollisionHit> ArmBody::FirstHit(const CollisionScene& scene, double clearance,
                                              double self_clearance) const {
  if (auto hit = scene.FirstHit(solids_, clearance)) return hit;
  return solids_.FirstHitBetween(self_pairs_, self_clearance);
}

std::optional<CollisionHit> ArmBody::SceneHit(const CollisionScene& scene, double clearance) const {
  return scene.FirstHit(solids_, clearance);
}

std::optional<CollisionHit> ArmBody::SelfHit(double self_clearance) const {
  return solids_.FirstHitBetween(self_pairs_, self_clearance);
}

CollisionHit ArmBody::NearestObstacle(const CollisionScene& scene) const {
  return scene.Nearest(solids_);
}

CollisionHit ArmBody::NearestSelf() const {
  return solids_.NearestBetween(self_pairs_);
}

}  // namespace cairn::robot
