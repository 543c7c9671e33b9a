#include "engine/stones/stone_library.h"

#include <tbb/parallel_for.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <type_traits>

#include "engine/core/atomic_file.h"
#include "engine/core/content_hash.h"
#include "engine/core/error.h"
#include "engine/core/json_text.h"
#include "engine/geometry/convex_hull.h"
#include "engine/geometry/mass_properties.h"
#include "engine/geometry/mesh_io.h"
#include "engine/geometry/mesh_repair.h"
#include "engine/geometry/mesh_simplify.h"
#include "engine/geometry/mesh_validation.h"

namespace cairn::stones {

namespace fs = std::filesystem;
using geometry::TriangleMesh;
using Json = nlohmann::ordered_json;

namespace {

constexpr const char* kSchema = "cairn.stones/1";
// Bump when the pipeline changes what it caches (simulation or collision
// meshes, status, warnings), so old caches are rebuilt instead of trusted.
constexpr int kCacheVersion = 1;
constexpr double kMaxSimulationVolumeError = 0.02;
// Plausible stones are 1 cm to 2 m across their largest extent.
constexpr double kMinStoneSize = 0.01, kMaxStoneSize = 2.0;
constexpr const char* kAutoUnit = "auto";

std::string Join(const std::vector<std::string>& parts, const std::string& separator) {
  std::string out;
  for (size_t i = 0; i < parts.size(); ++i) out += (i ? separator : "") + parts[i];
  return out;
}

std::string FormatNumber(double value, const char* format = "%.3g") {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, format, value);
  return buffer;
}

// Values written to the manifest are rounded to 9 significant digits: ample
// for stones, and the last bits of a sum never make two manifests differ.
double Rounded(double value) {
  if (!std::isfinite(value) || value == 0.0) return 0.0;
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.9g", value);
  return std::strtod(buffer, nullptr);
}

// Colours are floats: 4 decimals is finer than any display shows.
double RoundedColor(float value) {
  return std::round(static_cast<double>(value) * 1e4) / 1e4;
}

Json VectorJson(const Eigen::Vector3d& v) {
  return Json::array({Rounded(v.x()), Rounded(v.y()), Rounded(v.z())});
}

std::string HashHex(const std::string& bytes) {
  return "fnv1a64:" + ContentHash().Bytes(bytes.data(), bytes.size()).Hex();
}

float SrgbToLinear(float c) {
  c = std::clamp(c, 0.0f, 1.0f);
  return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f);
}

// Meshes Cairn writes hold 6 decimals of their unit (1 µm in metres). Meshes
// that will be written are rounded to exactly that at build time, so a saved
// and reloaded stone is bit-identical to the one built in memory.
void QuantizeToFileGrid(TriangleMesh& mesh, double unit_scale) {
  for (auto& v : mesh.vertices) {
    for (int k = 0; k < 3; ++k) v[k] = std::round(v[k] / unit_scale * 1e6) / 1e6 * unit_scale;
  }
}

void QuantizeToFileGrid(std::vector<Eigen::Vector3d>& points) {
  for (auto& v : points) {
    for (int k = 0; k < 3; ++k) v[k] = std::round(v[k] * 1e6) / 1e6;
  }
}

Stone Refuse(Stone stone, const std::string& why) {
  stone.status = StoneStatus::kRefused;
  stone.refusal = why;
  stone.mesh = {};
  stone.simulation_mesh = {};
  stone.collision_parts.clear();
  stone.mass = {};
  return stone;
}

geometry::MassProperties ComputeStoneMass(const Stone& stone) {
  geometry::MassProperties mass =
      stone.measured_mass ? geometry::ComputeMassPropertiesForMass(stone.mesh, *stone.measured_mass)
                          : geometry::ComputeMassProperties(stone.mesh, stone.density);
  if (stone.center_of_mass_override) {
    // Inertia about the new point by the parallel-axis theorem: the best
    // estimate without knowing how the density varies.
    const Eigen::Vector3d d = *stone.center_of_mass_override - mass.center_of_mass;
    mass.inertia += mass.mass * (d.squaredNorm() * Eigen::Matrix3d::Identity() - d * d.transpose());
    mass.center_of_mass = *stone.center_of_mass_override;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(mass.inertia);
    mass.principal_moments = solver.eigenvalues();
    mass.principal_axes = solver.eigenvectors();
    if (mass.principal_axes.determinant() < 0.0) mass.principal_axes.col(2) *= -1.0;
  }
  return mass;
}

// Collision parts and hull ratio from the simulation mesh.
void BuildCollision(Stone& stone) {
  const TriangleMesh hull = geometry::ComputeConvexHull(stone.simulation_mesh.vertices);
  stone.collision_parts.clear();
  if (stone.collision_kind == CollisionKind::kDecomposition) {
    for (auto& points : geometry::DecomposeConvex(stone.simulation_mesh)) {
      QuantizeToFileGrid(points);
      stone.collision_parts.push_back(ConvexPart{std::move(points)});
    }
  } else if (!hull.empty()) {
    std::vector<Eigen::Vector3d> points = hull.vertices;
    QuantizeToFileGrid(points);
    stone.collision_parts.push_back(ConvexPart{std::move(points)});
  }
  stone.hull_volume_ratio = hull.empty() ? 0.0 : hull.SignedVolume() / stone.mass.volume;
}

