#include "engine/project/project.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "engine/core/atomic_file.h"
#include "engine/core/error.h"
#include "engine/core/json_text.h"

namespace cairn::project {

using nlohmann::json;

namespace {

const json& Member(const json& object, const char* key, const std::string& source) {
  auto it = object.find(key);
  if (it == object.end()) throw InputError(source + ": missing '" + key + "'");
  return *it;
}

double Number(const json& object, const char* key, const std::string& source) {
  const json& value = Member(object, key, source);
  if (!value.is_number()) throw InputError(source + ": '" + key + "' must be a number");
  const double number = value.get<double>();
  if (!std::isfinite(number)) throw InputError(source + ": '" + key + "' must be finite");
  return number;
}

bool Boolean(const json& object, const char* key, const std::string& source) {
  const json& value = Member(object, key, source);
  if (!value.is_boolean()) throw InputError(source + ": '" + key + "' must be true or false");
  return value.get<bool>();
}

std::string Text(const json& object, const char* key, const std::string& source) {
  const json& value = Member(object, key, source);
  if (!value.is_string()) throw InputError(source + ": '" + key + "' must be a string");
  return value.get<std::string>();
}

const json& Object(const json& object, const char* key, const std::string& source) {
  const json& value = Member(object, key, source);
  if (!value.is_object()) throw InputError(source + ": '" + key + "' must be an object");
  return value;
}

// "cairn.project/7" -> 7; 0 for anything that is not a cairn.project tag.
int SchemaVersion(const std::string& schema) {
  const std::string prefix = "cairn.project/";
  if (schema.compare(0, prefix.size(), prefix) != 0) return 0;
  const std::string number = schema.substr(prefix.size());
  if (number.empty() || !std::all_of(number.begin(), number.end(), ::isdigit)) return 0;
  return std::atoi(number.c_str());
}

}  // namespace

stones::Stone ApplyOverride(stones::Stone stone, const StoneOverride& values) {
  if (values.friction) stone.friction = *values.friction;
  if (values.density && stone.status != stones::StoneStatus::kRefused && stone.mass.volume > 0) {
    const double factor = *values.density / (stone.mass.mass / stone.mass.volume);
    stone.mass.mass *= factor;
    stone.mass.inertia *= factor;
    stone.mass.principal_moments *= factor;
    stone.mass.density = *values.density;
    stone.density = *values.density;
    stone.measured_mass.reset();
  }
  return stone;
}

json ProjectToJson(const Project& project) {
  json overrides = json::object();
  for (const auto& [id, override_values] : project.overrides) {
    if (override_values.empty()) continue;
    json entry = json::object();
    if (override_values.density) entry["density_kg_m3"] = *override_values.density;
    if (override_values.friction) entry["friction"] = *override_values.friction;
    overrides[id] = entry;
  }
  const ProjectCamera& c = project.camera;
  const DisplayToggles& t = project.toggles;
  return json{{"schema", kProjectSchema},
              {"library", project.library},
              {"tower_count", project.tower_count},
              {"plan", planning::PlanToJson(project.plan)},
              {"overrides", overrides},
              {"camera",
               {{"target", {c.target.x(), c.target.y(), c.target.z()}},
                {"distance_m", c.distance},
                {"yaw_rad", c.yaw},
                {"pitch_rad", c.pitch}}},
              {"display",
               {{"contacts", t.contacts},
                {"support_polygons", t.support_polygons},
                {"centers_of_mass", t.centers_of_mass},
                {"collision_shapes", t.collision_shapes},
                {"ghosts", t.ghosts}}}};
}

Project ProjectFromJson(const json& j, const std::string& source) {
  if (!j.is_object()) throw InputError(source + ": a project must be a JSON object");
  const std::string schema = Text(j, "schema", source);
  if (schema != kProjectSchema) {
    const int version = SchemaVersion(schema);
    if (version > 1) {
      throw InputError(source + ": written by a newer Cairn (schema '" + schema +
                       "'); this Cairn reads " + kProjectSchema + " — update Cairn to open it");
    }
    throw InputError(source + ": schema '" + schema + "' is not " + kProjectSchema);
  }
  Project project;
  project.library = Text(j, "library", source);
  const double count = Number(j, "tower_count", source);
  if (count < 1 || count > 1000 || count != std::floor(count)) {
    throw InputError(source + ": 'tower_count' must be a whole number in 1..1000");
  }
  project.tower_count = static_cast<int>(count);
  project.plan = planning::PlanFromJson(Member(j, "plan", source), source + ": plan");

  const json& overrides = Object(j, "overrides", source);
  for (auto it = overrides.begin(); it != overrides.end(); ++it) {
    const std::string where = source + ": overrides." + it.key();
    if (!it->is_object()) throw InputError(where + " must be an object");
    StoneOverride entry;
    if (it->contains("density_kg_m3")) {
      entry.density = Number(*it, "density_kg_m3", where);
      if (*entry.density <= 0) throw InputError(where + ": 'density_kg_m3' must be positive");
    }
    if (it->contains("friction")) {
      entry.friction = Number(*it, "friction", where);
      if (*entry.friction < 0) throw InputError(where + ": 'friction' must not be negative");
    }
    project.overrides[it.key()] = entry;
  }

  const json& camera = Object(j, "camera", source);
  const std::string cw = source + ": camera";
  const json& target = Member(camera, "target", cw);
  if (!target.is_array() || target.size() != 3 ||
      !std::all_of(target.begin(), target.end(), [](const json& v) { return v.is_number(); })) {
    throw InputError(cw + ": 'target' must be [x, y, z]");
  }
  project.camera.target = {target[0].get<double>(), target[1].get<double>(),
                           target[2].get<double>()};
  project.camera.distance = Number(camera, "distance_m", cw);
  if (project.camera.distance <= 0) throw InputError(cw + ": 'distance_m' must be positive");
  project.camera.yaw = Number(camera, "yaw_rad", cw);
  project.camera.pitch = Number(camera, "pitch_rad", cw);

  const json& display = Object(j, "display", source);
  const std::string dw = source + ": display";
  project.toggles.contacts = Boolean(display, "contacts", dw);
  project.toggles.support_polygons = Boolean(display, "support_polygons", dw);
  project.toggles.centers_of_mass = Boolean(display, "centers_of_mass", dw);
  project.toggles.collision_shapes = Boolean(display, "collision_shapes", dw);
  project.toggles.ghosts = Boolean(display, "ghosts", dw);
  return project;
}

Project ReadProject(const std::filesystem::path& path) {
  return ProjectFromJson(ParseJson(ReadFile(path), path.string()), path.string());
}

void WriteProject(const Project& project, const std::filesystem::path& path) {
  WriteFileAtomically(path, ProjectToJson(project).dump(2) + "\n");
}

std::filesystem::path AutosavePath(const std::filesystem::path& project_path,
                                   const std::filesystem::path& untitled_folder) {
  if (project_path.empty()) return untitled_folder / "untitled.cairn.autosave";
  return project_path.parent_path() / ("." + project_path.filename().string() + ".autosave");
}

std::filesystem::path UserStateFolder() {
  if (const char* state = std::getenv("XDG_STATE_HOME"); state && *state) {
    return std::filesystem::path(state) / "cairn";
  }
  if (const char* home = std::getenv("HOME"); home && *home) {
    return std::filesystem::path(home) / ".local" / "state" / "cairn";
  }
  return std::filesystem::temp_directory_path() / "cairn";
}

RecentFiles::RecentFiles(std::filesystem::path store, size_t capacity)
    : store_(std::move(store)), capacity_(std::max<size_t>(1, capacity)) {}

std::string RecentFiles::Load() {
  entries_.clear();
  std::error_code ignored;
  if (!std::filesystem::exists(store_, ignored)) return "";
  try {
    const json document = json::parse(ReadFile(store_));
    if (!document.is_object() || document.value("schema", "") != "cairn.recent/1" ||
        !document.contains("files") || !document["files"].is_array()) {
      return store_.string() + ": not a cairn.recent/1 list; starting an empty one";
    }
    for (const json& file : document["files"]) {
      if (file.is_string() && entries_.size() < capacity_)
        entries_.emplace_back(file.get<std::string>());
    }
  } catch (const std::exception& error) {
    entries_.clear();
    return store_.string() + ": unreadable (" + error.what() + "); starting an empty list";
  }
  return "";
}

void RecentFiles::Add(const std::filesystem::path& file) {
  std::error_code ignored;
  std::filesystem::path absolute = std::filesystem::absolute(file, ignored).lexically_normal();
  entries_.erase(std::remove(entries_.begin(), entries_.end(), absolute), entries_.end());
  entries_.insert(entries_.begin(), absolute);
  if (entries_.size() > capacity_) entries_.resize(capacity_);
}

void RecentFiles::Save() const {
  std::error_code error;
  std::filesystem::create_directories(store_.parent_path(), error);
  if (error) {
    throw InputError(store_.parent_path().string() + ": cannot create folder (" + error.message() +
                     ")");
  }
  json files = json::array();
  for (const auto& entry : entries_) files.push_back(entry.string());
  WriteFileAtomically(store_, json{{"schema", "cairn.recent/1"}, {"files", files}}.dump(2) + "\n");
}

}  // namespace cairn::project
