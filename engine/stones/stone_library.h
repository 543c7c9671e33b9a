#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "engine/geometry/triangle_mesh.h"
#include "engine/stones/stone.h"

namespace cairn::stones {

/// How to turn a mesh file into a Stone.
struct ImportOptions {
  std::string unit = "cm";     ///< declared unit of the files: "mm", "cm" or "m"
  double density = 2600;       ///< kg/m³ (limestone); ignored when `mass` is set
  std::optional<double> mass;  ///< measured mass, kg; overrides `density`
  int simulation_faces = 500;  ///< face budget of the simulation mesh (the paper used ~500)
  CollisionKind collision = CollisionKind::kConvexHull;
  double friction = 0.6;
  double restitution = 0.0;
  /// Optional centre of mass, m, mesh-file frame, replacing the homogeneous one.
  std::optional<Eigen::Vector3d> center_of_mass_override;
};

/// Checks options a user supplied. @throws cairn::InputError naming the bad
/// option ("density -3 kg/m^3 is not positive").
void ValidateImportOptions(const ImportOptions& options);

/// Reads one mesh file and makes a Stone of it: import (unit to metres, unit
/// plausibility warning), validation, repair when needed, mass properties,
/// simulation mesh, collision shape and hull ratio. The id is the file stem.
/// A file that cannot be read or repaired does not throw: the stone comes
/// back with status kRefused and `refusal` naming the file and the defect.
/// @throws cairn::InputError only for invalid `options`.
Stone ImportStone(const std::filesystem::path& file, const ImportOptions& options);

/// Makes a Stone of a mesh already in metres (`source` names it in messages,
/// e.g. the file it came from). Same pipeline and guarantees as ImportStone.
/// @throws cairn::InputError only for invalid `options`.
Stone BuildStone(const std::string& id, const std::string& source, geometry::TriangleMesh mesh,
                 const ImportOptions& options, std::vector<std::string> import_warnings = {});

/// The warning for extents implausible for the declared unit (a stone under
/// 1 cm or over 2 m across), naming the numbers and the likely unit, or
/// nullopt when they are plausible. `extents_m` are already in metres.
std::optional<std::string> UnitPlausibilityWarning(const Eigen::Vector3d& extents_m,
                                                   const std::string& unit);

/// Text names used in manifests and on the command line.
const char* ToString(StoneStatus status);  ///< "ok", "repaired", "refused"
const char* ToString(CollisionKind kind);  ///< "convex_hull", "decomposition"
/// @throws cairn::InputError for an unknown name.
CollisionKind ParseCollisionKind(const std::string& name);

/// A folder of stone meshes with a JSON manifest (`manifest.json`, schema
/// "cairn.stones/1"). Per stone the manifest holds what a person may edit (id,
/// file, unit, density or mass, friction, restitution, centre-of-mass
/// override, colour, collision kind, model point cloud) and a `computed`
/// block written at import: status, warnings, properties, and the cached
/// simulation and collision meshes under `cache/`, keyed by a hash of the
/// mesh file and the options that shape them. Load uses the cache when it is
/// current, so loading never decimates; an edited mesh or unit rebuilds that
/// stone in memory.
class StoneLibrary {
 public:
  StoneLibrary() = default;

  /// Reads DIR/manifest.json and every stone it lists.
  /// @throws cairn::InputError naming the path when the folder or manifest is
  ///   missing or malformed, the schema is not "cairn.stones/1", an id repeats,
  ///   or a listed mesh file is missing.
  static StoneLibrary Load(const std::filesystem::path& dir);

  /// Imports every mesh file in `dir` (not recursive; .obj .ply .stl .gltf
  /// .glb .off, sorted by name) in memory; writes nothing. Files that cannot
  /// be used become refused stones.
  /// @throws cairn::InputError when `dir` is not a readable folder, holds no
  ///   mesh files, two files share a stem, or `options` are invalid.
  static StoneLibrary ImportDirectory(const std::filesystem::path& dir,
                                      const ImportOptions& options);

  /// The one way to open a folder of stones: a library folder (with
  /// manifest.json) is loaded (Load); any other folder has its mesh files
  /// imported with `options` (ImportDirectory).
  /// @throws cairn::InputError as Load or ImportDirectory.
  static StoneLibrary Open(const std::filesystem::path& dir, const ImportOptions& options = {});
  /// Open with the default import options but `unit` for bare mesh files.
  static StoneLibrary Open(const std::filesystem::path& dir, const std::string& unit);

  /// Makes a library of stones built in memory (the generator's output);
  /// Save then writes each stone's mesh to its `mesh_file`.
  /// @throws cairn::InputError when ids repeat.
  static StoneLibrary FromStones(std::vector<Stone> stones);

  /// Writes the library to `dir`: mesh files (copied, or written for
  /// repaired and generated stones), the cache, and manifest.json last. Every
  /// file is written atomically; `dir` may be the library's own root.
  /// @throws cairn::InputError naming the file that cannot be written.
  void Save(const std::filesystem::path& dir) const;

  /// Appends a stone (one built in memory, e.g. an estimated one: Save
  /// writes its mesh as ID.obj unless it has a mesh_file).
  /// @throws cairn::InputError("stone id 'x' appears twice").
  void Add(Stone stone);

  /// Every stone, in manifest order; refused stones are included with status
  /// kRefused (no mesh, no mass properties).
  const std::vector<Stone>& stones() const { return stones_; }

  /// @throws cairn::InputError("unknown stone id 'x' in library DIR").
  const Stone& Get(const std::string& id) const;

  /// The folder the library was loaded or imported from (empty when built in memory).
  const std::filesystem::path& root() const { return root_; }

  /// The options stones were imported with (kept in the manifest).
  const ImportOptions& import_options() const { return options_; }

 private:
  std::filesystem::path root_;
  std::vector<Stone> stones_;
  ImportOptions options_;
};

/// The folder for what Cairn computes from `library` and keeps (the
/// detector's prepared models, the grasps): DIR/cache for a library folder
/// (one with manifest.json; its mesh cache is there too). A bare folder of
/// meshes is never written into (it may be read-only, or someone's scans):
/// its cache is in the user's cache folder, $XDG_CACHE_HOME (else
/// ~/.cache)/cairn/libraries/NAME-HASH, HASH of the folder's absolute path.
/// Empty for a library built in memory, or with neither variable set. Does
/// not create the folder.
std::filesystem::path LibraryCacheFolder(const StoneLibrary& library);

/// Whether `path` has an extension a library imports (.obj .ply .stl .gltf
/// .glb .off, any case).
bool IsMeshFile(const std::filesystem::path& path);

}  // namespace cairn::stones
