#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "engine/geometry/mass_properties.h"
#include "engine/geometry/triangle_mesh.h"

namespace cairn::stones {

/// How a stone collides in Bullet.
enum class CollisionKind {
  kConvexHull,     ///< one convex hull of the simulation mesh (default; fast, robust)
  kDecomposition,  ///< several convex parts from HACD, for concave stones
};

/// What the import made of a stone's mesh.
enum class StoneStatus {
  kOk,        ///< the mesh was closed and valid as it came
  kRepaired,  ///< defects were repaired (holes filled, orientation fixed); see warnings
  kRefused,   ///< unusable; `refusal` says why. No mass properties are computed.
};

/// What is known of a stone that was never scanned: its shape was estimated
/// from what a camera saw of it (perception::EstimateShape), so its mesh,
/// volume and mass are uncertain. The planner gives such a stone a larger
/// safety margin (PlannerParameters::estimated_error_scale) and the studio
/// draws it apart.
struct StoneEstimate {
  std::string method;        ///< how the shape was completed (perception::kShapeEstimationMethod)
  double volume_low = 0.0;   ///< m³, the least its volume can be by the method
  double volume_high = 0.0;  ///< m³, the most
  std::string source;        ///< the scene it was seen in
};

/// A convex piece of a stone's collision model, vertices in the mesh-file
/// frame, metres.
struct ConvexPart {
  std::vector<Eigen::Vector3d> points;
};

/// One stone: its shape, physical properties and collision model. All geometry
/// is in metres in the stone's mesh-file frame (the file's coordinates scaled
/// by `unit_scale`), so a pose of that frame places mesh and body alike.
struct Stone {
  std::string id;
  std::string mesh_file;    ///< as written in the manifest, relative to the library folder
  double unit_scale = 1.0;  ///< file units to metres (0.01 for cm)
  std::string unit = "m";   ///< declared unit: "mm", "cm" or "m"

  geometry::TriangleMesh mesh;             ///< full resolution, closed (after repair)
  geometry::TriangleMesh simulation_mesh;  ///< decimated (~500 faces), closed
  int simulation_faces = 500;              ///< face budget `simulation_mesh` was made to
  geometry::MassProperties mass;           ///< from `mesh` (or a centre-of-mass override)
  double density = 2600.0;                 ///< kg/m³ the mass derives from, unless measured_mass
  std::optional<double> measured_mass;     ///< kg, when the stone was weighed (density derived)
  /// Centre of mass, m, mesh-file frame, when measured instead of homogeneous;
  /// `mass` then has it, with the inertia moved to it by the parallel-axis rule.
  std::optional<Eigen::Vector3d> center_of_mass_override;

  double friction = 0.6;                       ///< Coulomb coefficient against stone
  double restitution = 0.0;                    ///< stones barely bounce
  Eigen::Vector3f color{0.62f, 0.58f, 0.52f};  ///< linear RGB 0..1

  CollisionKind collision_kind = CollisionKind::kConvexHull;
  std::vector<ConvexPart> collision_parts;  ///< one part for kConvexHull
  double hull_volume_ratio = 1.0;           ///< convex hull volume / mesh volume (>= 1)

  /// Optional model point cloud for detection (path relative to the library).
  std::string model_cloud_file;
  /// Set for a stone estimated from a camera's view instead of scanned.
  std::optional<StoneEstimate> estimate;

  StoneStatus status = StoneStatus::kOk;
  std::vector<std::string> warnings;  ///< what was repaired or looks implausible
  std::string refusal;                ///< why a refused stone is unusable
};

/// The colour a stone is drawn in: its own, but every estimated stone in
/// one colour no scan is given by default (a saturated sand orange), so that
/// no view lets a designer take an estimate for a scanned stone.
inline Eigen::Vector3f DisplayColor(const Stone& stone) {
  return stone.estimate ? Eigen::Vector3f(0.85f, 0.50f, 0.20f) : stone.color;
}

}  // namespace cairn::stones
