#pragma once

// The UR arm as collision solids (issue 17): one capsule per link along the
// DH model (base, shoulder, upper arm, elbow, forearm, wrist 1..3), the
// caller's tool solids in the TCP frame (the gripper) and an optional
// carried stone, placed in the cell frame for joints q. Eigen only; the
// geometry goes through collision.h.
//
// Self-collision is checked between non-adjacent parts only: each link
// against every link two or more places down the chain, the tool and the
// stone against the links. Touching by construction, and so never checked:
// neighbouring links, the tool against wrist 2 and wrist 3 (it is bolted to
// the flange between them), and the stone against the tool (it holds it).

#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "engine/robot/collision.h"
#include "engine/robot/ur_kinematics.h"

namespace cairn::robot {

/// One link's capsule: the axis segment `from` -> `to` in DH frame `frame`
/// (0 = base; i = after joint i, as ForwardKinematics' partial products).
struct LinkCapsule {
  std::string name;  ///< "base", "shoulder", "upper_arm", "elbow", "forearm", "wrist_1".."wrist_3"
  int frame = 0;
  Eigen::Vector3d from = Eigen::Vector3d::Zero();
  Eigen::Vector3d to = Eigen::Vector3d::Zero();
  double radius = 0.0;  ///< m
};

/// The link capsules of `model` ("ur10" or "ur5e"), base to wrist 3.
/// @throws std::invalid_argument for another model name.
std::vector<LinkCapsule> ArmLinkCapsules(const ArmModel& model);

/// What the arm carries beyond its own links.
struct ToolGeometry {
  /// The gripper: solids whose poses are in the TCP frame. Names are the
  /// caller's ("gripper", "finger_left", ...).
  std::vector<PlacedSolid> tool;
  /// A stone in the gripper: its collision hull points in the stone's frame
  /// and TCP -> stone.
  struct Carried {
    std::string name = "carried stone";
    std::vector<Eigen::Vector3d> hull_points;
    Eigen::Isometry3d tcp_to_stone = Eigen::Isometry3d::Identity();
  };
  std::optional<Carried> stone;
};

/// The arm's placed solids for joints `q`: links in chain order, then the
/// tool's, then the stone. For drawing and one-off checks; a planner keeps
/// an ArmBody.
std::vector<PlacedSolid> ArmSolids(const ArmModel& model, const ArmMount& mount, const Joints& q,
                                   const ToolGeometry& tool = {});

/// The arm prepared for many checks: the solids' geometry is built once,
/// SetJoints only moves them. Not thread safe (SetJoints mutates); make one
/// per thread.
class ArmBody {
 public:
  /// @throws std::invalid_argument for an unknown model or a tool or stone
  ///   solid that breaks CollisionScene::Add's preconditions.
  ArmBody(const ArmModel& model, const ArmMount& mount, const ToolGeometry& tool = {});

  /// Places every solid for `q`. Precondition: finite joints.
  /// @throws std::invalid_argument for a non-finite joint.
  void SetJoints(const Joints& q);

  /// The first solid within `clearance` of an enabled obstacle of `scene`,
  /// else the first non-adjacent pair within `self_clearance` of each other
  /// (`obstacle` then names the arm's part); nullopt when both are clear.
  std::optional<CollisionHit> FirstHit(const CollisionScene& scene, double clearance,
                                       double self_clearance) const;
  /// The scene part of FirstHit alone.
  std::optional<CollisionHit> SceneHit(const CollisionScene& scene, double clearance) const;
  /// The self-collision part of FirstHit alone.
  std::optional<CollisionHit> SelfHit(double self_clearance) const;
  /// The nearest obstacle of the scene (+infinity when there is none).
  CollisionHit NearestObstacle(const CollisionScene& scene) const;
  /// The nearest non-adjacent pair of the arm's own parts.
  CollisionHit NearestSelf() const;

  const PreparedSolids& solids() const { return solids_; }
  /// The non-adjacent pairs checked for self-collision (indices into solids()).
  const std::vector<std::pair<int, int>>& self_pairs() const { return self_pairs_; }

 private:
  ArmModel model_;
  ArmMount mount_;
  std::vector<LinkCapsule> links_;
  std::vector<Eigen::Isometry3d> link_offsets_;  // capsule frame in its DH frame
  std::vector<Eigen::Isometry3d> tool_offsets_;  // tool solids, then the stone, in the TCP frame
  PreparedSolids solids_;
  std::vector<std::pair<int, int>> self_pairs_;
};

}  // namespace cairn::robot
