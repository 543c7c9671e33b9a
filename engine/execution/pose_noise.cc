#include "engine/execution/pose_noise.h"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "engine/core/error.h"

namespace cairn::execution {
namespace {

std::string Trim(const std::string& text) {
  const auto first = text.find_first_not_of(" \t");
  if (first == std::string::npos) return "";
  const auto last = text.find_last_not_of(" \t");
  return text.substr(first, last - first + 1);
}

// "2mm" → 0.002; "1deg" → 0.01745…; `units` maps suffix → factor.
double ParseQuantity(const std::string& whole, const std::string& key, const std::string& value,
                     const std::initializer_list<std::pair<const char*, double>>& units) {
  size_t used = 0;
  double number = 0.0;
  try {
    number = std::stod(value, &used);
  } catch (const std::exception&) {
    throw InputError("--noise '" + whole + "': " + key + "=" + value + " is not a number");
  }
  const std::string unit = Trim(value.substr(used));
  double factor = 0.0;
  std::string known;
  for (const auto& [name, scale] : units) {
    if (unit == name) factor = scale;
    known += known.empty() ? name : std::string(", ") + name;
  }
  if (factor == 0.0) {
    throw InputError("--noise '" + whole + "': " + key + "=" + value + " needs a unit (" + known +
                     ")");
  }
  if (!(number >= 0.0) || !std::isfinite(number)) {
    throw InputError("--noise '" + whole + "': " + key + "=" + value + " must be >= 0");
  }
  return number * factor;
}

}  // namespace

PoseNoise ParsePoseNoise(const std::string& text) {
  PoseNoise noise;
  const std::string whole = Trim(text);
  if (whole == "none" || whole == "0" || whole.empty()) return noise;
  std::stringstream stream(whole);
  std::string item;
  while (std::getline(stream, item, ',')) {
    item = Trim(item);
    const auto equals = item.find('=');
    if (equals == std::string::npos) {
      throw InputError("--noise '" + whole + "': '" + item + "' is not KEY=VALUE (pos=, rot=)");
    }
    const std::string key = Trim(item.substr(0, equals));
    const std::string value = Trim(item.substr(equals + 1));
    if (key == "pos") {
      noise.position_sigma =
          ParseQuantity(whole, key, value, {{"mm", 1e-3}, {"cm", 1e-2}, {"m", 1.0}});
    } else if (key == "rot") {
      noise.rotation_sigma =
          ParseQuantity(whole, key, value, {{"deg", M_PI / 180.0}, {"rad", 1.0}});
    } else {
      throw InputError("--noise '" + whole + "': unknown key '" + key + "' (pos=, rot=)");
    }
  }
  return noise;
}

std::string FormatPoseNoise(const PoseNoise& noise) {
  char buffer[96];
  std::snprintf(buffer, sizeof buffer, "pos=%gmm,rot=%gdeg",
                std::round(noise.position_sigma * 1e5) / 100.0,
                std::round(noise.rotation_sigma * 180.0 / M_PI * 100.0) / 100.0);
  return buffer;
}

Eigen::Isometry3d PerturbPose(const Eigen::Isometry3d& pose, const PoseNoise& noise,
                              planning::CandidateRandom& random, const Eigen::Vector3d& pivot) {
  return planning::PerturbedPose(pose, noise.position_sigma, noise.rotation_sigma, random, pivot);
}

double PositionDifference(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.translation() - b.translation()).norm();
}

double RotationDifference(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  const Eigen::AngleAxisd turn(a.linear().transpose() * b.linear());
  return std::abs(turn.angle());
}

}  // namespace cairn::execution
