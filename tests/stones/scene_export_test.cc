// ExportScene / FormatScene: one named node per part through assimp, read
// back by the glTF JSON itself, by the GLB container and by ImportMesh.
#include "engine/geometry/scene_export.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <nlohmann/json.hpp>

#include "engine/core/atomic_file.h"
#include "engine/core/error.h"
#include "engine/geometry/mesh_io.h"
#include "tests/stones/test_support.h"

namespace cairn::geometry {
namespace {

using stones::testing::TempDir;

struct TwoBoxes {
  TriangleMesh slab = MakeBox({0.2, 0.1, 0.05});
  TriangleMesh block = MakeBox({0.08, 0.08, 0.08});
  std::vector<ScenePart> parts() const {
    Eigen::Isometry3d up = Eigen::Isometry3d::Identity();
    up.translate(Eigen::Vector3d(0.01, -0.02, 0.09));
    up.rotate(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()));
    Eigen::Isometry3d ground = Eigen::Isometry3d::Identity();
    ground.translation().z() = 0.025;
    return {{"slab_a", &slab, ground}, {"block_b", &block, up}};
  }
};

// The JSON chunk of a GLB file (glTF 2.0 §4.4: 12-byte header, then chunks).
nlohmann::json GlbJson(const std::string& bytes) {
  EXPECT_GE(bytes.size(), 20u);
  EXPECT_EQ(bytes.substr(0, 4), "glTF");
  std::uint32_t length = 0;
  std::memcpy(&length, bytes.data() + 12, 4);
  EXPECT_EQ(bytes.substr(16, 4), "JSON");
  return nlohmann::json::parse(bytes.substr(20, length));
}

void ExpectNamedNodes(const nlohmann::json& gltf, const std::vector<ScenePart>& parts) {
  // The root turns Z-up into glTF's Y-up; its children are the parts, by name,
  // each with its pose as a column-major matrix.
  const nlohmann::json& nodes = gltf.at("nodes");
  int root = -1;
  for (size_t i = 0; i < nodes.size(); ++i) {
    if (nodes[i].value("name", "") == "cairn") root = static_cast<int>(i);
  }
  ASSERT_GE(root, 0) << gltf.dump();
  const nlohmann::json& children = nodes[static_cast<size_t>(root)].at("children");
  ASSERT_EQ(children.size(), parts.size());
  for (size_t k = 0; k < parts.size(); ++k) {
    const nlohmann::json& node = nodes[children[k].get<size_t>()];
    EXPECT_EQ(node.at("name"), parts[k].name);
    EXPECT_TRUE(node.contains("mesh"));
    const nlohmann::json& m = node.at("matrix");
    ASSERT_EQ(m.size(), 16u);
    const Eigen::Matrix4d pose = parts[k].pose.matrix();
    for (int column = 0; column < 4; ++column) {
      for (int row = 0; row < 4; ++row) {
        EXPECT_NEAR(m[static_cast<size_t>(column * 4 + row)].get<double>(), pose(row, column),
                    1e-6);
      }
    }
  }
  const nlohmann::json& r = nodes[static_cast<size_t>(root)].at("matrix");
  EXPECT_NEAR(r[6].get<double>(), -1.0, 1e-6) << "world z becomes glTF -(-y): z up → y up";
}

TEST(SceneExport, GltfHasOneNamedNodePerPartAndEmbedsItsBuffer) {
  TwoBoxes boxes;
  TempDir dir("scene");
  ExportScene(boxes.parts(), dir.path() / "stack.gltf");
  const nlohmann::json gltf = nlohmann::json::parse(ReadFile(dir.path() / "stack.gltf"));
  EXPECT_EQ(gltf["asset"]["version"], "2.0");
  ExpectNamedNodes(gltf, boxes.parts());
  ASSERT_EQ(gltf["buffers"].size(), 1u);
  EXPECT_EQ(gltf["buffers"][0]["uri"].get<std::string>().rfind(
                "data:application/octet-stream;base64,", 0),
            0u);
}

TEST(SceneExport, GlbHoldsTheSameNodesAndImportsBackWithTheSameVolume) {
  TwoBoxes boxes;
  TempDir dir("scene");
  ExportScene(boxes.parts(), dir.path() / "stack.glb");
  const std::string bytes = ReadFile(dir.path() / "stack.glb");
  EXPECT_EQ(bytes, FormatScene(boxes.parts(), ".glb")) << "the same scene gives the same bytes";
  ExpectNamedNodes(GlbJson(bytes), boxes.parts());
  // Read back through assimp's importer: both stones, whatever the frame.
  const TriangleMesh back = ImportMesh(dir.path() / "stack.glb", 1.0);
  EXPECT_EQ(back.faces.size(), boxes.slab.faces.size() + boxes.block.faces.size());
  EXPECT_NEAR(back.SignedVolume(), boxes.slab.SignedVolume() + boxes.block.SignedVolume(), 1e-6);
}

TEST(SceneExport, ObjHasOneGroupPerPartInTheWorldFrame) {
  TwoBoxes boxes;
  TempDir dir("scene");
  ExportScene(boxes.parts(), dir.path() / "stack.obj");
  const std::string obj = ReadFile(dir.path() / "stack.obj");
  EXPECT_NE(obj.find("\ng slab_a\n"), std::string::npos) << obj;
  EXPECT_NE(obj.find("\ng block_b\n"), std::string::npos) << obj;
  EXPECT_EQ(obj.find("mtllib"), std::string::npos) << "no material file to lose";
  const TriangleMesh back = ImportMesh(dir.path() / "stack.obj", 1.0);
  Eigen::AlignedBox3d expected;
  for (const ScenePart& part : boxes.parts()) {
    for (const Eigen::Vector3d& v : part.mesh->vertices) expected.extend(part.pose * v);
  }
  EXPECT_LT((back.Bounds().min() - expected.min()).norm(), 1e-5);
  EXPECT_LT((back.Bounds().max() - expected.max()).norm(), 1e-5);
}

TEST(SceneExport, RefusesOtherFormatsAndPartsWithoutAMeshByName) {
  TwoBoxes boxes;
  TempDir dir("scene");
  try {
    ExportScene(boxes.parts(), dir.path() / "stack.fbx");
    FAIL() << "an .fbx export was accepted";
  } catch (const InputError& error) {
    EXPECT_EQ(std::string(error.what()),
              (dir.path() / "stack.fbx").string() +
                  ": cannot export a scene: extension '.fbx' is not one of .glb, .gltf, .obj");
  }
  std::vector<ScenePart> parts = boxes.parts();
  parts[1].mesh = nullptr;
  try {
    FormatScene(parts, ".glb");
    FAIL() << "a part without a mesh was accepted";
  } catch (const InputError& error) {
    EXPECT_STREQ(error.what(), "scene export: part 'block_b' has no mesh");
  }
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "stack.fbx"));
}

}  // namespace
}  // namespace cairn::geometry