Stone StoneFromOptions(const std::string& id, const ImportOptions& options) {
  Stone stone;
  stone.id = id;
  stone.unit = options.unit;
  stone.unit_scale = geometry::UnitScale(options.unit);
  stone.density = options.density;
  stone.measured_mass = options.mass;
  stone.center_of_mass_override = options.center_of_mass_override;
  stone.friction = options.friction;
  stone.restitution = options.restitution;
  stone.collision_kind = options.collision;
  stone.simulation_faces = options.simulation_faces;
  return stone;
}

// ---- the cache: our own OBJ text, read without assimp -------------------

// Reads "v x y z", "f a b c" and "o name" lines as written by ExportMesh /
// WritePartsObj. Each "o" starts a new part.
bool ParseCairnObj(const std::string& text, std::vector<TriangleMesh>* parts) {
  parts->clear();
  parts->emplace_back();
  size_t vertex_base = 0, total_vertices = 0;
  const char* p = text.c_str();
  const char* end = p + text.size();
  while (p < end) {
    const char* line_end =
        static_cast<const char*>(std::memchr(p, '\n', static_cast<size_t>(end - p)));
    if (line_end == nullptr) line_end = end;
    if (line_end - p > 2 && p[1] == ' ') {
      char* cursor = nullptr;
      if (p[0] == 'v') {
        Eigen::Vector3d v;
        const char* q = p + 2;
        for (int k = 0; k < 3; ++k) {
          v[k] = std::strtod(q, &cursor);
          if (cursor == q) return false;
          q = cursor;
        }
        if (!v.allFinite()) return false;
        parts->back().vertices.push_back(v);
        ++total_vertices;
      } else if (p[0] == 'f') {
        Eigen::Vector3i f;
        const char* q = p + 2;
        for (int k = 0; k < 3; ++k) {
          const long index = std::strtol(q, &cursor, 10);
          if (cursor == q) return false;
          q = cursor;
          f[k] = static_cast<int>(index - 1 - static_cast<long>(vertex_base));
          if (f[k] < 0 || f[k] >= static_cast<int>(parts->back().vertices.size())) return false;
        }
        parts->back().faces.push_back(f);
      } else if (p[0] == 'o') {
        if (!parts->back().vertices.empty()) parts->emplace_back();
        vertex_base = total_vertices;
      }
    }
    p = line_end + 1;
  }
  if (parts->back().vertices.empty()) parts->pop_back();
  return true;
}

bool ReadCacheObj(const fs::path& file, std::vector<TriangleMesh>* parts) {
  std::string text;
  try {
    text = ReadFile(file);
  } catch (const InputError&) {
    return false;
  }
  return ParseCairnObj(text, parts);
}

bool IsCairnObj(const std::string& bytes) {
  return bytes.rfind("# cairn mesh", 0) == 0;
}

// The welded full mesh of a stone whose file is not Cairn's own OBJ, in
// metres, as raw little-endian doubles and ints: assimp takes milliseconds
// per scan, this a memcpy, and the numbers are bit-identical to the import.
constexpr char kMeshCacheMagic[8] = {'C', 'A', 'I', 'R', 'N', 'M', 'S', '1'};

std::string FormatMeshCache(const TriangleMesh& mesh) {
  const uint32_t counts[2] = {static_cast<uint32_t>(mesh.vertices.size()),
                              static_cast<uint32_t>(mesh.faces.size())};
  std::string out(kMeshCacheMagic, sizeof kMeshCacheMagic);
  out.append(reinterpret_cast<const char*>(counts), sizeof counts);
  for (const auto& v : mesh.vertices)
    out.append(reinterpret_cast<const char*>(v.data()), 3 * sizeof(double));
  for (const auto& f : mesh.faces) {
    const int32_t face[3] = {f[0], f[1], f[2]};
    out.append(reinterpret_cast<const char*>(face), sizeof face);
  }
  return out;
}

bool ParseMeshCache(const std::string& bytes, TriangleMesh* mesh) {
  uint32_t counts[2];
  const size_t header = sizeof kMeshCacheMagic + sizeof counts;
  if (bytes.size() < header ||
      bytes.compare(0, sizeof kMeshCacheMagic, kMeshCacheMagic, sizeof kMeshCacheMagic) != 0) {
    return false;
  }
  std::memcpy(counts, bytes.data() + sizeof kMeshCacheMagic, sizeof counts);
  if (bytes.size() != header + counts[0] * 3 * sizeof(double) + counts[1] * 3 * sizeof(int32_t))
    return false;
  mesh->vertices.resize(counts[0]);
  mesh->faces.resize(counts[1]);
  const char* p = bytes.data() + header;
  for (auto& v : mesh->vertices) {
    std::memcpy(v.data(), p, 3 * sizeof(double));
    p += 3 * sizeof(double);
  }
  for (auto& f : mesh->faces) {
    int32_t face[3];
    std::memcpy(face, p, sizeof face);
    p += sizeof face;
    for (int k = 0; k < 3; ++k) {
      if (face[k] < 0 || static_cast<uint32_t>(face[k]) >= counts[0]) return false;
      f[k] = face[k];
    }
  }
  return true;
}

std::string MeshCacheName(const Stone& stone) {
  return "cache/" + stone.id + ".mesh.bin";
}

