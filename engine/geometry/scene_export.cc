#include "engine/geometry/scene_export.h"

#include <assimp/scene.h>

#include <algorithm>
#include <assimp/Exporter.hpp>
#include <cctype>
#include <memory>
#include <nlohmann/json.hpp>

#include "engine/core/atomic_file.h"
#include "engine/core/error.h"

namespace cairn::geometry {

namespace {

std::string Lower(std::string text) {
  std::transform(text.begin(), text.end(), text.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return text;
}

// Area-weighted vertex normals (the sum of each face's unnormalised normal),
// so that viewers shade the scanned surface smoothly.
std::vector<Eigen::Vector3d> VertexNormals(const TriangleMesh& mesh) {
  std::vector<Eigen::Vector3d> normals(mesh.vertices.size(), Eigen::Vector3d::Zero());
  for (const Eigen::Vector3i& f : mesh.faces) {
    const Eigen::Vector3d n =
        (mesh.vertices[static_cast<size_t>(f[1])] - mesh.vertices[static_cast<size_t>(f[0])])
            .cross(mesh.vertices[static_cast<size_t>(f[2])] -
                   mesh.vertices[static_cast<size_t>(f[0])]);
    for (int k = 0; k < 3; ++k) normals[static_cast<size_t>(f[k])] += n;
  }
  for (Eigen::Vector3d& n : normals) {
    const double length = n.norm();
    n = length > 0.0 ? Eigen::Vector3d(n / length) : Eigen::Vector3d::UnitZ();
  }
  return normals;
}

aiMesh* ToAssimpMesh(const ScenePart& part) {
  const TriangleMesh& mesh = *part.mesh;
  auto out = std::make_unique<aiMesh>();
  out->mName = aiString(part.name);
  out->mPrimitiveTypes = aiPrimitiveType_TRIANGLE;
  out->mMaterialIndex = 0;
  out->mNumVertices = static_cast<unsigned>(mesh.vertices.size());
  out->mVertices = new aiVector3D[mesh.vertices.size()];
  out->mNormals = new aiVector3D[mesh.vertices.size()];
  const std::vector<Eigen::Vector3d> normals = VertexNormals(mesh);
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Eigen::Vector3d& v = mesh.vertices[i];
    out->mVertices[i] = aiVector3D(static_cast<ai_real>(v.x()), static_cast<ai_real>(v.y()),
                                   static_cast<ai_real>(v.z()));
    out->mNormals[i] =
        aiVector3D(static_cast<ai_real>(normals[i].x()), static_cast<ai_real>(normals[i].y()),
                   static_cast<ai_real>(normals[i].z()));
  }
  if (mesh.colors.size() == mesh.vertices.size()) {
    out->mColors[0] = new aiColor4D[mesh.vertices.size()];
    for (size_t i = 0; i < mesh.colors.size(); ++i) {
      out->mColors[0][i] = aiColor4D(mesh.colors[i].x(), mesh.colors[i].y(), mesh.colors[i].z(), 1);
    }
  }
  out->mNumFaces = static_cast<unsigned>(mesh.faces.size());
  out->mFaces = new aiFace[mesh.faces.size()];
  for (size_t i = 0; i < mesh.faces.size(); ++i) {
    aiFace& face = out->mFaces[i];
    face.mNumIndices = 3;
    face.mIndices = new unsigned[3];
    for (int k = 0; k < 3; ++k) face.mIndices[k] = static_cast<unsigned>(mesh.faces[i][k]);
  }
  return out.release();
}

aiMatrix4x4 ToAssimpMatrix(const Eigen::Matrix4d& m) {
  return aiMatrix4x4(
      static_cast<ai_real>(m(0, 0)), static_cast<ai_real>(m(0, 1)), static_cast<ai_real>(m(0, 2)),
      static_cast<ai_real>(m(0, 3)), static_cast<ai_real>(m(1, 0)), static_cast<ai_real>(m(1, 1)),
      static_cast<ai_real>(m(1, 2)), static_cast<ai_real>(m(1, 3)), static_cast<ai_real>(m(2, 0)),
      static_cast<ai_real>(m(2, 1)), static_cast<ai_real>(m(2, 2)), static_cast<ai_real>(m(2, 3)),
      static_cast<ai_real>(m(3, 0)), static_cast<ai_real>(m(3, 1)), static_cast<ai_real>(m(3, 2)),
      static_cast<ai_real>(m(3, 3)));
}

// The scene as assimp holds it: a root node (turned Z-up → Y-up for glTF),
// one child node per part carrying its pose, one mesh per part, one plain
// stone-grey material (glTF's exporter needs one).
std::unique_ptr<aiScene> ToAssimpScene(const std::vector<ScenePart>& parts, bool y_up) {
  for (const ScenePart& part : parts) {
    if (part.mesh == nullptr || part.mesh->empty()) {
      throw InputError("scene export: part '" + part.name + "' has no mesh");
    }
  }
  auto scene = std::make_unique<aiScene>();
  scene->mRootNode = new aiNode("cairn");
  if (y_up) {
    Eigen::Matrix4d z_up_to_y_up = Eigen::Matrix4d::Identity();
    z_up_to_y_up.block<3, 3>(0, 0) =
        Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
    scene->mRootNode->mTransformation = ToAssimpMatrix(z_up_to_y_up);
  }
  scene->mNumMaterials = 1;
  scene->mMaterials = new aiMaterial*[1];
  scene->mMaterials[0] = new aiMaterial();
  const aiString material_name("stone");
  scene->mMaterials[0]->AddProperty(&material_name, AI_MATKEY_NAME);
  const aiColor4D grey(0.62f, 0.6f, 0.56f, 1.0f);
  scene->mMaterials[0]->AddProperty(&grey, 1, AI_MATKEY_BASE_COLOR);
  scene->mMaterials[0]->AddProperty(&grey, 1, AI_MATKEY_COLOR_DIFFUSE);
  const unsigned count = static_cast<unsigned>(parts.size());
  scene->mNumMeshes = count;
  scene->mMeshes = new aiMesh*[count];
  scene->mRootNode->mNumChildren = count;
  scene->mRootNode->mChildren = new aiNode*[count];
  for (unsigned i = 0; i < count; ++i) {
    scene->mMeshes[i] = ToAssimpMesh(parts[i]);
    aiNode* node = new aiNode(parts[i].name);
    node->mParent = scene->mRootNode;
    node->mTransformation = ToAssimpMatrix(parts[i].pose.matrix());
    node->mNumMeshes = 1;
    node->mMeshes = new unsigned[1]{i};
    scene->mRootNode->mChildren[i] = node;
  }
  return scene;
}

// Assimp's blobs for `format_id`: the main file first, then its side files.
std::vector<std::pair<std::string, std::string>> ExportBlobs(const std::vector<ScenePart>& parts,
                                                             const char* format_id, bool y_up) {
  const std::unique_ptr<aiScene> scene = ToAssimpScene(parts, y_up);
  Assimp::Exporter exporter;
  const aiExportDataBlob* blob = exporter.ExportToBlob(scene.get(), format_id);
  if (blob == nullptr) {
    throw InputError(std::string("scene export: assimp's ") + format_id +
                     " exporter failed: " + exporter.GetErrorString());
  }
  std::vector<std::pair<std::string, std::string>> blobs;
  for (; blob != nullptr; blob = blob->next) {
    blobs.emplace_back(blob->name.C_Str(),
                       std::string(static_cast<const char*>(blob->data), blob->size));
  }
  return blobs;
}

// A buffer embedded in a .gltf as a data URI (glTF 2.0 §3.6.1.1), so that
// the .gltf is one self-contained file. Assimp's own Base64 is not exported
// from Debian's libassimp.
std::string Base64(const std::string& bytes) {
  static const char* table = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const unsigned n = (static_cast<unsigned char>(bytes[i]) << 16) |
                       (static_cast<unsigned char>(bytes[i + 1]) << 8) |
                       static_cast<unsigned char>(bytes[i + 2]);
    out += table[(n >> 18) & 63];
    out += table[(n >> 12) & 63];
    out += table[(n >> 6) & 63];
    out += table[n & 63];
  }
  if (i < bytes.size()) {
    unsigned n = static_cast<unsigned char>(bytes[i]) << 16;
    if (i + 1 < bytes.size()) n |= static_cast<unsigned char>(bytes[i + 1]) << 8;
    out += table[(n >> 18) & 63];
    out += table[(n >> 12) & 63];
    out += i + 1 < bytes.size() ? table[(n >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

}  // namespace

bool IsSceneFormat(const std::string& extension) {
  const std::string ext = Lower(extension);
  return ext == ".glb" || ext == ".gltf" || ext == ".obj";
}

std::string FormatScene(const std::vector<ScenePart>& parts, const std::string& extension) {
  const std::string ext = Lower(extension);
  if (ext == ".glb") return ExportBlobs(parts, "glb2", true).front().second;
  if (ext == ".obj") return ExportBlobs(parts, "objnomtl", false).front().second;
  if (ext == ".gltf") {
    // Assimp names the buffer after its second blob; embed that blob instead.
    const auto blobs = ExportBlobs(parts, "gltf2", true);
    if (blobs.size() != 2) {
      throw InputError("scene export: assimp's glTF exporter gave " + std::to_string(blobs.size()) +
                       " files, expected the .gltf and its buffer");
    }
    nlohmann::json gltf = nlohmann::json::parse(blobs[0].second);
    gltf["buffers"][0]["uri"] = "data:application/octet-stream;base64," + Base64(blobs[1].second);
    return gltf.dump(1) + "\n";
  }
  throw InputError("scene format '" + extension + "' is not one of .glb, .gltf, .obj");
}

void ExportScene(const std::vector<ScenePart>& parts, const std::filesystem::path& file) {
  const std::string ext = Lower(file.extension().string());
  if (!IsSceneFormat(ext)) {
    throw InputError(file.string() + ": cannot export a scene: extension '" + ext +
                     "' is not one of .glb, .gltf, .obj");
  }
  std::error_code error;
  if (file.has_parent_path()) std::filesystem::create_directories(file.parent_path(), error);
  WriteFileAtomically(file, FormatScene(parts, ext));
}

}  // namespace cairn::geometry
