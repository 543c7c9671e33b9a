#include "engine/robot/grasp_cache.h"

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <nlohmann/json.hpp>

#include "engine/core/atomic_file.h"
#include "engine/core/content_hash.h"
#include "engine/core/error.h"
#include "engine/core/json_text.h"

namespace cairn::robot {
namespace {

using Json = nlohmann::json;
namespace fs = std::filesystem;

constexpr const char* kSchema = "cairn.grasps/1";
// Bump when ComputeGraspCandidates changes what it returns for the same
// input, so old caches are rebuilt instead of trusted.
constexpr int kGraspVersion = 1;

Json PoseJson(const Eigen::Isometry3d& pose) {
  Json out = Json::array();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) out.push_back(pose.matrix()(r, c));
  }
  return out;
}

Eigen::Isometry3d PoseFromJson(const Json& json) {
  if (!json.is_array() || json.size() != 12) throw std::runtime_error("stone_to_tcp: 12 numbers");
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c)
      pose.matrix()(r, c) = json.at(static_cast<size_t>(4 * r + c)).get<double>();
  }
  return pose;
}

Json SetJson(const GraspSet& set, const std::string& stone_key) {
  Json candidates = Json::array();
  for (const GraspCandidate& c : set.candidates) {
    Json contacts = Json::array();
    for (const Eigen::Vector3d& p : c.contacts) contacts.push_back({p.x(), p.y(), p.z()});
    const GraspQuality& q = c.quality;
    candidates.push_back({{"stone_to_tcp", PoseJson(c.stone_to_tcp)},
                          {"width", c.width},
                          {"contacts", contacts},
                          {"quality",
                           {{"friction_margin", q.friction_margin},
                            {"com_offset", q.com_offset},
                            {"gravity_torque", q.gravity_torque},
                            {"hold_margin", q.hold_margin},
                            {"contact_patch", q.contact_patch},
                            {"width_margin", q.width_margin},
                            {"score", q.score}}}});
  }
  return {{"stone_key", stone_key},
          {"reason", set.reason},
          {"evaluated", set.evaluated},
          {"seconds", set.seconds},
          {"candidates", candidates}};
}

// Throws (nlohmann or runtime_error) on a malformed entry.
GraspSet SetFromJson(const Json& entry) {
  GraspSet set;
  set.reason = entry.at("reason").get<std::string>();
  set.evaluated = WholeNumber(entry.at("evaluated"));
  set.seconds = entry.at("seconds").get<double>();
  for (const Json& c : entry.at("candidates")) {
    GraspCandidate candidate;
    candidate.stone_to_tcp = PoseFromJson(c.at("stone_to_tcp"));
    candidate.width = c.at("width").get<double>();
    for (const Json& p : c.at("contacts")) {
      candidate.contacts.emplace_back(p.at(0).get<double>(), p.at(1).get<double>(),
                                      p.at(2).get<double>());
    }
    const Json& q = c.at("quality");
    GraspQuality& quality = candidate.quality;
    quality.friction_margin = q.at("friction_margin").get<double>();
    quality.com_offset = q.at("com_offset").get<double>();
    quality.gravity_torque = q.at("gravity_torque").get<double>();
    quality.hold_margin = q.at("hold_margin").get<double>();
    quality.contact_patch = q.at("contact_patch").get<double>();
    quality.width_margin = q.at("width_margin").get<double>();
    quality.score = q.at("score").get<double>();
    set.candidates.push_back(std::move(candidate));
  }
  return set;
}

}  // namespace

const GraspSet& LibraryGrasps::Get(const std::string& id) const {
  auto it = by_id.find(id);
  if (it == by_id.end()) throw InputError("no grasps for stone '" + id + "'");
  return it->second;
}

fs::path DefaultGraspCachePath(const stones::StoneLibrary& library) {
  const fs::path folder = stones::LibraryCacheFolder(library);
  return folder.empty() ? folder : folder / "grasps.json";
}