// A stone's full mesh on load: Cairn's own OBJ (repaired and generated
// stones) is parsed exactly; other files come from the binary cache, or
// through ImportMesh when it is missing.
TriangleMesh ReadStoneMesh(const fs::path& dir, const Stone& stone, const std::string& bytes) {
  if (IsCairnObj(bytes)) {
    std::vector<TriangleMesh> parts;
    if (ParseCairnObj(bytes, &parts) && parts.size() == 1) {
      for (auto& v : parts.front().vertices) v *= stone.unit_scale;
      return std::move(parts.front());
    }
  }
  TriangleMesh mesh;
  std::error_code error;
  const fs::path cache = dir / MeshCacheName(stone);
  if (fs::is_regular_file(cache, error) && ParseMeshCache(ReadFile(cache), &mesh)) return mesh;
  mesh = geometry::ImportMesh(dir / stone.mesh_file, stone.unit_scale);
  mesh.colors.clear();
  return mesh;
}

std::string FormatPartsObj(const std::vector<ConvexPart>& parts) {
  std::string out = "# cairn collision parts: " + std::to_string(parts.size()) +
                    " convex hulls, metres, mesh-file frame\n";
  size_t base = 0;
  for (size_t i = 0; i < parts.size(); ++i) {
    const TriangleMesh hull = geometry::ComputeConvexHull(parts[i].points);
    out += "o part_" + std::to_string(i) + "\n";
    std::string body = geometry::FormatMesh(hull, ".obj");
    // Re-base the face indices: OBJ indices are global to the file.
    std::istringstream lines(body);
    std::string line;
    while (std::getline(lines, line)) {
      if (line.rfind("v ", 0) == 0) {
        out += line + "\n";
      } else if (line.rfind("f ", 0) == 0) {
        std::istringstream fields(line.substr(2));
        long a, b, c;
        fields >> a >> b >> c;
        out += "f " + std::to_string(a + static_cast<long>(base)) + " " +
               std::to_string(b + static_cast<long>(base)) + " " +
               std::to_string(c + static_cast<long>(base)) + "\n";
      }
    }
    base += hull.vertices.size();
  }
  return out;
}

// What the cached meshes depend on: the mesh file's bytes and the options
// that shape them. Density, friction or a centre-of-mass override do not:
// mass properties are recomputed on every load (microseconds).
std::string CacheKey(const std::string& file_bytes, const Stone& stone) {
  return HashHex(file_bytes + "\n" + stone.unit + "\n" + std::to_string(stone.simulation_faces) +
                 "\n" + ToString(stone.collision_kind) + "\n" + std::to_string(kCacheVersion));
}

std::string SimulationCacheName(const Stone& stone) {
  return "cache/" + stone.id + ".sim.obj";
}
std::string CollisionCacheName(const Stone& stone) {
  return "cache/" + stone.id + ".collision.obj";
}

// ---- manifest ---------------------------------------------------------

Json StoneJson(const Stone& stone, const std::string& cache_key) {
  Json entry;
  entry["id"] = stone.id;
  entry["file"] = stone.mesh_file;
  entry["unit"] = stone.unit;
  if (stone.measured_mass) {
    entry["mass_kg"] = Rounded(*stone.measured_mass);
  } else {
    entry["density_kg_m3"] = Rounded(stone.density);
  }
  entry["friction"] = Rounded(stone.friction);
  entry["restitution"] = Rounded(stone.restitution);
  if (stone.center_of_mass_override) {
    entry["center_of_mass_override_m"] = VectorJson(*stone.center_of_mass_override);
  }
  entry["color"] = Json::array({RoundedColor(stone.color.x()), RoundedColor(stone.color.y()),
                                RoundedColor(stone.color.z())});
  entry["collision"] = ToString(stone.collision_kind);
  entry["simulation_faces"] = stone.simulation_faces;
  if (!stone.model_cloud_file.empty()) entry["model_cloud"] = stone.model_cloud_file;
  if (stone.estimate) {
    entry["estimated"] = {{"method", stone.estimate->method},
                          {"volume_low_m3", Rounded(stone.estimate->volume_low)},
                          {"volume_high_m3", Rounded(stone.estimate->volume_high)},
                          {"source", stone.estimate->source}};
  }

  Json computed;
  computed["cache_key"] = cache_key;
  computed["status"] = ToString(stone.status);
  computed["warnings"] = stone.warnings;
  if (stone.status == StoneStatus::kRefused) {
    computed["refusal"] = stone.refusal;
  } else {
    const auto& m = stone.mass;
    computed["volume_m3"] = Rounded(m.volume);
    computed["mass_kg"] = Rounded(m.mass);
    computed["com_m"] = VectorJson(m.center_of_mass);
    Json inertia = Json::array();
    for (int r = 0; r < 3; ++r) inertia.push_back(VectorJson(m.inertia.row(r).transpose()));
    computed["inertia_kg_m2"] = inertia;
    computed["extents_m"] = VectorJson(stone.mesh.Bounds().sizes());
    computed["faces"] = stone.mesh.faces.size();
    computed["simulation_mesh"] = SimulationCacheName(stone);
    computed["simulation_mesh_faces"] = stone.simulation_mesh.faces.size();
    computed["collision_mesh"] = CollisionCacheName(stone);
    computed["collision_parts"] = stone.collision_parts.size();
    computed["hull_volume_ratio"] = Rounded(stone.hull_volume_ratio);
  }
  entry["computed"] = computed;
  return entry;
}

