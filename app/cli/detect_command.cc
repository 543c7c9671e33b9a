// `cairn detect`: find the library's stones in a point cloud (Section III).
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "app/cli/commands.h"
#include "app/cli/model_cache.h"
#include "engine/core/atomic_file.h"
#include "engine/core/error.h"
#include "engine/perception/detector.h"
#include "engine/perception/frames.h"
#include "engine/perception/library_models.h"
#include "engine/perception/point_cloud.h"
#include "engine/perception/rgbd_io.h"
#include "engine/stones/stone_library.h"

namespace cairn::cli {
namespace {

struct DetectArgs {
  std::string scene;
  std::string library;
  std::string unit = "cm";
  std::string calib;
  std::string descriptor = "fpfh";
  std::string keypoints = "voxel";
  double min_inlier_ratio = 0.2;
  std::string output;
  ModelCacheArgs model_cache;
  std::string sensor = "d435";
  std::vector<std::string> models;
  std::string intrinsics;
  std::string color;
  std::string add_unknown;  ///< library folder the estimated stones are added to
  double density = 2600.0;  ///< kg/m³ of an estimated stone (granite, limestone ~2600-2700)
};

// "unknown-SCENE-1", … : the first id not yet in `library`.
std::string UnknownId(const stones::StoneLibrary& library, const std::string& scene, int& next) {
  std::string stem = std::filesystem::path(scene).stem().string();
  for (char& c : stem)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_') c = '_';
  for (;; ++next) {
    const std::string id = "unknown-" + stem + "-" + std::to_string(next);
    bool taken = false;
    for (const stones::Stone& stone : library.stones()) taken = taken || stone.id == id;
    if (!taken) return ++next, id;
  }
}

// The unknown objects as JSON and on stdout; with --add-unknown, those with
// an estimate become `estimated` stones of that library (ids in the JSON).
nlohmann::json ReportUnknowns(const DetectArgs& args, const perception::DetectionResult& result,
                              const perception::Calibration* calibration) {
  std::unique_ptr<stones::StoneLibrary> target;
  if (!args.add_unknown.empty()) {
    // A library folder is appended to; a new or empty folder becomes one. A
    // folder of someone's files is never turned into a library that hides them.
    const std::filesystem::path folder(args.add_unknown);
    std::error_code error;
    if (std::filesystem::is_regular_file(folder / "manifest.json", error)) {
      target = std::make_unique<stones::StoneLibrary>(stones::StoneLibrary::Load(folder));
    } else if (!std::filesystem::exists(folder, error) ||
               (std::filesystem::is_directory(folder, error) &&
                std::filesystem::is_empty(folder, error))) {
      target = std::make_unique<stones::StoneLibrary>(stones::StoneLibrary::FromStones({}));
    } else {
      throw InputError(args.add_unknown +
                       ": --add-unknown needs a stone library folder (with manifest.json) or a "
                       "new or empty folder");
    }
  }
  nlohmann::json unknowns = nlohmann::json::array();
  int next = 1, added = 0;
  for (const perception::UnknownObject& unknown : result.unknowns) {
    nlohmann::json entry{{"segment", unknown.segment}, {"points", unknown.points.size()}};
    if (!unknown.shape.valid) {
      entry["estimate"] = nullptr;
      entry["refusal"] = unknown.shape.refusal;
      std::printf("unknown object: %zu points, no shape estimate (%s)\n", unknown.points.size(),
                  unknown.shape.refusal.c_str());
      unknowns.push_back(entry);
      continue;
    }
    const perception::ShapeEstimate& shape = unknown.shape;
    const Eigen::Isometry3d pose =
        calibration ? calibration->ObjectInRobot(shape.pose) : shape.pose;
    entry["pose"] = perception::PoseToJson(pose);
    entry["method"] = perception::kShapeEstimationMethod;
    entry["volume_m3"] = shape.volume;
    entry["volume_range_m3"] = {shape.volume_low, shape.volume_high};
    entry["mass_kg"] = args.density * shape.volume;
    entry["mass_range_kg"] = {args.density * shape.volume_low, args.density * shape.volume_high};
    entry["extents_m"] = {shape.extents.x(), shape.extents.y(), shape.extents.z()};
    std::string added_as;
    if (target) {
      const std::string id = UnknownId(*target, args.scene, next);
      target->Add(perception::MakeEstimatedStone(id, shape, args.density, args.scene));
      entry["added_as"] = id;
      added_as = "; added as " + id;
      ++added;
    }
    const Eigen::Vector3d at = pose.translation();
    std::printf(
        "unknown object: %zu points at (%.3f, %.3f, %.3f) m, volume %.0f cm³ (%.0f-%.0f), mass "
        "%.2f kg (%.2f-%.2f) at %.0f kg/m³%s\n",
        unknown.points.size(), at.x(), at.y(), at.z(), 1e6 * shape.volume, 1e6 * shape.volume_low,
        1e6 * shape.volume_high, args.density * shape.volume, args.density * shape.volume_low,
        args.density * shape.volume_high, args.density, added_as.c_str());
    unknowns.push_back(entry);
  }
  if (target && added > 0) {
    target->Save(args.add_unknown);
    std::printf("%d estimated stone%s added to %s\n", added, added == 1 ? "" : "s",
                args.add_unknown.c_str());
  }
  return unknowns;
}

// A point cloud (PCD, PLY), or a depth PNG with its intrinsics (and colour).
perception::PointCloud ReadScene(const DetectArgs& args) {
  std::string extension = std::filesystem::path(args.scene).extension().string();
  for (char& c : extension) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (extension != ".png") {
    if (!args.intrinsics.empty() || !args.color.empty())
      throw InputError(args.scene + ": --intrinsics and --color are for a depth PNG scene");
    return perception::ReadPointCloud(args.scene);
  }
  if (args.intrinsics.empty())
    throw InputError(args.scene +
                     ": a depth image needs --intrinsics FILE (width, height, fx, fy, cx, cy, "
                     "depth_scale)");
  return perception::ReadDepthImage(args.scene, perception::ReadDepthIntrinsics(args.intrinsics),
                                    args.color);
}

void Run(const DetectArgs& args) {
  // Read the scene first: a bad file should fail before the library is loaded.
  const perception::PointCloud scene = ReadScene(args);
  if (const auto warning = perception::SceneScaleWarning(scene))
    std::fprintf(stderr, "cairn: warning: %s: %s\n", args.scene.c_str(), warning->c_str());
  perception::DetectorOptions options;
  options.descriptor = perception::ParseDescriptorMethod(args.descriptor);
  options.keypoints = perception::ParseKeypointMethod(args.keypoints);
  if (!(args.min_inlier_ratio >= 0.0 && args.min_inlier_ratio <= 1.0)) {
    throw InputError("--min-inlier-ratio " + std::to_string(args.min_inlier_ratio) +
                     " is not in [0, 1]");
  }
  options.min_inlier_ratio = args.min_inlier_ratio;
  options.sensor = perception::SensorPreset(args.sensor);
  std::unique_ptr<perception::Calibration> calibration;
  if (!args.calib.empty())
    calibration =
        std::make_unique<perception::Calibration>(perception::LoadCalibration(args.calib));

  // The models: the library's stones, and objects known only as point clouds.
  perception::Detector detector(options);
  std::filesystem::path cache;
  if (!args.library.empty()) {
    const stones::StoneLibrary library = stones::StoneLibrary::Open(args.library, args.unit);
    if (perception::AddLibraryModels(detector, library) == 0 && args.models.empty())
      throw InputError(args.library + ": no usable stones");
    cache = ModelCacheFolder(library, args.model_cache);
  } else if (!args.model_cache.off && !args.model_cache.folder.empty()) {
    cache = args.model_cache.folder;
  }
  for (const std::string& file : args.models) {
    const perception::PointCloud model = perception::ReadPointCloud(file);
    if (const auto warning = perception::ModelScaleWarning(model))
      std::fprintf(stderr, "cairn: warning: %s: %s\n", file.c_str(), warning->c_str());
    try {
      detector.AddModel(std::filesystem::path(file).stem().string(), model);
    } catch (const std::invalid_argument&) {
      throw InputError(file + ": a model named '" + std::filesystem::path(file).stem().string() +
                       "' is given twice");
    }
  }
  if (detector.model_count() == 0)
    throw InputError("no models: give --library DIR or --model FILE");
  const perception::PreparationReport preparation = PrepareModels(detector, cache);
  const perception::DetectionResult result = detector.Detect(scene);

  nlohmann::json detections = nlohmann::json::array();
  for (const auto& d : result.detections) {
    const Eigen::Isometry3d pose = calibration ? calibration->ObjectInRobot(d.pose) : d.pose;
    detections.push_back({{"stone", d.stone_id},
                          {"pose", perception::PoseToJson(pose)},
                          {"fitness", d.fitness},
                          {"inlier_rmse", d.inlier_rmse},
                          {"inlier_ratio", d.inlier_ratio},
                          {"free_space_violation", d.free_space_violation}});
    std::printf("%s  fitness %.3f  inlier RMSE %.2f mm  inlier ratio %.3f\n", d.stone_id.c_str(),
                d.fitness, 1000.0 * d.inlier_rmse, d.inlier_ratio);
  }
  const nlohmann::json unknowns = ReportUnknowns(args, result, calibration.get());
  const nlohmann::json json = {{"schema", "cairn.detections/1"},
                               {"scene", args.scene},
                               {"library", args.library},
                               {"models", args.models},
                               {"frame", calibration ? "robot" : "camera"},
                               {"pose", "the stone's mesh-file frame, metres"},
                               {"keypoints", perception::ToString(options.keypoints)},
                               {"descriptor", perception::ToString(options.descriptor)},
                               {"min_inlier_ratio", options.min_inlier_ratio},
                               {"seconds", result.timings.total},
                               {"detections", detections},
                               {"unknown_objects", unknowns}};
  if (!args.output.empty()) WriteFileAtomically(args.output, json.dump(2) + "\n");
  std::printf("%zu stone%s found, %zu unknown object%s, in %zu segment%s (%.3f s; %s)\n",
              result.detections.size(), result.detections.size() == 1 ? "" : "s",
              result.unknowns.size(), result.unknowns.size() == 1 ? "" : "s",
              static_cast<std::size_t>(result.segments), result.segments == 1 ? "" : "s",
              result.timings.total, DescribePreparation(preparation).c_str());
}

const CommandRegistration kRegistration(50, [](CLI::App& root) {
  auto args = std::make_shared<DetectArgs>();
  CLI::App* cmd =
      root.add_subcommand("detect", "Find the library's stones in a point cloud (PCD or PLY)");
  cmd->add_option("--scene", args->scene,
                  "The workspace: a point cloud (.pcd or .ply, metres, camera frame) or a 16-bit "
                  "depth image (.png, with --intrinsics)")
      ->required();
  cmd->add_option("--intrinsics", args->intrinsics,
                  "Intrinsics JSON of a depth PNG scene: width, height, intrinsic_matrix (or "
                  "fx fy cx cy), depth_scale (units per metre, default 1000)");
  cmd->add_option("--color", args->color,
                  "The colour PNG of a depth PNG scene (registered to depth; checked, not used)");
  cmd->add_option("--library", args->library,
                  "Stone library folder (manifest.json, or mesh files); needed unless --model");
  cmd->add_option("--model", args->models,
                  "An object known as a point cloud (.pcd/.ply, metres, its own frame), found "
                  "as its file's stem; repeatable, alone or with --library");
  cmd->add_option("--unit", args->unit, "Unit of the mesh files when the folder has no manifest")
      ->capture_default_str();
  cmd->add_option(
      "--calib", args->calib,
      "Calibration JSON {camera_to_tool, tool_pose}: report poses in the robot frame (Eq. 1)");
  cmd->add_option("--descriptor", args->descriptor, "Local descriptor: fpfh, shot or rops")
      ->capture_default_str();
  cmd->add_option("--keypoints", args->keypoints, "Keypoints: voxel or iss")->capture_default_str();
  cmd->add_option("--min-inlier-ratio", args->min_inlier_ratio,
                  "Share of a model the scene must show")
      ->capture_default_str();
  cmd->add_option("-o,--output", args->output, "Write the detections as JSON");
  AddModelCacheOptions(cmd, args->model_cache);
  cmd->add_option("--sensor", args->sensor,
                  "The camera the scene came from (its models are prepared as it sees): d435, "
                  "structured-light, tof or perfect")
      ->capture_default_str();
  cmd->add_option("--add-unknown", args->add_unknown,
                  "Add each unknown object with a shape estimate to this library folder "
                  "(created if missing) as an `estimated` stone");
  cmd->add_option("--density", args->density, "kg/m³ for the mass of unknown objects")
      ->capture_default_str()
      ->check(CLI::Range(100.0, 20000.0));
  cmd->callback([args] { Run(*args); });
});

}  // namespace
}  // namespace cairn::cli
