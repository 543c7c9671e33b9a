#pragma once

// A scene of named parts written through assimp's exporters: one node per
// part, so that a designer can pick the stones of an exported stack apart in
// Blender or Rhino, and a browser can address each stone by name.

#include <Eigen/Geometry>
#include <filesystem>
#include <string>
#include <vector>

#include "engine/geometry/triangle_mesh.h"

namespace cairn::geometry {

/// One part of a scene: `mesh` in its own frame (metres), placed by `pose`.
struct ScenePart {
  std::string name;  ///< the node's (and the mesh's) name, e.g. the stone id
  const TriangleMesh* mesh = nullptr;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
};

/// The formats ExportScene writes, by extension, each one file:
/// - ".glb": binary glTF 2.0, one node per part with its pose as the node's
///   matrix. glTF is Y-up: the root node turns Cairn's Z-up world into it,
///   so the scene stands upright in any glTF viewer.
/// - ".gltf": the same as JSON, its buffer embedded as a data URI.
/// - ".obj": Wavefront OBJ without materials, one group (`g name`) per part,
///   vertices in Cairn's world frame (Z up, metres).
/// Vertex normals (area-weighted) and, when the mesh has them, vertex
/// colours are written too.
bool IsSceneFormat(const std::string& extension);

/// The bytes of the scene in `extension`'s format.
/// @throws InputError for another extension, for a part without a mesh or
///   with an empty one (naming the part), or when assimp's exporter fails.
std::string FormatScene(const std::vector<ScenePart>& parts, const std::string& extension);

/// Writes FormatScene's bytes to `file` (format by its extension),
/// atomically. @throws InputError as FormatScene, or naming the file when
/// it cannot be written.
void ExportScene(const std::vector<ScenePart>& parts, const std::filesystem::path& file);

}  // namespace cairn::geometry