template <typename T>
T Field(const Json& object, const char* key, const T& fallback, const std::string& where) {
  if (!object.contains(key)) return fallback;
  if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
    // nlohmann converts a float to an integer type unchecked (undefined
    // behaviour past its range: a fuzzed simulation_faces of 5e113).
    if (!object.at(key).is_number_integer()) {
      throw InputError(where + ": field '" + key + "' must be a whole number");
    }
  }
  try {
    return object.at(key).get<T>();
  } catch (const Json::exception&) {
    throw InputError(where + ": field '" + key + "' has the wrong type");
  }
}

Eigen::Vector3d VectorField(const Json& object, const char* key, const std::string& where) {
  const Json& value = object.at(key);
  if (!value.is_array() || value.size() != 3) {
    throw InputError(where + ": field '" + key + "' must be an array of 3 numbers");
  }
  Eigen::Vector3d v;
  for (int k = 0; k < 3; ++k) {
    if (!value[static_cast<size_t>(k)].is_number()) {
      throw InputError(where + ": field '" + key + "' must be an array of 3 numbers");
    }
    v[k] = value[static_cast<size_t>(k)].get<double>();
  }
  if (!v.allFinite()) throw InputError(where + ": field '" + key + "' is not finite");
  return v;
}

// Reads the person-editable part of a manifest entry into options + stone.
Stone SpecFromJson(const Json& entry, const std::string& where, ImportOptions* options) {
  if (!entry.is_object()) throw InputError(where + ": each stone must be a JSON object");
  const std::string id = Field<std::string>(entry, "id", "", where);
  if (id.empty()) throw InputError(where + ": a stone has no 'id'");
  const std::string stone_where = where + ": stone '" + id + "'";
  ImportOptions& o = *options;
  o.unit = Field<std::string>(entry, "unit", "m", stone_where);
  o.density = Field<double>(entry, "density_kg_m3", 2600.0, stone_where);
  if (entry.contains("mass_kg")) o.mass = Field<double>(entry, "mass_kg", 0.0, stone_where);
  o.friction = Field<double>(entry, "friction", 0.6, stone_where);
  o.restitution = Field<double>(entry, "restitution", 0.0, stone_where);
  o.simulation_faces = Field<int>(entry, "simulation_faces", 500, stone_where);
  try {
    o.collision =
        ParseCollisionKind(Field<std::string>(entry, "collision", "convex_hull", stone_where));
    ValidateImportOptions(o);
  } catch (const InputError& error) {
    throw InputError(stone_where + ": " + error.what());
  }
  if (entry.contains("center_of_mass_override_m")) {
    o.center_of_mass_override = VectorField(entry, "center_of_mass_override_m", stone_where);
  }
  Stone stone = StoneFromOptions(id, o);
  stone.mesh_file = Field<std::string>(entry, "file", "", stone_where);
  if (stone.mesh_file.empty()) throw InputError(stone_where + ": no 'file'");
  stone.model_cloud_file = Field<std::string>(entry, "model_cloud", "", stone_where);
  std::error_code error;
  if (!stone.model_cloud_file.empty() &&
      !fs::is_regular_file(fs::path(where).parent_path() / stone.model_cloud_file, error)) {
    throw InputError(stone_where + ": model cloud '" + stone.model_cloud_file + "' is missing");
  }
  if (entry.contains("estimated")) {
    const Json& estimated = entry.at("estimated");
    const std::string where_estimated = stone_where + ": 'estimated'";
    if (!estimated.is_object()) throw InputError(where_estimated + " must be an object");
    StoneEstimate estimate;
    estimate.method = Field<std::string>(estimated, "method", "", where_estimated);
    estimate.volume_low = Field<double>(estimated, "volume_low_m3", 0.0, where_estimated);
    estimate.volume_high = Field<double>(estimated, "volume_high_m3", 0.0, where_estimated);
    estimate.source = Field<std::string>(estimated, "source", "", where_estimated);
    if (!(estimate.volume_low >= 0.0 && estimate.volume_high >= estimate.volume_low))
      throw InputError(where_estimated + ": need 0 <= volume_low_m3 <= volume_high_m3");
    stone.estimate = estimate;
  }
  if (entry.contains("color")) {
    const Eigen::Vector3d c = VectorField(entry, "color", stone_where);
    stone.color = c.cwiseMax(0.0).cwiseMin(1.0).cast<float>();
  }
  return stone;
}

