// `cairn stones …`: import scanned stones into a library, inspect it, export
// simulation meshes, and generate procedural stones.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "app/cli/commands.h"
#include "app/cli/model_cache.h"
#include "engine/core/error.h"
#include "engine/geometry/mesh_io.h"
#include "engine/perception/detector.h"
#include "engine/stones/stone_generator.h"
#include "engine/stones/stone_library.h"

namespace cairn::cli {
namespace {

namespace fs = std::filesystem;
using stones::Stone;
using stones::StoneLibrary;
using stones::StoneStatus;

std::string Format(const char* format, double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, format, value);
  return buffer;
}

std::string ExtentsCm(const Stone& stone) {
  const Eigen::Vector3d e = stone.mesh.Bounds().sizes() * 100.0;
  return Format("%.1f", e.x()) + " x " + Format("%.1f", e.y()) + " x " + Format("%.1f", e.z());
}

// ---- import -------------------------------------------------------------

struct ImportArgs {
  std::string path;
  std::string output;
  std::string unit = "cm";
  double density = 2600.0;
  std::optional<double> mass;
  int faces = 500;
  std::string collision = "convex_hull";
  double friction = 0.6;
};

void PrintImportLine(const Stone& stone) {
  std::string line = stone.id + "  " + stones::ToString(stone.status);
  if (stone.status == StoneStatus::kRefused) {
    line += "  " + stone.refusal;
  } else {
    line += "  " + ExtentsCm(stone) + " cm  " + Format("%.4g", stone.mass.volume * 1e6) +
            " cm^3  " + Format("%.4g", stone.mass.mass) + " kg  " +
            std::to_string(stone.mesh.faces.size()) + " -> " +
            std::to_string(stone.simulation_mesh.faces.size()) + " faces  hull x" +
            Format("%.3f", stone.hull_volume_ratio);
  }
  std::cout << line << "\n";
  for (const auto& warning : stone.warnings) std::cout << "    " << warning << "\n";
}

void RunImport(const ImportArgs& args) {
  stones::ImportOptions options;
  options.unit = args.unit;
  options.density = args.density;
  options.mass = args.mass;
  options.simulation_faces = args.faces;
  options.collision = stones::ParseCollisionKind(args.collision);
  options.friction = args.friction;
  stones::ValidateImportOptions(options);

  std::error_code error;
  if (fs::is_regular_file(args.path, error)) {
    // One file: a check, or a one-stone library with -o. A refused file is an error.
    Stone stone = stones::ImportStone(args.path, options);
    if (stone.status == StoneStatus::kRefused) throw InputError(stone.refusal);
    PrintImportLine(stone);
    if (!args.output.empty()) {
      std::vector<Stone> one;
      one.push_back(std::move(stone));
      // Built in memory: Save writes the (welded) mesh in the file's unit.
      StoneLibrary library = StoneLibrary::FromStones(std::move(one));
      library.Save(args.output);
      std::cout << "library written to " << args.output << "\n";
    }
    return;
  }
  if (!fs::exists(args.path, error)) throw InputError(args.path + ": no such file or folder");
  StoneLibrary library = StoneLibrary::ImportDirectory(args.path, options);
  int ok = 0, repaired = 0, refused = 0;
  for (const Stone& stone : library.stones()) {
    PrintImportLine(stone);
    if (stone.status == StoneStatus::kOk) ++ok;
    if (stone.status == StoneStatus::kRepaired) ++repaired;
    if (stone.status == StoneStatus::kRefused) ++refused;
  }
  const std::string output = args.output.empty() ? args.path : args.output;
  library.Save(output);
  std::cout << library.stones().size() << " stones: " << ok << " ok, " << repaired << " repaired, "
            << refused << " refused; library written to " << output << "\n";
  if (refused > 0) {
    // The library is usable, but a script should notice what was left out.
    throw CommandExit{2, std::to_string(refused) + " of " +
                             std::to_string(library.stones().size()) +
                             " stones refused (listed above)"};
  }
}

// ---- info -------------------------------------------------------------

nlohmann::ordered_json StoneInfoJson(const Stone& stone) {
  nlohmann::ordered_json entry;
  entry["id"] = stone.id;
  entry["status"] = stones::ToString(stone.status);
  const bool usable = stone.status != StoneStatus::kRefused;
  auto vector = [](const Eigen::Vector3d& v) {
    return nlohmann::ordered_json::array({v.x(), v.y(), v.z()});
  };
  entry["volume_m3"] = usable ? nlohmann::ordered_json(stone.mass.volume) : nullptr;
  entry["mass_kg"] = usable ? nlohmann::ordered_json(stone.mass.mass) : nullptr;
  entry["com_m"] = usable ? vector(stone.mass.center_of_mass) : nullptr;
  entry["extents_m"] = usable ? vector(stone.mesh.Bounds().sizes()) : nullptr;
  entry["faces"] = stone.mesh.faces.size();
  entry["simulation_faces"] = stone.simulation_mesh.faces.size();
  entry["hull_volume_ratio"] = usable ? nlohmann::ordered_json(stone.hull_volume_ratio) : nullptr;
  entry["collision_parts"] = stone.collision_parts.size();
  entry["warnings"] = stone.warnings;
  if (!usable) entry["refusal"] = stone.refusal;
  if (stone.estimate) {
    entry["estimated"] = {
        {"method", stone.estimate->method},
        {"volume_range_m3", {stone.estimate->volume_low, stone.estimate->volume_high}},
        {"source", stone.estimate->source}};
  }
  return entry;
}

void RunInfo(const std::string& path, bool json) {
  const StoneLibrary library = StoneLibrary::Load(path);
  if (json) {
    nlohmann::ordered_json out = nlohmann::ordered_json::array();
    for (const Stone& stone : library.stones()) out.push_back(StoneInfoJson(stone));
    std::cout << out.dump(2) << "\n";
    return;
  }
  std::printf("%-16s %-9s %-20s %10s %8s %-26s %6s %11s  %s\n", "id", "status", "extents_cm",
              "volume_cm3", "mass_kg", "com_m", "hull", "faces", "warnings");
  for (const Stone& stone : library.stones()) {
    if (stone.status == StoneStatus::kRefused) {
      std::printf("%-16s %-9s %s\n", stone.id.c_str(), "refused", stone.refusal.c_str());
      continue;
    }
    const Eigen::Vector3d& c = stone.mass.center_of_mass;
    const std::string com =
        Format("%.4f", c.x()) + "," + Format("%.4f", c.y()) + "," + Format("%.4f", c.z());
    const std::string faces = std::to_string(stone.mesh.faces.size()) + "/" +
                              std::to_string(stone.simulation_mesh.faces.size());
    std::string warnings;
    if (stone.estimate)  // never scanned: say so first, with its volume's range
      warnings = "estimated from " + stone.estimate->source + " (volume " +
                 Format("%.0f", stone.estimate->volume_low * 1e6) + "-" +
                 Format("%.0f", stone.estimate->volume_high * 1e6) + " cm3)";
    for (size_t i = 0; i < stone.warnings.size(); ++i)
      warnings += (warnings.empty() ? "" : "; ") + stone.warnings[i];
    std::printf("%-16s %-9s %-20s %10.1f %8.3f %-26s %6.3f %11s  %s\n", stone.id.c_str(),
                stones::ToString(stone.status), ExtentsCm(stone).c_str(), stone.mass.volume * 1e6,
                stone.mass.mass, com.c_str(), stone.hull_volume_ratio, faces.c_str(),
                warnings.c_str());
  }
}

// ---- export -------------------------------------------------------------

struct ExportArgs {
  std::string library;
  std::string output;
  std::string format = "obj";
  std::vector<std::string> ids;
  bool full = false;
};

void RunExport(const ExportArgs& args) {
  const StoneLibrary library = StoneLibrary::Load(args.library);
  std::vector<const Stone*> selected;
  if (args.ids.empty()) {
    for (const Stone& stone : library.stones()) {
      if (stone.status != StoneStatus::kRefused) selected.push_back(&stone);
    }
  } else {
    for (const auto& id : args.ids) {
      const Stone& stone = library.Get(id);
      if (stone.status == StoneStatus::kRefused) {
        throw InputError("stone '" + id + "' was refused: " + stone.refusal);
      }
      selected.push_back(&stone);
    }
  }
  std::error_code error;
  fs::create_directories(args.output, error);
  if (error) throw InputError(args.output + ": cannot create folder: " + error.message());
  for (const Stone* stone : selected) {
    const fs::path file = fs::path(args.output) / (stone->id + "." + args.format);
    geometry::ExportMesh(args.full ? stone->mesh : stone->simulation_mesh, file);
  }
  std::cout << "exported " << selected.size() << (args.full ? " full" : " simulation")
            << " meshes (metres) to " << args.output << "\n";
}

// ---- generate -----------------------------------------------------------

struct GenerateArgs {
  int count = 12;
  uint64_t seed = 1;
  std::string style = "mixed";
  std::string output;
  int faces = 500;
  double density = 2600.0;
};

void RunGenerate(const GenerateArgs& args) {
  stones::GenerateOptions options;
  options.count = args.count;
  options.seed = args.seed;
  if (args.style != "mixed") options.style = stones::ParseStoneStyle(args.style);
  options.import.simulation_faces = args.faces;
  options.import.density = args.density;
  const StoneLibrary library = stones::GenerateLibrary(options);
  library.Save(args.output);
  for (const Stone& stone : library.stones()) PrintImportLine(stone);
  std::cout << library.stones().size() << " stones written to " << args.output << "\n";
}

// ---- prepare ------------------------------------------------------------

struct PrepareArgs {
  std::string library;
  std::string unit = "cm";
  std::string descriptor = "fpfh";
  std::string keypoints = "voxel";
  std::string sensor = "d435";
  ModelCacheArgs model_cache;
};

// What `cairn detect` would prepare on its first run, done ahead.
void RunPrepare(const PrepareArgs& args) {
  perception::DetectorOptions options;
  options.descriptor = perception::ParseDescriptorMethod(args.descriptor);
  options.keypoints = perception::ParseKeypointMethod(args.keypoints);
  options.sensor = perception::SensorPreset(args.sensor);
  const StoneLibrary library = StoneLibrary::Open(args.library, args.unit);
  perception::Detector detector(options);
  ModelCacheArgs cache = args.model_cache;
  cache.off = false;
  const perception::PreparationReport report =
      PrepareLibraryModels(detector, library, args.library, cache);
  std::printf("%s; cache %s\n", DescribePreparation(report).c_str(),
              (ModelCacheFolder(library, cache) / ("detector-" + detector.PreparationKey()))
                  .string()
                  .c_str());
}

void AddStonesCommand(CLI::App& root) {
  CLI::App* group =
      root.add_subcommand("stones", "Import, inspect, generate and export stone libraries");
  group->require_subcommand(1);

  auto import_args = std::make_shared<ImportArgs>();
  CLI::App* import = group->add_subcommand(
      "import",
      "Import scanned meshes: repair or refuse each, compute mass, simulation and collision "
      "meshes, write a library (exit 2 when some stones were refused)");
  import->add_option("PATH", import_args->path, "folder of mesh files, or one mesh file")
      ->required();
  import->add_option(
      "-o,--output", import_args->output,
      "library folder to write (default: a folder PATH itself; a single file is only checked)");
  import
      ->add_option(
          "--unit", import_args->unit,
          "unit of the mesh files; auto picks, per file, the one that makes a plausible stone")
      ->check(CLI::IsMember({"mm", "cm", "m", "auto"}))
      ->capture_default_str();
  import->add_option("--density", import_args->density, "kg/m^3")->capture_default_str();
  import->add_option("--mass", import_args->mass,
                     "measured mass of each stone, kg (instead of density)");
  import->add_option("--faces", import_args->faces, "face budget of the simulation meshes")
      ->capture_default_str();
  import->add_option("--collision", import_args->collision, "convex_hull or decomposition (HACD)")
      ->check(CLI::IsMember({"convex_hull", "decomposition"}))
      ->capture_default_str();
  import->add_option("--friction", import_args->friction, "Coulomb friction")
      ->capture_default_str();
  import->callback([import_args] { RunImport(*import_args);
});

auto info_path = std::make_shared<std::string>();
auto info_json = std::make_shared<bool>(false);
CLI::App* info = group->add_subcommand("info", "One row per stone of a library");
info->add_option("LIB", *info_path, "library folder")->required();
info->add_flag("--json", *info_json, "a JSON array instead of a table");
info->callback([info_path, info_json] { RunInfo(*info_path, *info_json); });

auto export_args = std::make_shared<ExportArgs>();
CLI::App* exporter =
    group->add_subcommand("export", "Write simulation meshes (metres) to OBJ, PLY or STL");
exporter->add_option("LIB", export_args->library, "library folder")->required();
exporter->add_option("-o,--output", export_args->output, "folder to write <id>.<format> into")
    ->required();
exporter->add_option("--format", export_args->format, "obj, ply or stl")
    ->check(CLI::IsMember({"obj", "ply", "stl"}))
    ->capture_default_str();
exporter->add_option("--id", export_args->ids, "only these stones (repeatable)");
exporter->add_flag("--full", export_args->full, "the full-resolution meshes instead");
exporter->callback([export_args] { RunExport(*export_args); });

auto prepare_args = std::make_shared<PrepareArgs>();
CLI::App* prepare = group->add_subcommand(
    "prepare",
    "Prepare the detector's models of a library now and cache them, so that the first "
    "`cairn detect` does not wait");
prepare->add_option("LIB", prepare_args->library, "library folder (manifest.json, or mesh files)")
    ->required();
prepare
    ->add_option("--unit", prepare_args->unit,
                 "unit of the mesh files when the folder has no manifest")
    ->capture_default_str();
prepare->add_option("--descriptor", prepare_args->descriptor, "fpfh, shot or rops")
    ->capture_default_str();
prepare->add_option("--keypoints", prepare_args->keypoints, "voxel or iss")->capture_default_str();
prepare
    ->add_option("--sensor", prepare_args->sensor,
                 "the camera the scenes will come from: d435, structured-light, tof or perfect")
    ->capture_default_str();
prepare->add_option("--model-cache", prepare_args->model_cache.folder,
                    "folder of prepared models (default: the library's cache)");
prepare->callback([prepare_args] { RunPrepare(*prepare_args); });

auto generate_args = std::make_shared<GenerateArgs>();
CLI::App* generate =
    group->add_subcommand("generate", "Make procedural stones into a library (deterministic)");
generate->add_option("--count", generate_args->count, "how many")->capture_default_str();
generate->add_option("--seed", generate_args->seed, "random seed")->capture_default_str();
generate->add_option("--style", generate_args->style, "limestone, rubble, river or mixed")
    ->check(CLI::IsMember({"limestone", "rubble", "river", "mixed"}))
    ->capture_default_str();
generate->add_option("-o,--output", generate_args->output, "library folder to write")->required();
generate->add_option("--faces", generate_args->faces, "face budget of the simulation meshes")
    ->capture_default_str();
generate->add_option("--density", generate_args->density, "kg/m^3")->capture_default_str();
generate->callback([generate_args] { RunGenerate(*generate_args); });
}  // namespace

const CommandRegistration kStonesCommand(30, AddStonesCommand);

}  // namespace cairn::cli
}  // namespace cairn::cli
