#include "engine/geometry/mesh_io.h"

#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <assimp/DefaultLogger.hpp>
#include <assimp/Importer.hpp>
#include <assimp/LogStream.hpp>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <mutex>
#include <sstream>
#include <unordered_map>

#include "engine/core/atomic_file.h"
#include "engine/core/error.h"
#include "engine/geometry/ply_header.h"

namespace cairn::geometry {

namespace {

std::string Name(const std::filesystem::path& file) {
  return file.string();
}

// ---- assimp log capture -------------------------------------------------
// assimp reports recoverable problems (a missing .mtl, …) through its global
// logger. Cairn never lets a library print: one process-wide logger sends
// every warning and error to a buffer of the thread doing the import, and
// ImportMesh turns that buffer into warnings.
thread_local std::vector<std::string>* t_assimp_messages = nullptr;

class CapturingLogStream : public Assimp::LogStream {
 public:
  void write(const char* message) override {
    if (t_assimp_messages == nullptr || message == nullptr) return;
    std::string text(message);
    while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
    t_assimp_messages->push_back(std::move(text));
  }
};

void InstallAssimpLogger() {
  static std::once_flag once;
  std::call_once(once, [] {
    Assimp::DefaultLogger::create("", Assimp::Logger::NORMAL, 0, nullptr);
    Assimp::DefaultLogger::get()->attachStream(new CapturingLogStream,
                                               Assimp::Logger::Warn | Assimp::Logger::Err);
  });
}

// Assimp prefixes messages with "Warn,  T0: " or "Error, T0: ".
std::string StripAssimpPrefix(const std::string& message) {
  const auto colon = message.find(": ");
  if (colon != std::string::npos && colon < 16) return message.substr(colon + 2);
  return message;
}

// Turns an assimp message into a warning for the user, or "" for noise that
// says nothing about the stone (assimp's own bookkeeping).
std::string AssimpWarning(const std::string& message) {
  // "OBJ: Unable to locate material file stone_150.mtl" (once by name, once by path)
  const std::string key = "material file ";
  const auto pos = message.find(key);
  if (pos != std::string::npos) {
    const std::string name =
        std::filesystem::path(message.substr(pos + key.size())).filename().string();
    return "material library '" + name + "' is missing (materials are not used)";
  }
  if (message.find("failed to locate material") != std::string::npos) return {};
  if (message.find("No object detected to attach") != std::string::npos) return {};
  return "assimp: " + message;
}

// Boundary edges of an OBJ's faces in its own "v" numbering.
int ObjBoundaryEdges(const std::string& text, long* file_vertices) {
  std::unordered_map<uint64_t, int> uses;
  std::istringstream lines(text);
  std::string line;
  long vertex_count = 0;
  while (std::getline(lines, line)) {
    if (line.size() < 2 || (line[1] != ' ' && line[1] != '\t')) continue;
    if (line[0] == 'v') {
      ++vertex_count;
      continue;
    }
    if (line[0] != 'f') continue;
    std::istringstream fields(line.substr(2));
    std::vector<long> corners;
    std::string token;
    while (fields >> token) {
      long index = std::strtol(token.c_str(), nullptr, 10);
      if (index < 0) index = vertex_count + 1 + index;  // relative indices
      corners.push_back(index);
    }
    for (size_t k = 0; k < corners.size(); ++k) {
      const uint64_t a = static_cast<uint64_t>(corners[k]);
      const uint64_t b = static_cast<uint64_t>(corners[(k + 1) % corners.size()]);
      ++uses[(std::min(a, b) << 32) | std::max(a, b)];
    }
  }
  int boundary = 0;
  for (const auto& [edge, count] : uses) boundary += count == 1;
  *file_vertices = vertex_count;
  return boundary;
}

// OBJ: assimp reads a non-number as 0 and skips lines it cannot parse, so a
// cheap textual check catches what it would hide: non-finite coordinates and
// a file cut off in the middle of a line.
void CheckObjText(const std::filesystem::path& file, const std::string& text) {
  if (!text.empty() && text.back() != '\n') {
    // The last line is incomplete: a truncated write or download.
    const auto last_start = text.find_last_of('\n');
    const std::string last = text.substr(last_start == std::string::npos ? 0 : last_start + 1);
    std::istringstream line(last);
    std::string tag;
    line >> tag;
    int count = 0;
    std::string token;
    while (line >> token) ++count;
    if ((tag == "v" && count < 3) || (tag == "f" && count < 3)) {
      throw InputError(Name(file) + ": truncated (the last line '" + last + "' is incomplete)");
    }
  }
  std::istringstream lines(text);
  std::string line_text;
  int line_number = 0;
  while (std::getline(lines, line_text)) {
    ++line_number;
    if (line_text.size() < 2 || line_text[0] != 'v' ||
        (line_text[1] != ' ' && line_text[1] != '\t'))
      continue;
    std::istringstream line(line_text.substr(2));
    std::string token;
    for (int axis = 0; axis < 3 && line >> token; ++axis) {
      char* end = nullptr;
      const double value = std::strtod(token.c_str(), &end);
      if (end == token.c_str() || *end != '\0') {
        throw InputError(Name(file) + ": line " + std::to_string(line_number) +
                         ": vertex coordinate '" + token + "' is not a number");
      }
      if (!std::isfinite(value)) {
        throw InputError(Name(file) + ": line " + std::to_string(line_number) +
                         ": non-finite vertex coordinate '" + token + "'");
      }
    }
  }
}

struct PositionKey {
  uint64_t x, y, z;
  bool operator==(const PositionKey& other) const {
    return x == other.x && y == other.y && z == other.z;
  }
};
struct PositionKeyHash {
  size_t operator()(const PositionKey& k) const {
    uint64_t h = k.x * 0x9E3779B97F4A7C15ull;
    h ^= k.y + 0x9E3779B97F4A7C15ull + (h << 6) + (h >> 2);
    h ^= k.z + 0x9E3779B97F4A7C15ull + (h << 6) + (h >> 2);
    return static_cast<size_t>(h);
  }
};
uint64_t Bits(double value) {
  if (value == 0.0) value = 0.0;  // -0 and +0 weld
  uint64_t bits;
  std::memcpy(&bits, &value, sizeof bits);
  return bits;
}

std::string FormatDouble(double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.6f", value == 0.0 ? 0.0 : value);
  // "-0.000000" would make equal meshes differ in bytes.
  if (std::strcmp(buffer, "-0.000000") == 0) return "0.000000";
  return buffer;
}

std::string FormatObj(const TriangleMesh& mesh) {
  std::string out = "# cairn mesh: " + std::to_string(mesh.vertices.size()) + " vertices, " +
                    std::to_string(mesh.faces.size()) + " faces\n";
  out.reserve(mesh.vertices.size() * 36 + mesh.faces.size() * 20);
  for (const auto& v : mesh.vertices) {
    out +=
        "v " + FormatDouble(v.x()) + " " + FormatDouble(v.y()) + " " + FormatDouble(v.z()) + "\n";
  }
  for (const auto& f : mesh.faces) {
    out += "f " + std::to_string(f[0] + 1) + " " + std::to_string(f[1] + 1) + " " +
           std::to_string(f[2] + 1) + "\n";
  }
  return out;
}

std::string FormatPly(const TriangleMesh& mesh) {
  const bool colored = mesh.colors.size() == mesh.vertices.size() && !mesh.colors.empty();
  std::string out = "ply\nformat ascii 1.0\ncomment cairn mesh, metres\nelement vertex " +
                    std::to_string(mesh.vertices.size()) +
                    "\nproperty double x\nproperty double y\nproperty double z\n";
  if (colored) out += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  out += "element face " + std::to_string(mesh.faces.size()) +
         "\nproperty list uchar int vertex_indices\nend_header\n";
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    const auto& v = mesh.vertices[i];
    out += FormatDouble(v.x()) + " " + FormatDouble(v.y()) + " " + FormatDouble(v.z());
    if (colored) {
      for (int c = 0; c < 3; ++c) {
        const int byte =
            static_cast<int>(std::lround(std::clamp(mesh.colors[i][c], 0.0f, 1.0f) * 255.0f));
        out += " " + std::to_string(byte);
      }
    }
    out += "\n";
  }
  for (const auto& f : mesh.faces) {
    out += "3 " + std::to_string(f[0]) + " " + std::to_string(f[1]) + " " + std::to_string(f[2]) +
           "\n";
  }
  return out;
}

template <typename T>
void AppendLittleEndian(std::string& out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));  // x86-64 and aarch64 are little-endian
  out.append(bytes, sizeof(T));
}