// Loads one stone of a manifest: from the cache when it is current, else
// through the whole pipeline.
Stone LoadStone(const fs::path& dir, const Json& entry, const std::string& where) {
  ImportOptions options;
  Stone spec = SpecFromJson(entry, where, &options);
  const fs::path file = dir / spec.mesh_file;
  std::error_code error;
  if (!fs::is_regular_file(file, error)) {
    throw InputError(where + ": stone '" + spec.id + "': mesh file '" + spec.mesh_file +
                     "' is missing");
  }
  const std::string bytes = ReadFile(file);
  const Json computed = entry.contains("computed") ? entry.at("computed") : Json::object();
  const bool current = computed.is_object() && Field<std::string>(computed, "cache_key", "",
                                                                  where) == CacheKey(bytes, spec);
  if (current) {
    Stone stone = spec;
    stone.warnings = Field<std::vector<std::string>>(computed, "warnings", {}, where);
    const std::string status = Field<std::string>(computed, "status", "", where);
    if (status == "refused") {
      stone.status = StoneStatus::kRefused;
      stone.refusal = Field<std::string>(computed, "refusal", "refused", where);
      return stone;
    }
    std::vector<TriangleMesh> simulation, parts;
    if ((status == "ok" || status == "repaired") &&
        ReadCacheObj(dir / SimulationCacheName(stone), &simulation) && simulation.size() == 1 &&
        ReadCacheObj(dir / CollisionCacheName(stone), &parts) && !parts.empty()) {
      stone.status = status == "ok" ? StoneStatus::kOk : StoneStatus::kRepaired;
      stone.mesh = ReadStoneMesh(dir, stone, bytes);
      stone.simulation_mesh = std::move(simulation.front());
      for (auto& part : parts)
        stone.collision_parts.push_back(ConvexPart{std::move(part.vertices)});
      stone.mass = ComputeStoneMass(stone);
      const TriangleMesh hull = geometry::ComputeConvexHull(stone.simulation_mesh.vertices);
      stone.hull_volume_ratio = hull.empty() ? 0.0 : hull.SignedVolume() / stone.mass.volume;
      return stone;
    }
  }
  // Stale or missing cache: the full pipeline, in memory.
  Stone stone = ImportStone(file, options);
  stone.id = spec.id;
  stone.mesh_file = spec.mesh_file;
  stone.model_cloud_file = spec.model_cloud_file;
  stone.color = spec.color;
  stone.estimate = spec.estimate;
  return stone;
}

}  // namespace

bool IsMeshFile(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  static const std::set<std::string> kExtensions = {".obj",  ".ply", ".stl",
                                                    ".gltf", ".glb", ".off"};
  return kExtensions.count(ext) > 0;
}

fs::path LibraryCacheFolder(const StoneLibrary& library) {
  if (library.root().empty()) return {};
  std::error_code ec;
  if (fs::is_regular_file(library.root() / "manifest.json", ec)) return library.root() / "cache";
  fs::path user_cache;
  if (const char* xdg = std::getenv("XDG_CACHE_HOME"); xdg != nullptr && *xdg == '/') {
    user_cache = xdg;
  } else if (const char* home = std::getenv("HOME"); home != nullptr && *home == '/') {
    user_cache = fs::path(home) / ".cache";
  } else {
    return {};
  }
  const fs::path absolute = fs::weakly_canonical(fs::absolute(library.root(), ec), ec);
  const std::string name = absolute.filename().empty() ? "library" : absolute.filename().string();
  return user_cache / "cairn" / "libraries" /
         (name + "-" + ContentHash().Text(absolute.string()).Hex());
}

StoneLibrary StoneLibrary::Open(const fs::path& dir, const ImportOptions& options) {
  std::error_code ec;
  if (fs::exists(dir / "manifest.json", ec)) return Load(dir);
  return ImportDirectory(dir, options);
}

StoneLibrary StoneLibrary::Open(const fs::path& dir, const std::string& unit) {
  ImportOptions options;
  options.unit = unit;
  return Open(dir, options);
}

// ---- names --------------------------------------------------------------

const char* ToString(StoneStatus status) {
  switch (status) {
    case StoneStatus::kOk:
      return "ok";
    case StoneStatus::kRepaired:
      return "repaired";
    case StoneStatus::kRefused:
      return "refused";
  }
  return "refused";
}

const char* ToString(CollisionKind kind) {
  return kind == CollisionKind::kDecomposition ? "decomposition" : "convex_hull";
}

CollisionKind ParseCollisionKind(const std::string& name) {
  if (name == "convex_hull" || name == "hull") return CollisionKind::kConvexHull;
  if (name == "decomposition" || name == "hacd") return CollisionKind::kDecomposition;
  throw InputError("collision '" + name + "' is not one of convex_hull, decomposition");
}

void ValidateImportOptions(const ImportOptions& options) {
  if (options.unit != kAutoUnit) {
    try {
      geometry::UnitScale(options.unit);
    } catch (const InputError&) {
      throw InputError("unit '" + options.unit + "' is not one of mm, cm, m, auto");
    }
  }
  if (!(options.density > 0.0) || !std::isfinite(options.density)) {
    throw InputError("density " + FormatNumber(options.density) + " kg/m^3 is not positive");
  }
  if (options.mass && (!(*options.mass > 0.0) || !std::isfinite(*options.mass))) {
    throw InputError("mass " + FormatNumber(*options.mass) + " kg is not positive");
  }
  if (options.simulation_faces < 4) {
    throw InputError("simulation face count " + std::to_string(options.simulation_faces) +
                     " is below 4");
  }
  if (!(options.friction >= 0.0) || !std::isfinite(options.friction)) {
    throw InputError("friction " + FormatNumber(options.friction) + " is negative");
  }
  if (!(options.restitution >= 0.0 && options.restitution <= 1.0)) {
    throw InputError("restitution " + FormatNumber(options.restitution) + " is not in 0..1");
  }
  if (options.center_of_mass_override && !options.center_of_mass_override->allFinite()) {
    throw InputError("centre-of-mass override is not finite");
  }
}

