// `cairn simulate`: the digital twin. Runs the paper's closed loop (detect →
// plan → place → measure → judge) with a simulated robot and sensor over the
// protocol of Furrer et al. 2017 (runs of 4 stones drawn from 6) and writes
// results.json, tables, the Fig. 7-like cost plot and a render of each tower;
// `--sweep` repeats it over a grid of placement noise (docs/digital-twin.md).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "app/cli/commands.h"
#include "engine/core/atomic_file.h"
#include "engine/core/error.h"
#include "engine/core/text.h"
#include "engine/execution/detector_measurement.h"
#include "engine/execution/measurement.h"
#include "engine/execution/plan_cell.h"
#include "engine/execution/pose_noise.h"
#include "engine/execution/reality_world.h"
#include "engine/execution/twin_loop.h"
#include "engine/execution/twin_report.h"
#include "engine/perception/library_models.h"
#include "engine/physics/world.h"
#include "engine/planning/parameters.h"
#include "engine/planning/plan.h"
#include "engine/planning/stackability.h"
#include "engine/robot/camera_view.h"
#include "engine/robot/cell.h"
#include "engine/robot/grasp.h"
#include "engine/robot/sim_arm_driver.h"
#include "engine/stones/stone_library.h"
#include "ui/render/figures.h"

