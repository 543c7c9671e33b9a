#include "engine/geometry/mass_properties.h"

#include <Eigen/Eigenvalues>
#include <stdexcept>

namespace cairn::geometry {

MassProperties ComputeMassProperties(const TriangleMesh& mesh, double density) {
  if (!(density > 0.0)) throw std::invalid_argument("mass properties: density must be positive");
  // Sum signed tetrahedra (origin, a, b, c). Each contributes its volume, first
  // moment and second-moment (covariance) matrix; the canonical tetrahedron's
  // covariance is [[2,1,1],[1,2,1],[1,1,2]] / 120 (Blow & Binstock, 2004).
  const Eigen::Vector3d origin =
      mesh.vertices.empty() ? Eigen::Vector3d::Zero() : mesh.vertices.front();
  Eigen::Matrix3d canonical;
  canonical << 2, 1, 1, 1, 2, 1, 1, 1, 2;
  canonical /= 120.0;
  double volume = 0.0;
  Eigen::Vector3d first_moment = Eigen::Vector3d::Zero();
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (const auto& f : mesh.faces) {
    Eigen::Matrix3d a;
    a.col(0) = mesh.vertices[f[0]] - origin;
    a.col(1) = mesh.vertices[f[1]] - origin;
    a.col(2) = mesh.vertices[f[2]] - origin;
    const double det = a.determinant();
    volume += det / 6.0;
    first_moment += det / 24.0 * (a.col(0) + a.col(1) + a.col(2));
    covariance += det * a * canonical * a.transpose();
  }
  if (!(volume > 0.0)) {
    throw std::invalid_argument("mass properties: the mesh encloses no positive volume (" +
                                std::to_string(volume) + " m^3)");
  }
  const Eigen::Vector3d com_local = first_moment / volume;
  // Covariance about the centre of mass (parallel-axis theorem), then inertia.
  const Eigen::Matrix3d central = covariance - volume * com_local * com_local.transpose();
  MassProperties result;
  result.volume = volume;
  result.density = density;
  result.mass = density * volume;
  result.center_of_mass = origin + com_local;
  result.inertia = density * (central.trace() * Eigen::Matrix3d::Identity() - central);
  result.inertia = 0.5 * (result.inertia + result.inertia.transpose());
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(result.inertia);
  result.principal_moments = solver.eigenvalues();
  result.principal_axes = solver.eigenvectors();
  if (result.principal_axes.determinant() < 0.0) result.principal_axes.col(2) *= -1.0;
  return result;
}

MassProperties ComputeMassPropertiesForMass(const TriangleMesh& mesh, double mass) {
  if (!(mass > 0.0)) throw std::invalid_argument("mass properties: mass must be positive");
  const double volume = mesh.SignedVolume();
  if (!(volume > 0.0)) {
    throw std::invalid_argument("mass properties: the mesh encloses no positive volume");
  }
  return ComputeMassProperties(mesh, mass / volume);
}

}  // namespace cairn::geometry
