#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "engine/planning/plan.h"
#include "engine/stones/stone.h"

namespace cairn::project {

/// The schema tag every project document carries. A reader accepts exactly
/// this tag; a later "cairn.project/N" is refused with a message saying the
/// file comes from a newer Cairn.
inline constexpr const char* kProjectSchema = "cairn.project/1";

/// Per-stone physical values a designer changed in the studio, over the
/// library's. Unset fields keep the library's value.
struct StoneOverride {
  std::optional<double> density;   ///< kg/m³, > 0
  std::optional<double> friction;  ///< Coulomb coefficient, >= 0
  bool empty() const { return !density && !friction; }
};

/// `stone` with `values` applied: friction as given; a density scales the
/// mass and inertia (the shape is the library's) and drops a weighed mass.
/// A refused stone or one without volume keeps its mass.
stones::Stone ApplyOverride(stones::Stone stone, const StoneOverride& values);

/// Where the studio's orbit camera was (the same fields as render::Camera,
/// kept here because the engine knows nothing of rendering).
struct ProjectCamera {
  Eigen::Vector3d target = Eigen::Vector3d(0.0, 0.0, 0.1);
  double distance = 0.9;  ///< m, > 0
  double yaw = -0.7853981633974483;
  double pitch = 0.45;
};

/// What the studio shows in its viewport.
struct DisplayToggles {
  bool contacts = false;
  bool support_polygons = true;
  bool centers_of_mass = false;
  bool collision_shapes = false;
  bool ghosts = true;  ///< show proposals as ghosts
};

/// A design session: which library, the plan being designed (its placements
/// carry their status: proposed, accepted, locked, executed, failed), the
/// designer's per-stone overrides, the camera and the display toggles.
struct Project {
  /// Library folder, as the user gave it (absolute, or relative to the
  /// project file's folder); empty when no library is loaded.
  std::string library;
  planning::Plan plan;
  std::map<std::string, StoneOverride> overrides;  ///< by stone id
  ProjectCamera camera;
  DisplayToggles toggles;
  int tower_count = 3;  ///< N of "Plan tower (N)"
};

nlohmann::json ProjectToJson(const Project& project);

/// @throws InputError (message starts with `source`) when the document is not
///   an object, its schema is missing, newer or unknown, or a field is missing
///   or of the wrong type or range.
Project ProjectFromJson(const nlohmann::json& json, const std::string& source);

/// Reads a project file. Nothing else is touched, so a caller that only
/// replaces its document after this returns keeps its work on failure.
/// @throws InputError naming the file when it cannot be read, is not JSON, or
///   does not follow cairn.project/1.
Project ReadProject(const std::filesystem::path& path);

/// Writes `project` atomically (temporary file beside `path`, then rename):
/// the previous file stays intact if anything fails.
/// @throws InputError naming the file when it cannot be written.
void WriteProject(const Project& project, const std::filesystem::path& path);

/// The autosave file of a project saved at `project_path`: a hidden sibling
/// "<folder>/.<name>.autosave" (e.g. "tower.cairn" -> ".tower.cairn.autosave"),
/// so autosaves never overwrite the user's file. An empty `project_path`
/// (an untitled project) gives `untitled_folder`/untitled.cairn.autosave.
std::filesystem::path AutosavePath(const std::filesystem::path& project_path,
                                   const std::filesystem::path& untitled_folder);

/// The folder Cairn keeps per-user state in: $XDG_STATE_HOME/cairn, else
/// $HOME/.local/state/cairn, else the system temporary folder's "cairn".
std::filesystem::path UserStateFolder();

/// Most recently used project files, newest first, without duplicates, at
/// most `capacity` entries, stored as JSON ("cairn.recent/1").
class RecentFiles {
 public:
  explicit RecentFiles(std::filesystem::path store, size_t capacity = 10);

  /// Reads the store. A missing store is an empty list; a malformed one is
  /// also treated as empty (it is only a convenience) and `Load` returns the
  /// reason, or an empty string when the store was fine or missing.
  std::string Load();
  /// Moves `file` (made absolute) to the front.
  void Add(const std::filesystem::path& file);
  /// Writes the store atomically, creating its folder.
  /// @throws InputError naming the store when it cannot be written.
  void Save() const;

  const std::vector<std::filesystem::path>& entries() const { return entries_; }

 private:
  std::filesystem::path store_;
  size_t capacity_;
  std::vector<std::filesystem::path> entries_;
};

}  // namespace cairn::project
