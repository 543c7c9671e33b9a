// `cairn bench detect`: the detector over seeded synthetic scenes of scanned
// stones, beside Open3D's FPFH + RANSAC + ICP on the same scenes.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <iostream>
#include <memory>
#include <string>

#include "app/cli/commands.h"
#include "app/cli/model_cache.h"
#include "engine/core/error.h"
#include "engine/execution/twin_loop.h"
#include "engine/perception/detection_benchmark.h"
#include "engine/perception/detector.h"
#include "engine/perception/synthetic_scene.h"
#if CAIRN_HAVE_OPEN3D
#include "engine/perception/open3d/open3d_baseline.h"
#endif

namespace cairn::cli {
namespace {

struct BenchDetectArgs {
  std::string library = CAIRN_SOURCE_DIR "/../shared/stones/scanned/clean";
  std::string unit = "cm";
  int scenes = 20;
  int min_stones = 4;
  int max_stones = 6;
  unsigned long long seed = 1;
  std::string descriptor = "fpfh";
  std::string keypoints = "voxel";
  bool baseline = true;
  bool verbose = false;
  bool log = false;
  perception::DetectorOptions detector;  // tuning knobs exposed below
  ModelCacheArgs model_cache;
  std::string sensor = "d435";
  int unscanned = 0;  ///< stones per scene the detector has no model of
  int held_out = 10;  ///< library stones left out of the detector for them
};

// The library's usable stones split into those the detector knows and a
// seeded set of `held_out` it never sees (the unscanned stones), by id.
struct HeldOut {
  std::vector<std::string> known, unscanned;
};
HeldOut SplitLibrary(const stones::StoneLibrary& library, int held_out, unsigned long long seed) {
  std::vector<std::string> usable;
  for (const stones::Stone& stone : library.stones())
    if (stone.status != stones::StoneStatus::kRefused) usable.push_back(stone.id);
  if (held_out < 1 || held_out >= static_cast<int>(usable.size()))
    throw InputError("--held-out " + std::to_string(held_out) + ": need 1 to " +
                     std::to_string(usable.size() - 1) + " of the library's " +
                     std::to_string(usable.size()) + " usable stones");
  HeldOut split;
  std::vector<bool> out(usable.size(), false);
  for (int i : execution::DrawPool(static_cast<int>(usable.size()), held_out, seed ^ 0x5EEDULL))
    out[static_cast<std::size_t>(i)] = true;
  for (std::size_t i = 0; i < usable.size(); ++i)
    (out[i] ? split.unscanned : split.known).push_back(usable[i]);
  return split;
}

// The stones of scene `seed`: `count` in all, `unscanned` of them from the
// held-out set (seeded draws from each set).
std::vector<stones::Stone> SceneStones(const stones::StoneLibrary& library, const HeldOut& split,
                                       int count, int unscanned, unsigned long long seed) {
  std::vector<stones::Stone> chosen;
  const std::vector<int> known = execution::DrawPool(static_cast<int>(split.known.size()),
                                                     count - unscanned, seed ^ 0x4B4EULL);
  const std::vector<int> unknown =
      execution::DrawPool(static_cast<int>(split.unscanned.size()), unscanned, seed ^ 0x554EULL);
  for (int i : known) chosen.push_back(library.Get(split.known[static_cast<std::size_t>(i)]));
  for (int i : unknown) chosen.push_back(library.Get(split.unscanned[static_cast<std::size_t>(i)]));
  return chosen;
}

// The p-quantile of `values` (nearest rank; 0 for none).
double Percentile(std::vector<double> values, double p) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const auto rank =
      static_cast<std::size_t>(std::lround(p * static_cast<double>(values.size() - 1)));
  return values[std::min(rank, values.size() - 1)];
}

void PrintUnknownSummary(const std::vector<perception::UnknownScore>& scores) {
  int expected = 0, reported = 0, known_as_unknown = 0, false_unknowns = 0, bracketed = 0;
  std::vector<double> ratios, errors, centroid;
  for (const auto& s : scores) {
    expected += s.expected;
    reported += s.reported;
    known_as_unknown += s.known_as_unknown;
    false_unknowns += s.false_unknowns;
    bracketed += s.bracketed;
    for (double r : s.volume_ratios) {
      ratios.push_back(r);
      errors.push_back(std::abs(r - 1.0));
    }
    centroid.insert(centroid.end(), s.centroid_errors.begin(), s.centroid_errors.end());
  }
  std::printf(
      "%-28s reported %d/%d  known stones reported unknown %d  false unknowns %d  median volume "
      "estimate/true %.3f (10-90 %%: %.3f-%.3f)  median |volume error| %.1f%%  true volume in "
      "[low, high] %d/%zu  median centroid error %.1f mm\n",
      "unscanned stones", reported, expected, known_as_unknown, false_unknowns,
      perception::Median(ratios), Percentile(ratios, 0.1), Percentile(ratios, 0.9),
      100.0 * perception::Median(errors), bracketed, ratios.size(),
      1000.0 * perception::Median(centroid));
}

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

void PrintSummary(const perception::BenchmarkSummary& s) {
  std::printf(
      "%-28s recall %5.1f%% (%d/%d)  false positives %d  median rotation %.2f deg  median "
      "translation %.2f mm "
      "(origin %.2f mm)  median time %.3f s/scene (max %.3f)  model preparation %.1f s\n",
      s.method.c_str(), 100.0 * s.recall, s.found, s.expected, s.false_positives,
      s.median_rotation_deg, 1000.0 * s.median_translation_m,
      1000.0 * s.median_origin_translation_m, s.median_seconds, s.max_seconds,
      s.preparation_seconds);
}

void Run(const BenchDetectArgs& args) {
  if (args.min_stones < 1 || args.max_stones < args.min_stones)
    throw InputError("--min-stones/--max-stones: need 1 <= min <= max");
  const perception::SensorModel sensor = perception::SensorPreset(args.sensor);
  std::printf("sensor %s: %s\n", sensor.name.c_str(), sensor.description.c_str());
  const auto load_start = std::chrono::steady_clock::now();
  const stones::StoneLibrary library = stones::StoneLibrary::Open(args.library, args.unit);
  std::printf("library %s: %zu stones (loaded in %.1f s)\n", args.library.c_str(),
              library.stones().size(), Seconds(load_start));

  perception::DetectorOptions options = args.detector;
  options.descriptor = perception::ParseDescriptorMethod(args.descriptor);
  options.keypoints = perception::ParseKeypointMethod(args.keypoints);
  options.log = args.log;
  options.sensor = sensor;
  perception::Detector detector(options);
  HeldOut split;
  if (args.unscanned > 0) {
    if (args.unscanned > args.min_stones)
      throw InputError("--unscanned " + std::to_string(args.unscanned) +
                       " is more than --min-stones " + std::to_string(args.min_stones));
    split = SplitLibrary(library, args.held_out, args.seed);
    std::string ids;
    for (const std::string& id : split.unscanned) ids += (ids.empty() ? "" : " ") + id;
    std::printf("unscanned: %d stones per scene from %d left out of the detector (%s)\n",
                args.unscanned, args.held_out, ids.c_str());
  }
  const perception::PreparationReport preparation_report =
      PrepareLibraryModels(detector, library, args.library, args.model_cache, split.unscanned);
  std::printf("%s\n", DescribePreparation(preparation_report).c_str());
  const double preparation = preparation_report.seconds;
  auto start = std::chrono::steady_clock::now();

#if CAIRN_HAVE_OPEN3D
  std::unique_ptr<perception::Open3dBaseline> baseline;
  double baseline_preparation = 0.0;
  if (args.baseline) {
    start = std::chrono::steady_clock::now();
    baseline =
        std::make_unique<perception::Open3dBaseline>(library, perception::Open3dBaselineOptions{});
    baseline_preparation = Seconds(start);
  }
#else
  if (args.baseline)
    std::printf("Open3D baseline: not built (Open3D was not found at configure time)\n");
#endif

  std::vector<perception::SceneScore> ours, theirs;
  std::vector<perception::UnknownScore> unknown_scores;
  std::vector<double> cpu_seconds;
  for (int i = 0; i < args.scenes; ++i) {
    perception::SyntheticSceneOptions scene_options;
    scene_options.seed = args.seed + static_cast<unsigned long long>(i);
    scene_options.intrinsics = sensor.intrinsics;
    scene_options.noise = sensor.noise;
    scene_options.stones =
        args.min_stones +
        static_cast<int>(scene_options.seed % (args.max_stones - args.min_stones + 1));
    // With unscanned stones the scene's stones are drawn from both sets; the
    // known ones are scored as always, the unscanned ones as unknown objects.
    std::vector<stones::Stone> drawn;
    if (args.unscanned > 0)
      drawn = SceneStones(library, split, scene_options.stones, args.unscanned, scene_options.seed);
    const perception::SyntheticScene scene =
        perception::SynthesizeScene(args.unscanned > 0 ? drawn : library.stones(), scene_options);
    perception::SyntheticScene known_scene = scene;
    known_scene.stones.erase(std::remove_if(known_scene.stones.begin(), known_scene.stones.end(),
                                            [&](const perception::SceneStone& s) {
                                              return std::find(split.unscanned.begin(),
                                                               split.unscanned.end(),
                                                               s.id) != split.unscanned.end();
                                            }),
                             known_scene.stones.end());

    if (args.log) {
      std::vector<std::pair<std::string, Eigen::Isometry3d>> truth;
      for (const auto& s : scene.stones) truth.emplace_back(s.id, s.pose_camera);
      detector.SetDiagnosticTruth(truth);
      std::fprintf(stderr, "=== scene %d (seed %llu)\n", i,
                   static_cast<unsigned long long>(scene_options.seed));
    }
    start = std::chrono::steady_clock::now();
    const std::clock_t cpu_start = std::clock();
    const perception::DetectionResult result = detector.Detect(scene.cloud);
    const double cpu = static_cast<double>(std::clock() - cpu_start) / CLOCKS_PER_SEC;
    perception::SceneScore score =
        perception::ScoreScene(known_scene, result.detections, library.stones());
    score.seconds = Seconds(start);
    if (args.unscanned > 0)
      unknown_scores.push_back(
          perception::ScoreUnknowns(scene, result.unknowns, split.unscanned, library.stones()));
    cpu_seconds.push_back(cpu);
    ours.push_back(score);
    std::printf("scene %2d (seed %llu, %d stones): cairn %d/%d found, %d FP, %.3f s (cpu %.3f s)",
                i, static_cast<unsigned long long>(scene_options.seed), scene_options.stones,
                score.found, score.expected, score.false_positives, score.seconds, cpu);
#if CAIRN_HAVE_OPEN3D
    if (baseline) {
      start = std::chrono::steady_clock::now();
      const auto detections = baseline->Detect(scene.cloud);
      perception::SceneScore base = perception::ScoreScene(scene, detections, library.stones());
      base.seconds = Seconds(start);
      theirs.push_back(base);
      std::printf(" | open3d %d/%d found, %d FP, %.3f s", base.found, base.expected,
                  base.false_positives, base.seconds);
    }
#endif
    std::printf("\n");
    if (args.verbose) {
      for (const auto& s : scene.stones) {
        std::printf("    truth %s visible %.2f (%d px)\n", s.id.c_str(), s.visible_share,
                    s.visible_pixels);
      }
      for (const auto& u : result.unknowns) {
        const Eigen::Vector3d c = u.shape.pose.translation();
        if (u.shape.valid)
          std::printf(
              "    unknown object: %zu points at (%.3f, %.3f, %.3f) m, volume %.0f cm³ [%.0f, "
              "%.0f]\n",
              u.points.size(), c.x(), c.y(), c.z(), 1e6 * u.shape.volume, 1e6 * u.shape.volume_low,
              1e6 * u.shape.volume_high);
        else
          std::printf("    unknown object: %zu points, no estimate (%s)\n", u.points.size(),
                      u.shape.refusal.c_str());
      }
      for (const auto& d : result.detections) {
        std::printf(
            "    found %s fitness %.3f rmse %.2f mm inlier ratio %.3f free-space violation %.3f\n",
            d.stone_id.c_str(), d.fitness, 1000 * d.inlier_rmse, d.inlier_ratio,
            d.free_space_violation);
      }
      std::printf(
          "    timings: segmentation %.3f features %.3f matching %.3f refinement %.3f (segments "
          "%d)\n",
          result.timings.segmentation, result.timings.features, result.timings.matching,
          result.timings.refinement, result.segments);
    }
    std::fflush(stdout);
  }
  std::printf("\n%d scenes of %d-%d stones, library of %zu\n", args.scenes, args.min_stones,
              args.max_stones, library.stones().size());
  PrintSummary(perception::Summarize(
      std::string("cairn (") + args.keypoints + "+" + args.descriptor + ")", ours, preparation));
  std::printf(
      "%-28s median cpu time %.3f s/scene (all threads; wall time above depends on the machine's "
      "load)\n",
      "", perception::Median(cpu_seconds));
  if (args.unscanned > 0) PrintUnknownSummary(unknown_scores);
#if CAIRN_HAVE_OPEN3D
  if (baseline)
    PrintSummary(perception::Summarize("open3d fpfh+ransac+icp", theirs, baseline_preparation));
#endif
}

const CommandRegistration kRegistration(900, [](CLI::App& root) {
  auto args = std::make_shared<BenchDetectArgs>();
  CLI::App* cmd = BenchGroup(root).add_subcommand(
      "detect", "Detection recall, accuracy and speed on synthetic scenes");
  cmd->add_option("--library", args->library, "Stone library folder (manifest.json, or mesh files)")
      ->capture_default_str();
  cmd->add_option("--unit", args->unit, "Unit of the mesh files when DIR has no manifest")
      ->capture_default_str();
  cmd->add_option("--scenes", args->scenes, "Number of scenes")->capture_default_str();
  cmd->add_option("--min-stones", args->min_stones, "Fewest stones per scene")
      ->capture_default_str();
  cmd->add_option("--max-stones", args->max_stones, "Most stones per scene")->capture_default_str();
  cmd->add_option("--seed", args->seed, "Seed of the first scene")->capture_default_str();
  cmd->add_option("--descriptor", args->descriptor, "fpfh, shot or rops")->capture_default_str();
  cmd->add_option("--keypoints", args->keypoints, "voxel or iss")->capture_default_str();
  cmd->add_flag("!--no-baseline", args->baseline, "Skip the Open3D baseline");
  cmd->add_flag("-v,--verbose", args->verbose, "Per-scene truth and detections");
  cmd->add_flag("--log", args->log, "The detector's per-segment diagnostics on stderr");
  AddModelCacheOptions(cmd, args->model_cache);
  cmd->add_option("--sensor", args->sensor,
                  "The scenes' camera: d435, structured-light, tof or perfect")
      ->capture_default_str();
  cmd->add_option("--unscanned", args->unscanned,
                  "Stones per scene the detector has no model of (scored as unknown objects)")
      ->capture_default_str();
  cmd->add_option("--held-out", args->held_out,
                  "Library stones left out of the detector for --unscanned (seeded)")
      ->capture_default_str();
  auto& d = args->detector;
  cmd->add_option("--neighbours", d.neighbours, "Descriptor-space neighbours per scene keypoint")
      ->capture_default_str();
  cmd->add_option("--candidates", d.candidate_models, "Models per segment given to grouping")
      ->capture_default_str();
  cmd->add_option("--coarse-hypotheses", d.coarse_hypotheses,
                  "Transforms per segment given a quick ICP")
      ->capture_default_str();
  cmd->add_option("--hypotheses", d.hypotheses, "b: hypotheses per segment refined and verified")
      ->capture_default_str();
  cmd->add_option("--voxel", d.segmentation.voxel_size, "Working resolution, m")
      ->capture_default_str();
  cmd->add_option("--keypoint-voxel", d.keypoint_voxel, "Scene keypoint spacing, m")
      ->capture_default_str();
  cmd->add_option("--model-keypoint-voxel", d.model_keypoint_voxel,
                  "Model keypoint spacing, m (0: all points)")
      ->capture_default_str();
  cmd->add_option("--descriptor-radius", d.descriptor_radius, "Descriptor support radius, m")
      ->capture_default_str();
  cmd->add_option("--quick-icp-iterations", d.quick_icp_iterations,
                  "ICP iterations per coarse hypothesis")
      ->capture_default_str();
  cmd->add_option("--icp-iterations", d.icp_iterations, "ICP iterations per refined hypothesis")
      ->capture_default_str();
  cmd->add_option("--icp-max-distance", d.icp_max_distance,
                  "First ICP stage's correspondence distance, m")
      ->capture_default_str();
  cmd->add_option("--gc-size", d.gc_size, "Geometric consistency tolerance, m")
      ->capture_default_str();
  cmd->add_option("--min-inlier-ratio", d.min_inlier_ratio, "Verification threshold")
      ->capture_default_str();
  cmd->add_option("--normal-radius", d.normal_radius, "Normal estimation radius, m")
      ->capture_default_str();
  cmd->add_option("--model-views", d.model_views,
                  "Rendered views per model for its descriptors (0: whole surface)")
      ->capture_default_str();
  cmd->add_option("--groups-per-model", d.groups_per_model,
                  "Largest consistent groups per model that give a transform")
      ->capture_default_str();
  cmd->add_option("--voted-models-kept", d.voted_models_kept,
                  "Most-voted models whose best transform always gets a quick ICP")
      ->capture_default_str();
  cmd->add_option("--max-free-space-violation", d.max_free_space_violation,
                  "Share of a model's points the camera may have seen through")
      ->capture_default_str();
  cmd->add_option("--max-rmse", d.max_rmse, "Largest inlier RMSE of a detection, m")
      ->capture_default_str();
  cmd->add_option("--threads", d.threads, "Detector threads")->capture_default_str();
  cmd->callback([args] { Run(*args); });
});

}  // namespace
}  // namespace cairn::cli