namespace {

// The unit (mm, cm, m) that makes a stone whose largest extent is `size`
// (read with `scale` metres per unit) plausible and closest to a typical
// 15 cm on a log scale; "" when none is plausible.
std::string LikelyUnit(double size, double scale) {
  std::string likely;
  double best = 1e300;
  for (const char* candidate : {"mm", "cm", "m"}) {
    const double candidate_size = size / scale * geometry::UnitScale(candidate);
    if (candidate_size < kMinStoneSize || candidate_size > kMaxStoneSize) continue;
    const double distance = std::abs(std::log(candidate_size / 0.15));
    if (distance < best) {
      best = distance;
      likely = candidate;
    }
  }
  return likely;
}

}  // namespace

std::optional<std::string> UnitPlausibilityWarning(const Eigen::Vector3d& extents_m,
                                                   const std::string& unit) {
  const double size = extents_m.maxCoeff();
  if (size >= kMinStoneSize && size <= kMaxStoneSize) return std::nullopt;
  const double scale = geometry::UnitScale(unit);
  const std::string likely = LikelyUnit(size, scale);
  const Eigen::Vector3d in_unit = extents_m / scale;
  std::string warning = "extents " + FormatNumber(in_unit.x()) + " x " + FormatNumber(in_unit.y()) +
                        " x " + FormatNumber(in_unit.z()) + " " + unit +
                        " are implausible for unit " + unit;
  warning += likely.empty() ? "; check the file's unit" : "; the file is probably in " + likely;
  return warning;
}

// ---- the pipeline ------------------------------------------------------

Stone BuildStone(const std::string& id, const std::string& source, TriangleMesh mesh,
                 const ImportOptions& options, std::vector<std::string> import_warnings) {
  ValidateImportOptions(options);
  if (options.unit == kAutoUnit) {
    throw InputError(source + ": unit 'auto' needs the file's own numbers (use ImportStone)");
  }
  Stone stone = StoneFromOptions(id, options);
  stone.warnings = std::move(import_warnings);

  const geometry::MeshDefects defects = geometry::ValidateMesh(mesh);
  if (defects.non_finite_vertices > 0 || defects.invalid_indices > 0 || mesh.faces.empty()) {
    return Refuse(stone, source + ": " +
                             (mesh.faces.empty() ? std::string("no triangle faces")
                                                 : defects.Describe().front()));
  }
  if (auto warning = UnitPlausibilityWarning(mesh.Bounds().sizes(), options.unit)) {
    stone.warnings.push_back(*warning);
  }
  if (mesh.colors.size() == mesh.vertices.size() && !mesh.colors.empty()) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (const auto& c : mesh.colors) {
      sum += Eigen::Vector3d(SrgbToLinear(c.x()), SrgbToLinear(c.y()), SrgbToLinear(c.z()));
    }
    stone.color = (sum / static_cast<double>(mesh.colors.size())).cast<float>();
  }

  if (!defects.IsValidSolid()) {
    const std::string found = Join(defects.Describe(), ", ");
    if (defects.IsClosedManifold() && defects.connected_components == 1 &&
        defects.degenerate_faces == 0 && defects.signed_volume < 0.0) {
      // Closed and consistent but inside out: reverse every face.
      for (auto& face : mesh.faces) std::swap(face[1], face[2]);
      stone.warnings.push_back("repaired: the faces pointed inward; reversed them");
    } else {
      geometry::MeshRepairReport report;
      TriangleMesh repaired = geometry::RepairMesh(mesh, &report);
      if (!report.success) {
        return Refuse(stone, source + ": " + found + "; repair failed: " + report.failure);
      }
      mesh = std::move(repaired);
      QuantizeToFileGrid(mesh, stone.unit_scale);  // it will be saved as a Cairn OBJ
      stone.warnings.push_back("repaired: " + found + ": " + Join(report.actions, ", "));
    }
    stone.status = StoneStatus::kRepaired;
    const geometry::MeshDefects after = geometry::ValidateMesh(mesh);
    if (!after.IsClosedManifold() || !(after.signed_volume > 0.0)) {
      return Refuse(stone, source + ": " + found + "; still " + Join(after.Describe(), ", ") +
                               " after repair");
    }
    if (geometry::HasSelfIntersections(mesh)) {
      stone.warnings.push_back("the repaired surface intersects itself; volume may be off");
    }
  }
  mesh.colors.clear();
  stone.mesh = std::move(mesh);
  try {
    stone.mass = ComputeStoneMass(stone);
  } catch (const std::invalid_argument& error) {
    // A surface that passed the checks above can still enclose no volume
    // the mass properties accept (a fuzzed STL did): refused, not thrown.
    return Refuse(stone, source + ": " + error.what());
  }

  try {
    stone.simulation_mesh = geometry::SimplifyMesh(stone.mesh, options.simulation_faces);
    QuantizeToFileGrid(stone.simulation_mesh, 1.0);  // cached in metres
  } catch (const std::exception& error) {
    return Refuse(stone, source + ": cannot make a simulation mesh: " + error.what());
  }
  const geometry::MeshDefects simulation_defects = geometry::ValidateMesh(stone.simulation_mesh);
  const double volume_error =
      std::abs(simulation_defects.signed_volume - stone.mass.volume) / stone.mass.volume;
  if (!simulation_defects.IsClosedManifold() || volume_error > kMaxSimulationVolumeError) {
    return Refuse(stone, source + ": the simulation mesh of " +
                             std::to_string(stone.simulation_mesh.faces.size()) +
                             " faces is not closed or changes the volume by " +
                             FormatNumber(100.0 * volume_error) + "%");
  }
  BuildCollision(stone);
  return stone;
}