std::string FormatStl(const TriangleMesh& mesh) {
  std::string out(80, '\0');
  const char header[] = "cairn mesh, metres";
  std::memcpy(out.data(), header, sizeof header - 1);
  AppendLittleEndian<uint32_t>(out, static_cast<uint32_t>(mesh.faces.size()));
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    const Eigen::Vector3d n = mesh.FaceNormal(static_cast<int>(f));
    for (int c = 0; c < 3; ++c) AppendLittleEndian<float>(out, static_cast<float>(n[c]));
    for (int k = 0; k < 3; ++k) {
      const auto& v = mesh.vertices[mesh.faces[f][k]];
      for (int c = 0; c < 3; ++c) AppendLittleEndian<float>(out, static_cast<float>(v[c]));
    }
    AppendLittleEndian<uint16_t>(out, 0);
  }
  return out;
}

std::string LowerExtension(const std::filesystem::path& file) {
  std::string ext = file.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

}  // namespace

double UnitScale(const std::string& unit) {
  if (unit == "mm") return 0.001;
  if (unit == "cm") return 0.01;
  if (unit == "m") return 1.0;
  throw InputError("unit '" + unit + "' is not one of mm, cm, m");
}

TriangleMesh ImportMesh(const std::filesystem::path& file, double unit_scale,
                        std::vector<std::string>* warnings) {
  MeshImportReport report;
  TriangleMesh mesh = ImportMeshWithReport(file, unit_scale, &report);
  if (warnings != nullptr) {
    warnings->insert(warnings->end(), report.warnings.begin(), report.warnings.end());
  }
  return mesh;
}

