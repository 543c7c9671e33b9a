#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <initializer_list>

namespace cairn::planning {

/// SplitMix64 (Steele, Lea, Flood 2014): a tiny, fast generator whose output
/// is fixed by its definition, so plans are the same on every standard
/// library. Cairn maps its raw bits to numbers itself (no std distributions,
/// whose results differ between implementations).
class CandidateRandom {
 public:
  explicit CandidateRandom(uint64_t seed) : state_(seed) {}

  /// Seeds a generator from several integers (seed, step, stone, restart),
  /// mixing each in turn so nearby inputs give unrelated streams.
  static CandidateRandom FromKeys(std::initializer_list<uint64_t> keys) {
    uint64_t h = 0x9E3779B97F4A7C15ULL;
    for (uint64_t k : keys) h = Mix(h ^ Mix(k + 0x632BE59BD9B4E019ULL));
    return CandidateRandom(h);
  }

  uint64_t NextBits() {
    state_ += 0x9E3779B97F4A7C15ULL;
    return Mix(state_);
  }
  /// Uniform in [0, 1) from the top 53 bits.
  double Uniform() { return static_cast<double>(NextBits() >> 11) * 0x1.0p-53; }
  /// Uniform in [low, high).
  double Uniform(double low, double high) { return low + (high - low) * Uniform(); }
  /// Uniform direction on the unit sphere (Archimedes: z uniform, angle uniform).
  Eigen::Vector3d UnitVector() {
    const double z = Uniform(-1.0, 1.0);
    const double phi = Uniform(0.0, 2.0 * M_PI);
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    return {r * std::cos(phi), r * std::sin(phi), z};
  }
  /// A standard normal deviate (Box–Muller on two uniforms).
  double Normal() {
    // 1 − U lies in (0, 1], so the logarithm is finite.
    const double u1 = 1.0 - Uniform();
    const double u2 = Uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
  }

 private:
  static uint64_t Mix(uint64_t z) {
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  uint64_t state_;
};

/// `pose` with a random error in the world frame: turned by the rotation
/// vector N(0, rotation_sigma²) per axis about `pivot` (a point in the pose's
/// own frame, e.g. the stone's centre of mass), then moved by
/// N(0, position_sigma²) per axis. Zero sigmas return `pose` and draw nothing.
inline Eigen::Isometry3d PerturbedPose(const Eigen::Isometry3d& pose, double position_sigma,
                                       double rotation_sigma, CandidateRandom& random,
                                       const Eigen::Vector3d& pivot = Eigen::Vector3d::Zero()) {
  if (position_sigma == 0.0 && rotation_sigma == 0.0) return pose;
  Eigen::Vector3d shift, rotation_vector;
  for (int k = 0; k < 3; ++k) shift[k] = position_sigma * random.Normal();
  for (int k = 0; k < 3; ++k) rotation_vector[k] = rotation_sigma * random.Normal();
  const double angle = rotation_vector.norm();
  const Eigen::Matrix3d turn =
      angle > 0.0 ? Eigen::AngleAxisd(angle, rotation_vector / angle).toRotationMatrix()
                  : Eigen::Matrix3d::Identity();
  const Eigen::Vector3d pivot_world = pose * pivot;
  Eigen::Isometry3d result = pose;
  result.linear() = turn * pose.linear();
  // The pivot stays where it was, then everything moves by the shift.
  result.translation() = pivot_world - result.linear() * pivot + shift;
  return result;
}

}  // namespace cairn::planning