namespace cairn::cli {
namespace {

namespace fs = std::filesystem;
using execution::RunRecord;
using execution::TwinSettings;
using nlohmann::json;

struct SimulateArgs {
  std::string library;
  std::string plan;  // follow this approved plan (the pool is its cell)
  std::string unit = "cm";
  int pool = 6;
  std::string pool_ids;
  std::string pool_select = "stackable";
  int stones = 4;
  int runs = 11;
  int only_run = 0;  // 1..runs: only this run of the protocol, as it runs in the whole one
  unsigned long long seed = 1;
  std::string noise = "pos=2mm,rot=1deg";
  std::string measure = "detect";
  std::string measure_noise = "pos=1mm,rot=0.5deg";
  std::string sensor = "d435";
  std::string mismatch = "none";
  std::string reality = "bullet";
  std::string preset = "default";
  std::vector<std::string> sets;
  double release_height = 0.002;
  double impact_force = 4.0;
  int threads = 0;
  std::string output;
  bool no_render = false;
  bool no_verify = false;
  bool lookahead = false;
  bool greedy = false;
  bool sweep = false;
  std::string sweep_positions = "0,2,5";
  std::string sweep_rotations = "0,1,3";
  int sweep_runs = 0;
  std::vector<std::string> unscanned;  // pool stones the detector has no model of
  std::string cell;                    // the robot cell: stones in its tray, its arm in the loop
  std::string carry = "arm";           // with --cell: arm, or kinematic (the stone alone)
};

std::vector<double> ParseNumberList(const std::string& text, const std::string& option) {
  std::vector<double> values;
  std::stringstream stream(text);
  std::string item;
  while (std::getline(stream, item, ',')) {
    size_t used = 0;
    double value = -1.0;
    try {
      value = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != item.size() || !(value >= 0.0)) {
      throw InputError(option + " '" + text + "': '" + item + "' is not a number >= 0");
    }
    values.push_back(value);
  }
  if (values.empty()) throw InputError(option + " is empty");
  return values;
}

// The stones a protocol draws from: --pool-ids, or --pool usable stones,
// the most stackable ones or drawn by the seed (--pool-select). With a robot
// cell (`gripper`), only stones its gripper can hold are drawn: the first
// --pool of that order that have a grasp candidate the gripper can take from
// above as the tray has them, on the broad face (a stone too heavy or too
// wide for it, or one it can only pinch across its thickness, could be
// stacked by no arm, so comparing the arm with the kinematic carry on it
// would measure the gripper, not the arm).
std::vector<const stones::Stone*> ChoosePool(const stones::StoneLibrary& library,
                                             const SimulateArgs& args, const planning::Plan* plan,
                                             const execution::RealityOptions& reality,
                                             const robot::Gripper* gripper) {
  if (plan != nullptr) {  // the cell `cairn execute` builds the plan in
    return execution::CellStonesForPlan(*plan, library, args.plan, args.library,
                                        execution::TableSlots(reality));
  }
  std::vector<const stones::Stone*> usable;
  for (const stones::Stone& stone : library.stones()) {
    if (stone.status != stones::StoneStatus::kRefused) usable.push_back(&stone);
  }
  std::vector<const stones::Stone*> pool;
  if (!args.pool_ids.empty()) {
    std::stringstream stream(args.pool_ids);
    std::string id;
    while (std::getline(stream, id, ',')) {
      const stones::Stone& stone = library.Get(id);
      if (stone.status == stones::StoneStatus::kRefused) {
        throw InputError("--pool-ids: stone '" + id + "' was refused: " + stone.refusal);
      }
      pool.push_back(&stone);
    }
    if (static_cast<int>(pool.size()) < args.stones) {
      throw InputError("--pool-ids names " + std::to_string(pool.size()) +
                       " stones, fewer than --stones " + std::to_string(args.stones));
    }
    return pool;
  }
  if (static_cast<int>(usable.size()) < args.pool) {
    throw InputError(args.library + ": " + std::to_string(usable.size()) +
                     " usable stones, fewer than --pool " + std::to_string(args.pool));
  }
  // Every usable stone in the order of --pool-select; the pool is its prefix
  // (DrawPool's order does not depend on how many are drawn).
  const int all = static_cast<int>(usable.size());
  std::vector<int> order;
  if (args.pool_select == "stackable") {
    const planning::PlanningContext context(usable, planning::PlannerParameters::Default());
    order = planning::MostStackable(context, all);
  } else {
    order = execution::DrawPool(all, all, args.seed);
  }
  for (int index : order) {
    if (static_cast<int>(pool.size()) == args.pool) break;
    const stones::Stone* stone = usable[static_cast<size_t>(index)];
    if (gripper != nullptr) {
      const robot::GraspSet grasps = robot::ComputeGraspCandidates(*stone, *gripper);
      if (grasps.candidates.empty()) {
        std::cerr << "cairn simulate: --cell: leaving out " << stone->id
                  << ", which the gripper cannot hold: " << grasps.reason << "\n";
        continue;
      }
      const auto body = physics::StoneBodyModel::FromStone(
          *stone, planning::PlannerParameters::Default().collision_margin);
      if (const std::string why =
              robot::PickableAsItLies(grasps, execution::LyingRotation(*body, 0.0));
          !why.empty()) {
        std::cerr << "cairn simulate: --cell: leaving out " << stone->id
                  << ", which the gripper cannot take from the tray (on its broad face): " << why
                  << "\n";
        continue;
      }
    }
    pool.push_back(stone);
  }
  if (static_cast<int>(pool.size()) < args.pool) {
    throw InputError(args.library + ": only " + std::to_string(pool.size()) +
                     " stones the cell's gripper can hold, fewer than --pool " +
                     std::to_string(args.pool));
  }
  return pool;
}

/// One protocol (a noise setting) into one folder.
struct ProtocolResult {
  std::vector<RunRecord> runs;
  execution::TwinSummary summary;
};

class ProtocolWriter {
 public:
  ProtocolWriter(fs::path folder, json header)
      : folder_(std::move(folder)), header_(std::move(header)) {}

  // results.json with every run so far, the current one included: written
  // atomically after every step, so the folder is complete at any moment.
  void WriteResults(const std::vector<RunRecord>& runs, const std::optional<RunRecord>& current,
                    int requested, int total_runs) const {
    json document = header_;
    json list = json::array();
    for (const RunRecord& run : runs) list.push_back(execution::RunToJson(run));
    if (current) list.push_back(execution::RunToJson(*current));
    document["runs"] = list;
    document["finished"] = static_cast<int>(runs.size()) == total_runs && !current;
    document["summary"] = execution::SummaryToJson(execution::Summarize(runs, requested));
    WriteFileAtomically(folder_ / "results.json", document.dump(2) + "\n");
  }
  const fs::path& folder() const { return folder_; }