Stone ImportStone(const fs::path& file, const ImportOptions& requested) {
  ValidateImportOptions(requested);
  ImportOptions options = requested;
  const bool auto_unit = requested.unit == kAutoUnit;
  if (auto_unit) options.unit = "m";  // read as metres, then choose
  const std::string id = file.stem().string();
  geometry::MeshImportReport report;
  TriangleMesh mesh;
  try {
    mesh = geometry::ImportMeshWithReport(file, geometry::UnitScale(options.unit), &report);
    if (auto_unit) {
      options.unit = LikelyUnit(mesh.Bounds().sizes().maxCoeff(), 1.0);
      if (options.unit.empty()) options.unit = "m";  // no unit is plausible: warned below
      const double scale = geometry::UnitScale(options.unit);
      for (auto& v : mesh.vertices) v *= scale;
      report.warnings.push_back("unit auto: read as " + options.unit);
    }
  } catch (const InputError& error) {
    Stone stone = StoneFromOptions(id, options);
    stone.mesh_file = file.filename().string();
    return Refuse(std::move(stone), error.what());
  }
  const int welded_boundary_edges = geometry::ValidateMesh(mesh).boundary_edges;
  Stone stone = BuildStone(id, file.string(), std::move(mesh), options, report.warnings);
  stone.mesh_file = file.filename().string();
  if (report.file_boundary_edges > welded_boundary_edges && stone.status != StoneStatus::kRefused) {
    // The file's own indexing is open; welding coincident vertices closed some
    // or all of it. That is a repair the user should know about.
    const int closed = report.file_boundary_edges - welded_boundary_edges;
    if (stone.status == StoneStatus::kOk) stone.status = StoneStatus::kRepaired;
    stone.warnings.insert(
        stone.warnings.begin() + static_cast<long>(report.warnings.size()),
        "repaired: " + std::to_string(report.file_boundary_edges) +
            " boundary edges (holes) in the file's vertex indexing; welding " +
            std::to_string(report.welded_vertices) + " duplicate vertices closed " +
            (welded_boundary_edges == 0 ? std::string("them all")
                                        : std::to_string(std::max(0, closed)) + " of them"));
  }
  return stone;
}

// ---- the library -------------------------------------------------------

StoneLibrary StoneLibrary::Load(const fs::path& dir) {
  const fs::path manifest_path = dir / "manifest.json";
  const std::string where = manifest_path.string();
  std::error_code error;
  if (!fs::is_directory(dir, error))
    throw InputError(dir.string() + ": not a stone library folder");
  if (!fs::is_regular_file(manifest_path, error)) throw InputError(where + ": no such file");
  const Json manifest = ParseJson(ReadFile(manifest_path), where);
  if (!manifest.is_object()) throw InputError(where + ": the manifest must be a JSON object");
  const std::string schema = Field<std::string>(manifest, "schema", "", where);
  if (schema != kSchema) {
    throw InputError(where + ": schema '" + schema + "' is not '" + kSchema + "'");
  }
  if (!manifest.contains("stones") || !manifest.at("stones").is_array()) {
    throw InputError(where + ": no 'stones' array");
  }
  StoneLibrary library;
  library.root_ = dir;
  if (manifest.contains("import") && manifest.at("import").is_object()) {
    const Json& o = manifest.at("import");
    library.options_.unit = Field<std::string>(o, "unit", "cm", where);
    library.options_.density = Field<double>(o, "density_kg_m3", 2600.0, where);
    library.options_.simulation_faces = Field<int>(o, "simulation_faces", 500, where);
    library.options_.friction = Field<double>(o, "friction", 0.6, where);
  }
  const Json& entries = manifest.at("stones");
  std::set<std::string> ids;
  for (const Json& entry : entries) {
    const std::string id = entry.is_object() ? Field<std::string>(entry, "id", "", where) : "";
    if (!id.empty() && !ids.insert(id).second) {
      throw InputError(where + ": stone id '" + id + "' appears twice");
    }
  }
  library.stones_.resize(entries.size());
  // Stones are independent; loading in parallel keeps a large library quick.
  std::vector<std::string> errors(entries.size());
  tbb::parallel_for(size_t{0}, entries.size(), [&](size_t i) {
    try {
      library.stones_[i] = LoadStone(dir, entries[i], where);
    } catch (const InputError& load_error) {
      errors[i] = load_error.what();
    }
  });
  for (const auto& message : errors) {
    if (!message.empty()) throw InputError(message);
  }
  return library;
}

