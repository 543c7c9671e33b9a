#include "engine/perception/frames.h"

#include <cmath>

#include "engine/core/atomic_file.h"
#include "engine/core/error.h"
#include "engine/core/json_text.h"

namespace cairn::perception {

nlohmann::json PoseToJson(const Eigen::Isometry3d& pose) {
  Eigen::Quaterniond q(pose.linear());
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();  // one canonical sign
  const Eigen::Vector3d t = pose.translation();
  return {{"position", {t.x(), t.y(), t.z()}}, {"quaternion", {q.w(), q.x(), q.y(), q.z()}}};
}

Eigen::Isometry3d PoseFromJson(const nlohmann::json& json, const std::string& what) {
  auto numbers = [&](const char* key, std::size_t n) {
    if (!json.is_object() || !json.contains(key) || !json[key].is_array() ||
        json[key].size() != n) {
      throw InputError(what + ": '" + key + "' must be an array of " + std::to_string(n) +
                       " numbers");
    }
    std::vector<double> values;
    for (const auto& v : json[key]) {
      if (!v.is_number() || !std::isfinite(v.get<double>()))
        throw InputError(what + ": '" + key + "' holds a non-number");
      values.push_back(v.get<double>());
    }
    return values;
  };
  const auto p = numbers("position", 3);
  const auto q = numbers("quaternion", 4);
  Eigen::Quaterniond quaternion(q[0], q[1], q[2], q[3]);
  if (quaternion.norm() < 1e-9) throw InputError(what + ": 'quaternion' is zero");
  quaternion.normalize();
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = quaternion.toRotationMatrix();
  pose.translation() = Eigen::Vector3d(p[0], p[1], p[2]);
  return pose;
}

Calibration LoadCalibration(const std::filesystem::path& path) {
  const std::string name = path.string();
  const std::string text = ReadFile(path);
  const nlohmann::json json = ParseJson(text, name);
  if (!json.is_object()) throw InputError(name + ": expected a JSON object");
  for (const char* key : {"camera_to_tool", "tool_pose"}) {
    if (!json.contains(key)) throw InputError(name + ": missing '" + key + "'");
  }
  Calibration calibration;
  calibration.camera_to_tool = PoseFromJson(json["camera_to_tool"], name + ": camera_to_tool");
  calibration.tool_pose = PoseFromJson(json["tool_pose"], name + ": tool_pose");
  return calibration;
}

void SaveCalibration(const std::filesystem::path& path, const Calibration& calibration) {
  const nlohmann::json json = {{"camera_to_tool", PoseToJson(calibration.camera_to_tool)},
                               {"tool_pose", PoseToJson(calibration.tool_pose)}};
  WriteFileAtomically(path, json.dump(2) + "\n");
}

}  // namespace cairn::perception
