#pragma once

#include <Eigen/Core>

#include "engine/geometry/triangle_mesh.h"

namespace cairn::geometry {

/// Mass properties of a homogeneous solid, in the frame of the mesh it was
/// computed from. SI units.
struct MassProperties {
  double volume = 0.0;                                       ///< m³
  double mass = 0.0;                                         ///< kg
  double density = 0.0;                                      ///< kg/m³ (mass / volume)
  Eigen::Vector3d center_of_mass = Eigen::Vector3d::Zero();  ///< m, mesh frame
  /// Inertia tensor about the centre of mass, axes of the mesh frame, kg·m².
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();
  /// Principal moments, ascending, kg·m².
  Eigen::Vector3d principal_moments = Eigen::Vector3d::Zero();
  /// Principal axes as columns (a proper rotation, det = +1), mesh frame.
  Eigen::Matrix3d principal_axes = Eigen::Matrix3d::Identity();
};

/// Integrates volume, centre of mass and inertia of the solid bounded by
/// `mesh` with a uniform `density` (kg/m³), exactly for the polyhedron.
/// Precondition: the mesh is closed and consistently oriented with outward
/// normals (validate and repair first; an open mesh gives a wrong answer).
/// @throws std::invalid_argument when density <= 0 or the volume is not positive.
MassProperties ComputeMassProperties(const TriangleMesh& mesh, double density);

/// The same solid scaled to a measured total `mass` (kg) instead of a density.
/// @throws std::invalid_argument when mass <= 0 or the volume is not positive.
MassProperties ComputeMassPropertiesForMass(const TriangleMesh& mesh, double mass);

}  // namespace cairn::geometry