std::string StoneGraspKey(const stones::Stone& stone) {
  ContentHash hash;
  const geometry::TriangleMesh& mesh = stone.mesh.empty() ? stone.simulation_mesh : stone.mesh;
  for (const Eigen::Vector3d& v : mesh.vertices) hash.Bytes(v.data(), 3 * sizeof(double));
  for (const Eigen::Vector3i& f : mesh.faces) {
    for (int i = 0; i < 3; ++i) hash.Int(f[i]);
  }
  for (const stones::ConvexPart& part : stone.collision_parts) {
    for (const Eigen::Vector3d& p : part.points) hash.Bytes(p.data(), 3 * sizeof(double));
  }
  hash.Bytes(stone.mass.center_of_mass.data(), 3 * sizeof(double));
  hash.Double(stone.mass.mass);
  return hash.Hex();
}

std::string GripperGraspKey(const Gripper& gripper, const GraspOptions& options) {
  ContentHash hash;
  hash.Int(kGraspVersion);
  hash.Int(static_cast<int>(gripper.kind));
  for (double v :
       {gripper.stroke, gripper.finger_width, gripper.finger_thickness, gripper.finger_depth,
        gripper.finger_spacing, gripper.palm_size.x(), gripper.palm_size.y(), gripper.palm_size.z(),
        gripper.friction, gripper.max_grip_force, gripper.max_payload}) {
    hash.Double(v);
  }
  hash.Int(options.closing_directions);
  hash.Int(options.approach_angles);
  for (double v : options.lateral_offsets) hash.Double(v);
  hash.Int(-1);
  for (double v : options.tip_depths) hash.Double(v);
  hash.Int(-1);
  for (double v : {options.sample_spacing, options.patch_band, options.palm_clearance}) {
    hash.Double(v);
  }
  hash.Int(options.approach_bins);
  hash.Int(options.keep_per_bin);
  return hash.Hex();
}

LibraryGrasps LoadOrComputeGrasps(const stones::StoneLibrary& library, const Gripper& gripper,
                                  const GraspOptions& options, const fs::path& cache) {
  const auto start = std::chrono::steady_clock::now();
  LibraryGrasps result;
  const std::string gripper_key = GripperGraspKey(gripper, options);
  Json stored;  // the cache's "stones", when it is ours and for this gripper
  std::error_code error;
  if (!cache.empty() && fs::is_regular_file(cache, error)) {
    Json root;
    bool ok = true;
    try {
      root = ParseJson(ReadFile(cache), "grasp cache '" + cache.string() + "'");
    } catch (const InputError& e) {
      result.warnings.push_back(std::string(e.what()) + "; rebuilding it");
      ok = false;
    }
    if (ok && !(root.is_object() && root.value("schema", Json()) == kSchema &&
                root.contains("stones") && root["stones"].is_object() &&
                root.contains("gripper_key") && root["gripper_key"].is_string())) {
      result.warnings.push_back("grasp cache '" + cache.string() + "' is not a " +
                                std::string(kSchema) + " file; rebuilding it");
      ok = false;
    }
    if (ok && root["gripper_key"].get<std::string>() == gripper_key) stored = root["stones"];
  }

  Json stones_json = Json::object();
  for (const stones::Stone& stone : library.stones()) {
    if (stone.status == stones::StoneStatus::kRefused) {
      GraspSet refused;
      refused.reason = "stone is refused: " + stone.refusal;
      result.by_id[stone.id] = refused;
      continue;
    }
    const std::string stone_key = StoneGraspKey(stone);
    bool have = false;
    if (stored.is_object() && stored.contains(stone.id)) {
      const Json& entry = stored[stone.id];
      try {
        if (entry.at("stone_key").get<std::string>() == stone_key) {
          result.by_id[stone.id] = SetFromJson(entry);
          have = true;
          ++result.loaded;
          stones_json[stone.id] = entry;
        }
      } catch (const std::exception& e) {
        result.warnings.push_back("grasp cache '" + cache.string() + "': stone '" + stone.id +
                                  "' is malformed (" + e.what() + "); recomputing it");
      }
    }
    if (have) continue;
    GraspSet set = ComputeGraspCandidates(stone, gripper, options);
    stones_json[stone.id] = SetJson(set, stone_key);
    result.by_id[stone.id] = std::move(set);
    ++result.computed;
  }
  if (!cache.empty() && (result.computed > 0 || !result.warnings.empty())) {
    fs::create_directories(cache.parent_path(), error);
    const Json root = {{"schema", kSchema}, {"gripper_key", gripper_key}, {"stones", stones_json}};
    WriteFileAtomically(cache, root.dump());
    result.written = true;
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace cairn::robot
