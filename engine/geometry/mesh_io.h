#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "engine/geometry/triangle_mesh.h"

namespace cairn::geometry {

/// Metres per unit for a declared length unit: "mm" 0.001, "cm" 0.01, "m" 1.
/// @throws cairn::InputError for any other name ("unit 'in' is not one of mm, cm, m").
double UnitScale(const std::string& unit);

/// Reads a triangle mesh (OBJ, PLY, STL, glTF/GLB, or any other format assimp
/// reads) and scales its coordinates by `unit_scale` (file units to metres).
/// Polygons are triangulated, points and lines dropped, and vertices at the
/// same position welded into one (so normals or UV seams do not split the
/// surface). Per-vertex colours are kept when the file has them. The mesh is
/// not validated beyond what is needed to read it (see ValidateMesh).
///
/// Messages that are not errors (a missing material library, …) are appended
/// to `warnings` when given, one line each, and never printed.
/// @throws cairn::InputError when the file is missing, empty, unreadable,
///   truncated, not a mesh, has no triangle faces, indexes a missing vertex, or
///   has a non-finite coordinate; the one-line message starts with the file
///   name ("stone.obj: no triangle faces").
/// @throws cairn::InputError when `unit_scale` is not positive and finite.
TriangleMesh ImportMesh(const std::filesystem::path& file, double unit_scale,
                        std::vector<std::string>* warnings = nullptr);

/// What ImportMeshWithReport saw beyond the mesh itself.
struct MeshImportReport {
  std::vector<std::string> warnings;  ///< as ImportMesh's `warnings`
  /// Edges used by one face in the file's own vertex indexing (OBJ only; -1
  /// when the format has no shared indexing). A scan can look open in its
  /// indices and still be closed once coincident vertices are welded.
  int file_boundary_edges = -1;
  int welded_vertices = 0;  ///< file vertices merged into another at the same position
};

/// ImportMesh, also reporting what welding changed. Same throws as ImportMesh.
TriangleMesh ImportMeshWithReport(const std::filesystem::path& file, double unit_scale,
                                  MeshImportReport* report);

/// Writes `mesh` as it is (no unit conversion) to `file`, in the format its
/// extension names: .obj (text), .ply (ASCII, with vertex colours when the
/// mesh has them) or .stl (binary). Coordinates are written with fixed
/// formatting so that the same mesh always gives the same bytes. The file is
/// replaced atomically: a reader sees the old file or the new one, never half.
/// @throws cairn::InputError for an unsupported extension or when the file
///   cannot be written (message names the file).
void ExportMesh(const TriangleMesh& mesh, const std::filesystem::path& file);

/// The bytes ExportMesh would write for the format named by `extension`
/// (".obj", ".ply", ".stl"). @throws cairn::InputError for other extensions.
std::string FormatMesh(const TriangleMesh& mesh, const std::string& extension);

}  // namespace cairn::geometry