TriangleMesh ImportMeshWithReport(const std::filesystem::path& file, double unit_scale,
                                  MeshImportReport* report) {
  *report = MeshImportReport{};
  if (!(unit_scale > 0.0) || !std::isfinite(unit_scale)) {
    throw InputError(Name(file) + ": unit scale " + std::to_string(unit_scale) +
                     " is not positive");
  }
  std::error_code error;
  if (!std::filesystem::is_regular_file(file, error)) {
    throw InputError(Name(file) + ": no such file");
  }
  const std::string bytes = ReadFile(file);
  if (bytes.find_first_not_of(" \t\r\n") == std::string::npos) {
    throw InputError(Name(file) + ": empty file");
  }
  const std::string ext = LowerExtension(file);
  if (ext == ".ply")
    CheckPlyMeshBody(bytes, CheckPlyHeader(bytes, bytes.size(), Name(file)), Name(file));
  long obj_vertices = -1;
  if (ext == ".obj") {
    if (bytes.find('\0') != std::string::npos) {
      throw InputError(Name(file) + ": not a text OBJ file (binary data)");
    }
    CheckObjText(file, bytes);
    report->file_boundary_edges = ObjBoundaryEdges(bytes, &obj_vertices);
  }

  InstallAssimpLogger();
  std::vector<std::string> messages;
  t_assimp_messages = &messages;
  Assimp::Importer importer;
  // Keep assimp from building normals, UVs or materials Cairn never uses.
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE,
                              aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  // ValidateDataStructure runs first: assimp 5.2.4's importers pass face
  // indices through unchecked. Its Triangulate step is not used: on
  // malformed PLY files it read past the vertices, and failed an assert
  // that aborts the process (both found by fuzzing); polygons are split
  // below.
  const unsigned flags = aiProcess_ValidateDataStructure | aiProcess_SortByPType;
  // From the path, not from memory: the OBJ importer looks for its .mtl beside it.
  const aiScene* scene = importer.ReadFile(file.string(), flags);
  t_assimp_messages = nullptr;
  if (scene == nullptr) {
    std::string why = importer.GetErrorString();
    if (why.empty()) why = "not a mesh file assimp can read";
    // assimp drops point and line "meshes"; what is left is nothing.
    if (why == "No meshes remaining" || why.find("contains no faces") != std::string::npos) {
      throw InputError(Name(file) + ": no triangle faces");
    }
    // assimp's messages can span lines; the user gets one.
    std::replace(why.begin(), why.end(), '\n', ' ');
    throw InputError(Name(file) + ": cannot read mesh: " + why);
  }

  TriangleMesh mesh;
  std::unordered_map<PositionKey, int, PositionKeyHash> welded;
  bool any_color = false;
  std::vector<Eigen::Vector3d> color_sum;
  std::vector<int> color_count;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* part = scene->mMeshes[m];
    if ((part->mPrimitiveTypes & (aiPrimitiveType_TRIANGLE | aiPrimitiveType_POLYGON)) == 0) {
      continue;
    }
    const bool has_color = part->HasVertexColors(0);
    std::vector<int> remap(part->mNumVertices);
    for (unsigned i = 0; i < part->mNumVertices; ++i) {
      const aiVector3D& p = part->mVertices[i];
      const Eigen::Vector3d position(static_cast<double>(p.x) * unit_scale,
                                     static_cast<double>(p.y) * unit_scale,
                                     static_cast<double>(p.z) * unit_scale);
      if (!position.allFinite()) {
        throw InputError(Name(file) + ": non-finite vertex coordinate at vertex " +
                         std::to_string(i + 1));
      }
      const PositionKey key{Bits(position.x()), Bits(position.y()), Bits(position.z())};
      auto [it, inserted] = welded.emplace(key, static_cast<int>(mesh.vertices.size()));
      if (inserted) {
        mesh.vertices.push_back(position);
        color_sum.emplace_back(Eigen::Vector3d::Zero());
        color_count.push_back(0);
      }
      remap[i] = it->second;
      if (has_color) {
        const aiColor4D& c = part->mColors[0][i];
        color_sum[static_cast<size_t>(it->second)] += Eigen::Vector3d(c.r, c.g, c.b);
        ++color_count[static_cast<size_t>(it->second)];
        any_color = true;
      }
    }
    for (unsigned f = 0; f < part->mNumFaces; ++f) {
      const aiFace& face = part->mFaces[f];
      if (face.mNumIndices < 3) continue;  // a point or a line
      for (unsigned k = 0; k < face.mNumIndices; ++k) {
        if (face.mIndices[k] >= part->mNumVertices) {
          throw InputError(Name(file) + ": face " + std::to_string(f + 1) +
                           " indexes a missing vertex");
        }
      }
      // A polygon as a fan from its first corner: scans store triangles and
      // quads, which it splits exactly; a polygon it splits badly shows as
      // a defect that validation and repair deal with.
      for (unsigned k = 1; k + 1 < face.mNumIndices; ++k) {
        mesh.faces.push_back(Eigen::Vector3i(remap[face.mIndices[0]], remap[face.mIndices[k]],
                                             remap[face.mIndices[k + 1]]));
      }
    }
  }
  if (mesh.faces.empty()) throw InputError(Name(file) + ": no triangle faces");
  if (any_color) {
    mesh.colors.resize(mesh.vertices.size(), Eigen::Vector3f(0.5f, 0.5f, 0.5f));
    for (size_t i = 0; i < mesh.vertices.size(); ++i) {
      if (color_count[i] > 0) mesh.colors[i] = (color_sum[i] / color_count[i]).cast<float>();
    }
  }
  // Drop vertices no face uses (normals-only or point entries).
  {
    std::vector<int> used(mesh.vertices.size(), -1);
    TriangleMesh compact;
    for (auto& face : mesh.faces) {
      for (int k = 0; k < 3; ++k) {
        int& slot = used[static_cast<size_t>(face[k])];
        if (slot < 0) {
          slot = static_cast<int>(compact.vertices.size());
          compact.vertices.push_back(mesh.vertices[static_cast<size_t>(face[k])]);
          if (any_color) compact.colors.push_back(mesh.colors[static_cast<size_t>(face[k])]);
        }
        face[k] = slot;
      }
    }
    compact.faces = std::move(mesh.faces);
    mesh = std::move(compact);
  }

  if (obj_vertices > static_cast<long>(mesh.vertices.size())) {
    report->welded_vertices =
        static_cast<int>(obj_vertices - static_cast<long>(mesh.vertices.size()));
  }
  for (const auto& raw : messages) {
    const std::string warning = AssimpWarning(StripAssimpPrefix(raw));
    if (warning.empty()) continue;
    if (std::find(report->warnings.begin(), report->warnings.end(), warning) !=
        report->warnings.end())
      continue;
    report->warnings.push_back(warning);
  }
  return mesh;
}

std::string FormatMesh(const TriangleMesh& mesh, const std::string& extension) {
  std::string ext = extension;
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext == ".obj") return FormatObj(mesh);
  if (ext == ".ply") return FormatPly(mesh);
  if (ext == ".stl") return FormatStl(mesh);
  throw InputError("mesh format '" + extension + "' is not one of .obj, .ply, .stl");
}

void ExportMesh(const TriangleMesh& mesh, const std::filesystem::path& file) {
  const std::string ext = LowerExtension(file);
  if (ext != ".obj" && ext != ".ply" && ext != ".stl") {
    throw InputError(Name(file) + ": cannot export: extension '" + ext +
                     "' is not one of .obj, .ply, .stl");
  }
  std::error_code error;
  if (file.has_parent_path()) std::filesystem::create_directories(file.parent_path(), error);
  WriteFileAtomically(file, FormatMesh(mesh, ext));
}

}  // namespace cairn::geometry