 private:
  fs::path folder_;
  json header_;
};

ProtocolResult RunProtocol(const SimulateArgs& args, const TwinSettings& settings,
                           const std::vector<const stones::Stone*>& pool,
                           execution::SceneMeasurement& sensor, const fs::path& folder,
                           const json& header, render::TowerRenderer* towers, bool print,
                           const planning::Plan* plan, const robot::SimArmOptions* arm) {
  fs::create_directories(folder);
  const ProtocolWriter writer(folder, header);
  const auto subsets = execution::ProtocolSubsets(
      static_cast<int>(pool.size()), plan != nullptr ? static_cast<int>(pool.size()) : args.stones,
      args.runs, args.seed);
  ProtocolResult result;
  std::vector<std::string> render_problems;
  const int total_runs = args.only_run > 0 ? 1 : args.runs;
  writer.WriteResults(result.runs, std::nullopt, settings.count, total_runs);
  if (print) {
    std::cout << "run  stacked  costs of the placements (F: failed)        time    outcome\n";
  }
  for (int r = 0; r < args.runs; ++r) {
    if (args.only_run > 0 && r != args.only_run - 1) continue;
    std::vector<const stones::Stone*> run_stones;
    for (int index : subsets[static_cast<size_t>(r)])
      run_stones.push_back(pool[static_cast<size_t>(index)]);
    execution::TwinObservers observers;
    observers.progress = [&](const RunRecord& partial) {
      writer.WriteResults(result.runs, partial, settings.count, total_runs);
    };
    RunRecord run =
        execution::RunTwin(run_stones, settings, sensor, r, args.seed, observers, plan, arm);
    result.runs.push_back(run);
    writer.WriteResults(result.runs, std::nullopt, settings.count, total_runs);

    // The run's tower as a plan and as a picture.
    char name[32];
    std::snprintf(name, sizeof name, "run-%02d", r + 1);
    const fs::path run_folder = folder / name;
    fs::create_directories(run_folder);
    planning::WritePlan(execution::TowerPlan(run, run_stones, settings, args.library),
                        run_folder / "tower.plan.json");
    if (towers != nullptr && render_problems.empty()) {
      try {
        towers->Render(run, run_stones, (run_folder / "tower.png").string());
      } catch (const EnvironmentError& error) {
        render_problems.push_back(error.what());
        std::cerr << "cairn simulate: no tower renders: " << error.what() << "\n";
      }
    }
    result.summary = execution::Summarize(result.runs, settings.count);
    render::WritePng(render::DrawCostPlot(result.runs, settings.count,
                                          "Cost of each selected pose per level, " +
                                              std::to_string(result.runs.size()) + " runs, noise " +
                                              execution::FormatPoseNoise(settings.RobotError())),
                     (folder / "fig7-costs.png").string());
    const std::string tables = execution::FormatRunTable(result.runs, settings.count) + "\n" +
                               execution::FormatSummary(result.summary, settings.count) + "\n" +
                               execution::FormatTimingTable(result.summary);
    WriteFileAtomically(folder / "summary.txt", tables);
    if (print) {
      const std::string line = execution::FormatRunTable({run}, settings.count);
      std::cout << line.substr(line.find('\n') + 1) << std::flush;
    }
  }
  if (print) {
    std::cout << "\n"
              << execution::FormatSummary(result.summary, settings.count) << "\n"
              << execution::FormatTimingTable(result.summary);
  }
  return result;
}

void RunSimulate(const SimulateArgs& args) {
  if (args.library.empty()) throw InputError("--library DIR is required");
  if (args.output.empty()) throw InputError("-o OUTDIR is required");
  if (args.runs < 1) throw InputError("--runs " + std::to_string(args.runs) + ": must be >= 1");
  if (args.only_run != 0 && (args.only_run < 1 || args.only_run > args.runs)) {
    throw InputError("--run " + std::to_string(args.only_run) + ": must be in 1..--runs " +
                     std::to_string(args.runs));
  }
  if (args.only_run != 0 && args.sweep) {
    throw InputError("--run " + std::to_string(args.only_run) +
                     " with --sweep: a sweep runs every run of each cell");
  }
  std::optional<planning::Plan> plan;
  if (!args.plan.empty()) plan = execution::ReadPlanOrProject(args.plan);
  if (plan && plan->placements.empty())
    throw InputError(args.plan + ": the plan has no placements");
  if (!plan && (args.stones < 1 || (args.pool_ids.empty() && args.stones > args.pool))) {
    throw InputError("--stones " + std::to_string(args.stones) + ": must be in 1..--pool " +
                     std::to_string(args.pool));
  }
  perception::SensorPreset(args.sensor);  // an unknown name is one line, before any work
  if (!args.unscanned.empty() && args.measure != "detect")
    throw InputError(
        "--unscanned: only the detector meets stones without a model (--measure detect)");
  if (!args.unscanned.empty() && !args.cell.empty() && args.carry == "arm")
    throw InputError(
        "--unscanned with --cell: the sim arm cannot carry estimated stones yet (use --carry "
        "kinematic)");
  if (args.measure != "detect" && args.measure != "truth") {
    throw InputError("--measure '" + args.measure + "': must be detect or truth");
  }
  TwinSettings settings;
  settings.planner = planning::PlannerParameters::Preset(args.preset);
  for (const std::string& set : args.sets) {
    const auto equals = set.find('=');
    if (equals == std::string::npos) throw InputError("--set '" + set + "' is not KEY=VALUE");
    settings.planner.Set(set.substr(0, equals), set.substr(equals + 1));
  }
  if (plan) settings.planner = plan->parameters;  // the approved plan's model
  settings.planner.Validate();
  settings.count = plan ? static_cast<int>(plan->placements.size()) : args.stones;
  settings.threads = args.threads;
  settings.verify_placements = !args.no_verify;
  settings.lookahead = args.lookahead;
  settings.follow_plan = !args.greedy && !args.lookahead;
  settings.SetRobotError(execution::ParsePoseNoise(args.noise));
  settings.placement.release_height = args.release_height;
  settings.placement.impact_force = args.impact_force;
  if (!(args.release_height >= 0.0 && args.release_height < settings.placement.approach_height)) {
    throw InputError("--release-height must be in [0, " +
                     Fixed(settings.placement.approach_height, 3) + ") m");
  }
  if (!(args.impact_force > 0.0)) throw InputError("--impact-force must be > 0 N");
  settings.reality.mismatch = execution::ParseModelMismatch(args.mismatch);
  try {
    settings.reality.engine = physics::ParseEngine(args.reality);
  } catch (const InputError& error) {
    throw InputError("--reality: " + std::string(error.what()));
  }
  const execution::PoseNoise measure_noise = execution::ParsePoseNoise(args.measure_noise);
  // The robot cell: the stones lie in its tray; its arm carries them unless
  // --carry kinematic (the same cell and plans without the arm, to compare).
  std::optional<robot::SimArmOptions> arm;
  std::optional<robot::Cell> cell;
  if (!args.cell.empty()) {
    cell = robot::ReadCell(args.cell);
    robot::LayStonesInTray(*cell, settings.reality);
    if (!(settings.planner.max_tray_tilt > 0.0)) {
      settings.planner.max_tray_tilt = robot::kArmTrayTilt;
      std::cerr << "cairn simulate: --cell: the planner keeps each stone within "
                << Fixed(robot::kArmTrayTilt * 180.0 / M_PI, 0)
                << " deg of how it lies in the tray (max_tray_tilt "
                << Fixed(robot::kArmTrayTilt, 2) << "), as a gripper from above can\n";
    }
    if (args.carry == "arm") {
      arm.emplace();
      arm->cell = *cell;
    }
  } else if (args.carry != "arm") {
    throw InputError("--carry " + args.carry +
                     ": only with --cell (without a cell the stone is "
                     "always carried kinematically)");
  }

  const fs::path output = args.output;
  fs::create_directories(output);
  if (!fs::is_directory(output)) throw InputError(args.output + ": not a folder");

  std::cerr << "cairn simulate: loading " << args.library << "\n";
  const stones::StoneLibrary library = stones::StoneLibrary::Open(args.library, args.unit);
  const std::vector<const stones::Stone*> pool = ChoosePool(
      library, args, plan ? &*plan : nullptr, settings.reality, cell ? &cell->gripper : nullptr);
  std::string pool_text;
  for (const auto* stone : pool) pool_text += (pool_text.empty() ? "" : ", ") + stone->id;
  std::cerr << "cairn simulate: pool " << pool_text << "; measuring by " << args.measure
            << (cell && args.measure != "truth"
                    ? " (the wrist camera: the arm moves to each view it reaches)"
                    : "")
            << "\n";

  std::unique_ptr<execution::SceneMeasurement> sensor;
  if (args.measure == "truth") {
    sensor = std::make_unique<execution::TruthMeasurement>(measure_noise);
  } else {
    // With a cell the camera is the wrist camera: it looks only from views
    // the arm reaches.
    execution::DetectorMeasurementOptions camera;
    if (cell) camera.place_camera = robot::WristCamera(*cell, pool);
    camera.model_cache = perception::DefaultModelCache(library);
    const perception::SensorModel model = perception::SensorPreset(args.sensor);
    camera.camera.intrinsics = model.intrinsics;
    camera.camera.noise = model.noise;
    camera.detector.sensor = model;
    // Stones named by --unscanned are not the detector's models: it meets
    // them as unknown objects and the planner uses their estimated shapes.
    std::vector<const stones::Stone*> models;
    for (const stones::Stone* stone : pool) {
      if (std::find(args.unscanned.begin(), args.unscanned.end(), stone->id) ==
          args.unscanned.end())
        models.push_back(stone);
    }
    for (const std::string& id : args.unscanned) {
      if (std::none_of(pool.begin(), pool.end(),
                       [&](const stones::Stone* stone) { return stone->id == id; }))
        throw InputError("--unscanned " + id + ": not a stone of the pool (" + pool_text + ")");
    }
    if (models.empty()) throw InputError("--unscanned: the detector needs at least one model");
    auto detector = std::make_unique<execution::DetectorMeasurement>(models, camera);
    for (const std::string& warning : detector->preparation().warnings)
      std::fprintf(stderr, "cairn: warning: %s\n", warning.c_str());
    sensor = std::move(detector);
  }
  std::unique_ptr<render::TowerRenderer> towers;
  if (!args.no_render) towers = std::make_unique<render::TowerRenderer>();

  json header{{"schema", execution::kTwinResultsSchema},
              {"library", args.library},
              {"seed", args.seed},
              {"runs_requested", args.runs},
              {"stones_per_run", args.stones},
              {"measurement", args.measure},
              {"measurement_noise",
               args.measure == "truth" ? execution::FormatPoseNoise(measure_noise) : "detector"},
              {"sensor", args.measure == "truth" ? "" : args.sensor},
              {"unscanned", args.unscanned},
              {"mismatch", args.mismatch},
              {"reality", args.reality},
              {"cell", args.cell},
              {"carry", args.cell.empty() ? "kinematic" : args.carry}};
  json pool_ids = json::array();
  for (const auto* stone : pool) pool_ids.push_back(stone->id);
  header["pool"] = pool_ids;
  header["pool_select"] = plan ? "plan" : args.pool_ids.empty() ? args.pool_select : "ids";
  if (plan) header["plan"] = args.plan;

  if (!args.sweep) {
    header["settings"] = execution::SettingsToJson(settings);
    RunProtocol(args, settings, pool, *sensor, output, header, towers.get(), true,
                plan ? &*plan : nullptr, arm ? &*arm : nullptr);
    std::cout << "wrote " << (output / "results.json").string() << ", summary.txt, fig7-costs.png"
              << (towers ? ", run-NN/tower.png" : "") << "\n";
    return;
  }

  // The noise sweep: the same protocol (seed, pool, subsets) for each noise.
  SimulateArgs sweep_args = args;
  if (args.sweep_runs > 0) sweep_args.runs = args.sweep_runs;
  const auto positions = ParseNumberList(args.sweep_positions, "--sweep-pos");
  const auto rotations = ParseNumberList(args.sweep_rotations, "--sweep-rot");
  json cells = json::array();
  std::ostringstream table;
  table << "runs stacking all " << args.stones << " of " << sweep_args.runs
        << ", mean stacked, placements that succeeded; by placement noise\n";
  table << "pos sigma \\ rot sigma";
  for (double rot : rotations) table << "          " << Fixed(rot, 1) << " deg  ";
  table << "\n";
  for (double pos : positions) {
    table << "      " << Fixed(pos, 1) << " mm      ";
    for (double rot : rotations) {
      TwinSettings cell = settings;
      cell.SetRobotError(execution::PoseNoise{pos * 1e-3, rot * M_PI / 180.0});
      const std::string name = "pos" + Fixed(pos, 1) + "mm-rot" + Fixed(rot, 1) + "deg";
      json cell_header = header;
      cell_header["settings"] = execution::SettingsToJson(cell);
      std::cerr << "cairn simulate: sweep " << name << "\n";
      const ProtocolResult result =
          RunProtocol(sweep_args, cell, pool, *sensor, output / name, cell_header, nullptr, false,
                      plan ? &*plan : nullptr, arm ? &*arm : nullptr);
      const auto& s = result.summary;
      // Runs stacking all, mean stacked, and the share of placements that
      // succeeded (what placement noise acts on directly).
      const int attempts = s.successes + s.failures;
      char entry[80];
      std::snprintf(entry, sizeof entry, "   %2d/%-2d %.2f %3.0f%%", s.complete, s.runs,
                    s.mean_stacked, attempts > 0 ? 100.0 * s.successes / attempts : 0.0);
      table << entry << std::flush;
      cells.push_back(json{{"position_sigma_mm", pos},
                           {"rotation_sigma_deg", rot},
                           {"folder", name},
                           {"summary", execution::SummaryToJson(s)}});
      json sweep = header;
      sweep["schema"] = "cairn.twin-sweep/1";
      sweep["runs_per_cell"] = sweep_args.runs;
      sweep["settings"] = execution::SettingsToJson(settings);
      sweep["cells"] = cells;
      WriteFileAtomically(output / "sweep.json", sweep.dump(2) + "\n");
    }
    table << "\n";
    WriteFileAtomically(output / "sweep.txt", table.str());
  }
  std::cout << table.str() << "wrote " << (output / "sweep.json").string() << ", sweep.txt\n";
}

const CommandRegistration kSimulateCommand(50, [](CLI::App& root) {
  auto args = std::make_shared<SimulateArgs>();
  CLI::App* cmd = root.add_subcommand(
      "simulate", "Digital twin: the closed stacking loop with a simulated robot and sensor");
  cmd->add_option("--library", args->library, "stone library folder (manifest or bare meshes)")
      ->required();
  cmd->add_option("--plan", args->plan,
                  "follow this approved plan (or project) in every run, in the cell `cairn "
                  "execute` builds it in (its placed stones, then spares); --pool, --stones "
                  "and --preset are then the plan's");
  cmd->add_option("--unit", args->unit, "unit of bare mesh files: mm, cm or m")
      ->capture_default_str();
  cmd->add_option("--pool", args->pool, "stones in the pool (see --pool-select)")
      ->capture_default_str();
  cmd->add_option("--pool-select", args->pool_select,
                  "how --pool stones are chosen: stackable (the most stackable of the library: "
                  "the larger the smaller of a stone's flat bottom and flat top) or random "
                  "(drawn by the seed)")
      ->check(CLI::IsMember({"stackable", "random"}))
      ->capture_default_str();
  cmd->add_option("--pool-ids", args->pool_ids, "the pool as id,id,… instead of choosing it");
  cmd->add_option("--stones", args->stones, "stones per run (a subset of the pool)")
      ->capture_default_str();
  cmd->add_option("--runs", args->runs, "runs of the protocol")->capture_default_str();
  cmd->add_option("--run", args->only_run,
                  "only the K-th run of the protocol (1..--runs), with the stones and seed it has "
                  "in the whole protocol: to reproduce one run");
  cmd->add_option("--seed", args->seed, "seed of everything random")->capture_default_str();
  cmd->add_option("--noise", args->noise,
                  "the robot's placement error, e.g. pos=2mm,rot=1deg: the sim robot's, and the "
                  "one the planner's robustness trials assume")
      ->capture_default_str();
  cmd->add_option("--measure", args->measure,
                  "detect (camera + detector) or truth (true pose + noise)")
      ->capture_default_str();
  cmd->add_option("--measure-noise", args->measure_noise, "error of --measure truth")
      ->capture_default_str();
  cmd->add_option("--sensor", args->sensor,
                  "the camera of --measure detect: d435, structured-light, tof or perfect")
      ->capture_default_str();
  cmd->add_option("--unscanned", args->unscanned,
                  "a pool stone the detector has no model of (repeatable): it is met as an "
                  "unknown object, its shape estimated, and planned with a larger margin")
      ->delimiter(',');
  cmd->add_option("--mismatch", args->mismatch, "reality vs model, e.g. friction=0.2,mass=0.05")
      ->capture_default_str();
  cmd->add_option("--reality", args->reality,
                  "engine reality runs in: bullet (the planner's) or mujoco (one it never "
                  "searched in)")
      ->capture_default_str();
  cmd->add_option("--preset", args->preset, "planner preset: default or paper")
      ->capture_default_str();
  cmd->add_option("--set", args->sets, "planner parameter KEY=VALUE (repeatable)");
  cmd->add_option("--release-height", args->release_height, "m above the target the gripper opens")
      ->capture_default_str();
  cmd->add_option("--impact-force", args->impact_force, "N, F/T threshold that stops the descent")
      ->capture_default_str();
  cmd->add_option("--threads", args->threads, "pose-search threads (0: all cores)")
      ->capture_default_str();
  cmd->add_option("-o,--output", args->output, "output folder")->required();
  cmd->add_flag(
      "--no-verify", args->no_verify,
      "execute the cheapest pose unchecked, as the paper did (default: verify in the model)");
  cmd->add_flag("--lookahead", args->lookahead,
                "before each step, plan the whole remaining tower (with backtracking) and execute "
                "its first placement, never following an earlier plan");
  cmd->add_flag("--greedy", args->greedy,
                "each step searches the next best stone alone, as the paper (default: plan the "
                "whole tower first and follow it, each placement re-anchored on the measured "
                "stone below, the rest planned again when a placement would not stand)");
  cmd->add_flag("--no-render", args->no_render, "skip the tower renders (no OpenGL needed)");
  cmd->add_option("--cell", args->cell,
                  "robot cell file (e.g. assets/cells/ur10_table.json): the stones lie in its "
                  "tray and its arm carries them, every motion planned in the measured cell and "
                  "checked against the true one");
  cmd->add_option("--carry", args->carry,
                  "with --cell: arm (the cell's arm) or kinematic (the stone alone, in the same "
                  "cell: the comparison)")
      ->check(CLI::IsMember({"arm", "kinematic"}))
      ->capture_default_str();
  cmd->add_flag("--sweep", args->sweep, "run the protocol for each placement noise of the grid");
  cmd->add_option("--sweep-pos", args->sweep_positions, "position sigmas of the sweep, mm")
      ->capture_default_str();
  cmd->add_option("--sweep-rot", args->sweep_rotations, "rotation sigmas of the sweep, deg")
      ->capture_default_str();
  cmd->add_option("--sweep-runs", args->sweep_runs, "runs per sweep cell (0: --runs)");
  cmd->callback([args] { RunSimulate(*args); });
});

}  // namespace
}  // namespace cairn::cli
