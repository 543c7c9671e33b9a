#pragma once

// Collision checking for the robot cell (issue 17): the arm's links, the
// gripper and a carried stone against the table, the tray's stones and the
// measured stack. FCL (libfcl-dev) does the geometry; its headers stay in
// collision.cc, so this header is Eigen only.
//
// Every solid has its own frame and a pose in the cell frame (z up, metres).
// A scene holds the obstacles; a query asks whether some moving solids, each
// at its pose, come within a clearance of any enabled obstacle, and names the
// first one it finds, so a refusal can say "the gripper would hit stone-07".

#include <Eigen/Geometry>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace cairn::robot {

/// A solid in its own frame.
struct Solid {
  enum class Kind { kBox, kCapsule, kConvex };
  Kind kind = Kind::kBox;
  /// kBox: full extents along x, y, z, centred on the frame's origin.
  Eigen::Vector3d box_size = Eigen::Vector3d::Zero();
  /// kCapsule: radius, and the length of its axis segment along z, centred
  /// on the origin (the capsule spans z in [-length/2 - radius, length/2 + radius]).
  double radius = 0.0;
  double length = 0.0;
  /// kConvex: the convex hull of these points (a stone's collision hull).
  std::vector<Eigen::Vector3d> points;

  static Solid Box(const Eigen::Vector3d& size);
  static Solid Capsule(double radius, double length);
  static Solid Convex(std::vector<Eigen::Vector3d> points);
};

/// Points whose convex hull is `solid` in its frame, for a physics engine
/// that takes convex hulls: a box's 8 corners; a capsule's two end circles
/// and its caps as rings of `segments` points (a hull inside the capsule, its
/// flats at most r·(1 − cos(π/segments)) in: 3.4 % of the radius at 12); a
/// convex solid's own points.
/// @throws std::invalid_argument for segments < 3.
std::vector<Eigen::Vector3d> HullPoints(const Solid& solid, int segments = 12);

/// A named solid at a pose in the cell frame.
struct PlacedSolid {
  std::string name;
  Solid solid;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
};

/// What a query hit.
struct CollisionHit {
  std::string moving;     ///< the query solid's name
  std::string obstacle;   ///< the obstacle's name
  double distance = 0.0;  ///< m between them; <= 0 when they penetrate
};

/// Moving solids prepared once for many queries (the arm's links in a motion
/// planner's inner loop): the FCL geometry of each solid, a convex hull
/// included, is built by the constructor; a query only moves the poses. Names
/// and order are the constructor's. Not thread safe for concurrent SetPose;
/// concurrent const queries are safe.
class PreparedSolids {
 public:
  /// Builds the geometry of every solid (at its given pose).
  /// Precondition: as CollisionScene::Add for each solid.
  /// @throws std::invalid_argument when a precondition does not hold.
  explicit PreparedSolids(const std::vector<PlacedSolid>& solids);
  ~PreparedSolids();
  PreparedSolids(PreparedSolids&&) noexcept;
  PreparedSolids& operator=(PreparedSolids&&) noexcept;

  int size() const;
  const std::string& name(int index) const;
  const Eigen::Isometry3d& pose(int index) const;
  /// Precondition: 0 <= index < size() and a finite pose.
  /// @throws std::invalid_argument for a non-finite pose.
  void SetPose(int index, const Eigen::Isometry3d& pose);

  /// The first of `pairs` (indices into this set; e.g. an arm's
  /// non-adjacent links) whose solids come within `clearance` (m, >= 0) of
  /// each other, `moving` naming the first of the pair; nullopt when clear.
  std::optional<CollisionHit> FirstHitBetween(const std::vector<std::pair<int, int>>& pairs,
                                              double clearance = 0.0) const;
  /// The smallest signed distance over `pairs`; +infinity and empty names
  /// when `pairs` is empty.
  CollisionHit NearestBetween(const std::vector<std::pair<int, int>>& pairs) const;

 private:
  friend class CollisionScene;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The static obstacles of a cell. Not thread safe for concurrent Add/Set;
/// concurrent const queries are safe.
class CollisionScene {
 public:
  CollisionScene();
  ~CollisionScene();
  CollisionScene(CollisionScene&&) noexcept;
  CollisionScene& operator=(CollisionScene&&) noexcept;

  /// Adds an obstacle and returns its index. Names need not be unique.
  /// Precondition: a box's sizes and a capsule's radius are > 0; a convex
  /// solid has at least 4 points not in one plane.
  /// @throws std::invalid_argument when a precondition does not hold.
  int Add(const PlacedSolid& obstacle);
  /// Moves obstacle `index` (e.g. a stone the robot measured again).
  /// @throws std::out_of_range for a bad index, std::invalid_argument for a
  ///   non-finite pose.
  void SetPose(int index, const Eigen::Isometry3d& pose);
  /// A disabled obstacle is ignored by queries (the stone in the gripper).
  /// @throws std::out_of_range for a bad index (as name()).
  void SetEnabled(int index, bool enabled);
  bool enabled(int index) const;
  int size() const;
  const std::string& name(int index) const;

  /// The first enabled obstacle that any of `moving` comes within
  /// `clearance` (m, >= 0) of; nullopt when all are clear.
  std::optional<CollisionHit> FirstHit(const std::vector<PlacedSolid>& moving,
                                       double clearance = 0.0) const;
  /// The smallest distance (m) from `moving` to any enabled obstacle, with
  /// the pair: GJK's distance (within 1e-6 m) when apart; when they
  /// penetrate, minus FCL's penetration depth of the pair (exact for two
  /// boxes, EPA's estimate otherwise; 0 where EPA fails on flush faces).
  /// When no obstacle is enabled (or `moving` is empty) the distance is
  /// +infinity and the names are empty.
  /// @throws std::invalid_argument (FirstHit and Nearest) for a moving solid
  ///   that breaks Add's preconditions, or a negative or non-finite clearance.
  CollisionHit Nearest(const std::vector<PlacedSolid>& moving) const;

  /// The same queries on prepared solids: no geometry is built, so these are
  /// the ones for thousands of checks (a bounding-box test skips every pair
  /// farther apart than the clearance, or than the nearest pair found so far).
  std::optional<CollisionHit> FirstHit(const PreparedSolids& moving, double clearance = 0.0) const;
  CollisionHit Nearest(const PreparedSolids& moving) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cairn::robot
