#pragma once

// Stones that were never scanned (issue 20): what the camera saw of an
// object no model explains, completed to a closed shape resting on the
// table, with its volume given as an interval.
//
// The method (docs/perception.md, "Unscanned stones"), in a frame whose z
// is the table's normal: the visible points V are completed by
//   1. the patch the stone rests on: the points of V within a fifth of the
//      footprint's radius of its middle, projected onto the table (a stone
//      at rest bears near the middle of its footprint; rounded stones curve
//      in underneath, so extruding the whole outline would overestimate), and
//   2. the hidden back: the points in front of the vertical plane through
//      V's centroid that faces the camera, mirrored behind it at half their
//      depth (the symmetry prior of shape completion, Thrun and Wegbreit
//      2005; Bohg et al. 2011, shortened: a full mirror overestimated),
// and the convex hull of all of it is the shape. Its volume is bracketed by
// the hull without the back (a convex stone is at least what is seen and
// what it rests on) and the hull with every point fully mirrored.

#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "engine/geometry/triangle_mesh.h"
#include "engine/perception/segmentation.h"
#include "engine/stones/stone.h"

namespace cairn::perception {

/// The method's name, recorded with every estimate.
inline constexpr const char* kShapeEstimationMethod =
    "convex hull of the seen points, their resting patch and their half-depth mirror";

struct ShapeEstimationOptions {
  /// Fewer visible points than this give no estimate: a few dozen points
  /// (≈ 10 cm² at the 5 mm working resolution) say little of a stone's depth.
  int min_points = 60;
};

/// An estimated stone: its shape in its own frame and where that frame is.
struct ShapeEstimate {
  bool valid = false;
  /// Why there is no estimate (too few points, no table, flat as paper).
  std::string refusal;
  /// Closed convex mesh in the object frame: origin at its centroid, z along
  /// the table's normal (up), x along the footprint's longest extent.
  geometry::TriangleMesh mesh;
  /// T_CO: the object frame in the cloud's (camera) frame.
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  double volume = 0.0;       ///< m³, the estimate: the mesh's volume
  double volume_low = 0.0;   ///< m³, the hull of the seen points and their resting patch
  double volume_high = 0.0;  ///< m³, the same with every point fully mirrored
  Eigen::Vector3d extents = Eigen::Vector3d::Zero();  ///< m, along the object axes
  int points = 0;                                     ///< visible points used
};

/// Estimates the shape of an object from its visible `points` (cloud frame)
/// resting on `table` (normal towards the camera at `viewpoint`, same frame).
/// Never throws: an estimate that cannot be made is returned with
/// valid = false and a refusal.
ShapeEstimate EstimateShape(const std::vector<Eigen::Vector3f>& points, const Plane& table,
                            const Eigen::Vector3d& viewpoint,
                            const ShapeEstimationOptions& options = {});

/// The estimated stone `estimate` describes, in its object frame, of
/// `density` kg/m³ (stones::BuildStone: simulation and collision meshes,
/// mass properties), with Stone::estimate set (the method, the volume's
/// bounds, `source`: where it was seen). Precondition: estimate.valid.
/// @throws cairn::InputError for a density BuildStone refuses.
stones::Stone MakeEstimatedStone(const std::string& id, const ShapeEstimate& estimate,
                                 double density, const std::string& source);

}  // namespace cairn::perception