StoneLibrary StoneLibrary::ImportDirectory(const fs::path& dir, const ImportOptions& options) {
  ValidateImportOptions(options);
  std::error_code error;
  if (!fs::is_directory(dir, error)) throw InputError(dir.string() + ": not a folder");
  std::vector<fs::path> files;
  for (const auto& item : fs::directory_iterator(dir, error)) {
    // Repaired copies Cairn wrote beside the scans are not stones of their own.
    const std::string name = item.path().filename().string();
    const bool repaired_copy =
        name.size() > 13 && name.compare(name.size() - 13, 13, ".repaired.obj") == 0;
    if (item.is_regular_file() && IsMeshFile(item.path()) && !repaired_copy) {
      files.push_back(item.path());
    }
  }
  if (error) throw InputError(dir.string() + ": cannot list: " + error.message());
  std::sort(files.begin(), files.end());
  if (files.empty())
    throw InputError(dir.string() + ": no mesh files (.obj .ply .stl .gltf .glb .off)");
  std::map<std::string, fs::path> stems;
  for (const auto& file : files) {
    auto [it, inserted] = stems.emplace(file.stem().string(), file);
    if (!inserted) {
      throw InputError(dir.string() + ": '" + it->second.filename().string() + "' and '" +
                       file.filename().string() + "' would both be stone '" + it->first + "'");
    }
  }
  StoneLibrary library;
  library.root_ = dir;
  library.options_ = options;
  library.stones_.resize(files.size());
  tbb::parallel_for(size_t{0}, files.size(), [&](size_t i) {
    library.stones_[i] = ImportStone(files[i], options);
    // A point cloud of the same name is the stone's model for detection.
    fs::path cloud = files[i];
    cloud.replace_extension(".pcd");
    std::error_code cloud_error;
    if (fs::is_regular_file(cloud, cloud_error)) {
      library.stones_[i].model_cloud_file = cloud.filename().string();
    }
  });
  return library;
}

StoneLibrary StoneLibrary::FromStones(std::vector<Stone> stones) {
  std::set<std::string> ids;
  for (const auto& stone : stones) {
    if (!ids.insert(stone.id).second) throw InputError("stone id '" + stone.id + "' appears twice");
  }
  StoneLibrary library;
  library.stones_ = std::move(stones);
  return library;
}

void StoneLibrary::Add(Stone stone) {
  for (const Stone& other : stones_) {
    if (other.id == stone.id) throw InputError("stone id '" + stone.id + "' appears twice");
  }
  stones_.push_back(std::move(stone));
}

const Stone& StoneLibrary::Get(const std::string& id) const {
  for (const auto& stone : stones_) {
    if (stone.id == id) return stone;
  }
  throw InputError("unknown stone id '" + id + "' in library " +
                   (root_.empty() ? std::string("(in memory)") : root_.string()));
}

void StoneLibrary::Save(const fs::path& dir) const {
  std::error_code error;
  fs::create_directories(dir / "cache", error);
  if (error) throw InputError(dir.string() + ": cannot create folder: " + error.message());
  const bool same_root = !root_.empty() && fs::exists(root_) &&
                         fs::equivalent(fs::absolute(root_), fs::absolute(dir), error);

  Json manifest;
  manifest["schema"] = kSchema;
  Json import;
  import["unit"] = options_.unit;
  import["density_kg_m3"] = Rounded(options_.density);
  import["simulation_faces"] = options_.simulation_faces;
  import["collision"] = ToString(options_.collision);
  import["friction"] = Rounded(options_.friction);
  manifest["import"] = import;
  Json entries = Json::array();
  for (const Stone& original : stones_) {
    Stone stone = original;
    std::string bytes;
    const fs::path source = root_.empty() ? fs::path() : root_ / stone.mesh_file;
    const bool have_source =
        !root_.empty() && !stone.mesh_file.empty() && fs::is_regular_file(source, error);
    if (stone.status == StoneStatus::kRepaired || !have_source) {
      if (stone.mesh.empty()) {
        throw InputError(dir.string() + ": stone '" + stone.id + "' has neither a mesh nor a file");
      }
      // Repaired and generated meshes are written in the stone's own unit, so
      // the manifest's unit stays true; a repaired scan never overwrites its
      // original.
      if (stone.status == StoneStatus::kRepaired) stone.mesh_file = stone.id + ".repaired.obj";
      if (stone.mesh_file.empty()) stone.mesh_file = stone.id + ".obj";
      TriangleMesh in_file_units = stone.mesh;
      for (auto& v : in_file_units.vertices) v /= stone.unit_scale;
      bytes = geometry::FormatMesh(in_file_units, ".obj");
      WriteFileAtomically(dir / stone.mesh_file, bytes);
    } else {
      bytes = ReadFile(source);
      if (!same_root) WriteFileAtomically(dir / stone.mesh_file, bytes);
    }
    if (!stone.model_cloud_file.empty() && !same_root && !root_.empty()) {
      const fs::path cloud = root_ / stone.model_cloud_file;
      if (fs::is_regular_file(cloud, error)) {
        WriteFileAtomically(dir / stone.model_cloud_file, ReadFile(cloud));
      }
    }
    if (stone.status != StoneStatus::kRefused) {
      if (!IsCairnObj(bytes)) {
        WriteFileAtomically(dir / MeshCacheName(stone), FormatMeshCache(stone.mesh));
      }
      WriteFileAtomically(dir / SimulationCacheName(stone),
                          geometry::FormatMesh(stone.simulation_mesh, ".obj"));
      WriteFileAtomically(dir / CollisionCacheName(stone), FormatPartsObj(stone.collision_parts));
    }
    entries.push_back(StoneJson(stone, CacheKey(bytes, stone)));
  }
  manifest["stones"] = entries;
  WriteFileAtomically(dir / "manifest.json", manifest.dump(2) + "\n");
}

}  // namespace cairn::stones
