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

 private:
  static uint64_t Mix(uint64_t z) {
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  uint64_t state_;
};

}  // namespace cairn::planning
