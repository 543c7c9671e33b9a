#pragma once

// Random pose errors of the digital twin: where the robot actually lets a
// stone go (placement error) and what a pose measurement reports (sensor
// error). Every draw comes from an explicitly seeded planning::CandidateRandom.

#include <Eigen/Geometry>
#include <string>

#include "engine/planning/random.h"

namespace cairn::execution {

/// Isotropic Gaussian pose error. SI: metres and radians.
struct PoseNoise {
  /// σ of each Cartesian component of the position error, m (≥ 0).
  double position_sigma = 0.0;
  /// σ of each component of the rotation vector of the orientation error, rad
  /// (≥ 0); the angle of the error then follows a Maxwell distribution with
  /// scale σ (mean ≈ 1.6 σ).
  double rotation_sigma = 0.0;

  bool IsZero() const { return position_sigma == 0.0 && rotation_sigma == 0.0; }
};

/// Parses "pos=2mm,rot=1deg" (either key may be left out; units mm, cm, m for
/// pos and deg, rad for rot; "none" or "0" is no noise).
/// @throws cairn::InputError naming the text and the bad part.
PoseNoise ParsePoseNoise(const std::string& text);

/// "pos=2mm,rot=1deg" (the inverse of ParsePoseNoise, up to rounding to 0.01).
std::string FormatPoseNoise(const PoseNoise& noise);

/// `pose` with a random error applied in the world frame: turned by the
/// rotation vector N(0, rotation_sigma²) per axis about `pivot` (a point in
/// the pose's own frame, e.g. the stone's centre of mass — a scanned mesh's
/// origin may lie far outside the stone, and turning about it would swing
/// the stone by centimetres), then moved by N(0, position_sigma²) per axis.
/// Zero noise returns `pose` unchanged and draws nothing (planning::PerturbedPose).
Eigen::Isometry3d PerturbPose(const Eigen::Isometry3d& pose, const PoseNoise& noise,
                              planning::CandidateRandom& random,
                              const Eigen::Vector3d& pivot = Eigen::Vector3d::Zero());

/// Distance between the origins of two poses, m.
double PositionDifference(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b);
/// Angle of the rotation between two poses' orientations, rad, in [0, π].
double RotationDifference(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b);

}  // namespace cairn::execution
