// ImportMesh / ExportMesh: formats, welding, units, and the exact one-line
// errors for files that are not usable meshes.
#include "engine/geometry/mesh_io.h"

#include <gtest/gtest.h>

#include "engine/core/error.h"
#include "engine/geometry/mesh_validation.h"
#include "tests/stones/test_support.h"

namespace cairn::geometry {
namespace {

using stones::testing::ReadText;
using stones::testing::TempDir;
using stones::testing::WriteText;

// The message of the InputError that importing `file` throws, or "" if none.
std::string ImportError(const std::filesystem::path& file) {
  try {
    ImportMesh(file, 0.01);
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

const char kTetrahedronObj[] =
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";

TEST(StoneMeshIo, ReadsObjWeldsAndScalesToMetres) {
  TempDir dir("io");
  // A cube written the way scanners write seams: every face has its own
  // copies of its corners, so nothing is shared until welded.
  std::string text;
  const TriangleMesh box = MakeBox({2, 4, 6});
  for (const auto& f : box.faces) {
    for (int k = 0; k < 3; ++k) {
      const auto& v = box.vertices[f[k]];
      text += "v " + std::to_string(v.x()) + " " + std::to_string(v.y()) + " " +
              std::to_string(v.z()) + "\n";
    }
  }
  for (int f = 0; f < 12; ++f) {
    text += "f " + std::to_string(3 * f + 1) + " " + std::to_string(3 * f + 2) + " " +
            std::to_string(3 * f + 3) + "\n";
  }
  WriteText(dir / "box.obj", text);
  const TriangleMesh mesh = ImportMesh(dir / "box.obj", 0.01);
  EXPECT_EQ(mesh.vertices.size(), 8u);
  EXPECT_EQ(mesh.faces.size(), 12u);
  EXPECT_TRUE(ValidateMesh(mesh).IsValidSolid());
  EXPECT_NEAR(mesh.SignedVolume(), 48e-6, 1e-15);  // 2 x 4 x 6 cm
  EXPECT_NEAR(mesh.Bounds().sizes().z(), 0.06, 1e-12);

  MeshImportReport report;
  ImportMeshWithReport(dir / "box.obj", 0.01, &report);
  EXPECT_EQ(report.file_boundary_edges, 36);  // open in its own indexing
  EXPECT_EQ(report.welded_vertices, 28);
}

TEST(StoneMeshIo, ExportsAndReimportsEveryFormat) {
  TempDir dir("formats");
  const TriangleMesh ellipsoid = MakeEllipsoid({0.05, 0.04, 0.03}, 8, 12);
  for (const std::string ext : {".obj", ".ply", ".stl"}) {
    const auto file = dir / ("e" + ext);
    ExportMesh(ellipsoid, file);
    const TriangleMesh back = ImportMesh(file, 1.0);
    EXPECT_EQ(back.faces.size(), ellipsoid.faces.size()) << ext;
    EXPECT_EQ(back.vertices.size(), ellipsoid.vertices.size()) << ext;
    EXPECT_NEAR(back.SignedVolume(), ellipsoid.SignedVolume(), 1e-9) << ext;
    EXPECT_TRUE(ValidateMesh(back).IsValidSolid()) << ext;
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "e.obj.tmp0"));
  // Same mesh, same bytes; no "-0.000000" that would make equal meshes differ.
  TriangleMesh signed_zero = MakeBox({1, 1, 1});
  signed_zero.vertices[0].x() = -1e-9;
  const std::string obj = FormatMesh(signed_zero, ".obj");
  EXPECT_EQ(obj, FormatMesh(signed_zero, ".obj"));
  EXPECT_EQ(obj.find("-0.000000"), std::string::npos);
  EXPECT_NE(obj.find("v 0.000000 -0.500000 -0.500000"), std::string::npos);
}

TEST(StoneMeshIo, RefusesUnsupportedExportExtension) {
  TempDir dir("ext");
  try {
    ExportMesh(MakeBox({1, 1, 1}), dir / "box.fbx");
    FAIL() << "no error";
  } catch (const InputError& error) {
    EXPECT_EQ(std::string(error.what()),
              (dir / "box.fbx").string() +
                  ": cannot export: extension '.fbx' is not one of .obj, .ply, .stl");
  }
}

TEST(StoneMeshIo, BadFilesGiveOneLineErrorsNamingTheFile) {
  TempDir dir("bad");
  const auto name = [&](const char* file) { return (dir / file).string(); };
  WriteText(dir / "empty.obj", "");
  EXPECT_EQ(ImportError(dir / "empty.obj"), name("empty.obj") + ": empty file");

  std::string garbage(4096, '\0');
  std::mt19937_64 random(7);
  for (auto& c : garbage) c = static_cast<char>(random() & 0xff);
  garbage[100] = '\0';
  WriteText(dir / "garbage.obj", garbage);
  EXPECT_EQ(ImportError(dir / "garbage.obj"),
            name("garbage.obj") + ": not a text OBJ file (binary data)");
  WriteText(dir / "garbage.ply", garbage);
  EXPECT_EQ(ImportError(dir / "garbage.ply"),
            name("garbage.ply") + ": not a readable PLY file (no end_header in its first 64 KiB)");
  // A header assimp's PLY reader looped on for as long as the fuzzer let it.
  WriteText(dir / "no_type.ply",
            "ply\nformat binary_little_endian 1.0\nelement vertex 8\nproperty float x\n"
            "property floaply\nend_header\n");
  EXPECT_EQ(ImportError(dir / "no_type.ply"),
            name("no_type.ply") +
                ": not a readable PLY file (line 5: 'property floaply': a property is 'property "
                "TYPE NAME' or 'property list COUNT_TYPE ITEM_TYPE NAME')");

  WriteText(dir / "truncated.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2");
  EXPECT_EQ(ImportError(dir / "truncated.obj"),
            name("truncated.obj") + ": truncated (the last line 'f 1 2' is incomplete)");
  WriteText(dir / "cut_number.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0.");
  EXPECT_EQ(ImportError(dir / "cut_number.obj"),
            name("cut_number.obj") + ": truncated (the last line 'v 0 0.' is incomplete)");

  WriteText(dir / "nan.obj",
            "v 0 0 0\nv 1 nan 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n");
  EXPECT_EQ(ImportError(dir / "nan.obj"),
            name("nan.obj") + ": line 2: non-finite vertex coordinate 'nan'");
  WriteText(dir / "inf.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 -inf\nf 1 3 2\n");
  EXPECT_EQ(ImportError(dir / "inf.obj"),
            name("inf.obj") + ": line 4: non-finite vertex coordinate '-inf'");
  WriteText(dir / "word.obj", "v 0 0 zero\nf 1 1 1\n");
  EXPECT_EQ(ImportError(dir / "word.obj"),
            name("word.obj") + ": line 1: vertex coordinate 'zero' is not a number");

  WriteText(dir / "nofaces.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n");
  EXPECT_EQ(ImportError(dir / "nofaces.obj"), name("nofaces.obj") + ": no triangle faces");
  WriteText(dir / "badindex.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
  EXPECT_EQ(ImportError(dir / "badindex.obj"),
            name("badindex.obj") + ": cannot read mesh: OBJ: vertex index out of range");
  EXPECT_EQ(ImportError(dir / "missing.obj"), name("missing.obj") + ": no such file");
  // assimp's PLY importer passes such an index on unchecked, and its own
  // triangulation then read past the vertices (a crash found by fuzzing).
  const std::string ply_head =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n";
  WriteText(dir / "badindex.ply", ply_head + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n4 0 1 2 900000\n");
  EXPECT_EQ(ImportError(dir / "badindex.ply"),
            name("badindex.ply") + ": not a readable PLY mesh (face 2: vertex 900000 of 3)");
  // A face of no corners, and a vertex line one number short: assimp's
  // post-processing crashed on both (fuzzing).
  std::string binary =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\n"
      "property list uchar int vertex_indices\nend_header\n";
  binary += std::string(36, '\0') + std::string(1, '\0');  // 3 vertices, a face of 0
  WriteText(dir / "zero.ply", binary);
  EXPECT_EQ(
      ImportError(dir / "zero.ply"),
      name("zero.ply") + ": not a readable PLY mesh (face 1: 0 corners; a face has 3 to 1024)");
  WriteText(dir / "short.ply", ply_head + "0 0 0\n1 0\n0 1 0\n3 0 1 2\n3 0 2 1\n");
  EXPECT_EQ(ImportError(dir / "short.ply"),
            name("short.ply") +
                ": not a readable PLY mesh (vertex 2: 2 numbers on its line, fewer than its "
                "properties need)");
  WriteText(dir / "cut.ply", ply_head + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  EXPECT_EQ(ImportError(dir / "cut.ply"),
            name("cut.ply") + ": truncated (the data ends in face 2 of 2)");

  // A face list under another name: assimp took it as the corners unchecked
  // and read out of bounds (fuzzing); a face element without corners.
  std::string misnamed = ply_head;
  misnamed.replace(misnamed.find("vertex_indices"), 14, "vertez_indices");
  WriteText(dir / "misnamed.ply", misnamed + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 2 1\n");
  EXPECT_EQ(ImportError(dir / "misnamed.ply"),
            name("misnamed.ply") +
                ": not a readable PLY mesh (the face element's list 'vertez_indices' is not "
                "vertex_indices or texcoord)");
  // Bytes after end_header on its line: assimp's reader never found the
  // end of the header and read on (a hang found by fuzzing).
  std::string junk = ply_head;
  junk.insert(junk.find("end_header") + 10, "\x98\x98");
  WriteText(dir / "junk.ply", junk + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 2 1\n");
  EXPECT_EQ(ImportError(dir / "junk.ply"),
            name("junk.ply") +
                ": not a readable PLY file (line 9: 'end_header' must be alone on its line)");
  // Carriage returns inside the header: assimp read its body from the wrong
  // place (a crash found by fuzzing).
  std::string returns = ply_head;
  returns.insert(returns.find("end_header"), "\r\r");
  WriteText(dir / "returns.ply", returns + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 2 1\n");
  EXPECT_EQ(ImportError(dir / "returns.ply"),
            name("returns.ply") +
                ": not a readable PLY file (line 9: a control character in a header line)");
  std::string cornerless = ply_head;
  cornerless.replace(cornerless.find("property list uchar int vertex_indices\n"), 39,
                     "property float area\n");
  WriteText(dir / "cornerless.ply", cornerless + "0 0 0\n1 0 0\n0 1 0\n1\n2\n");
  EXPECT_EQ(ImportError(dir / "cornerless.ply"),
            name("cornerless.ply") +
                ": not a readable PLY mesh (the face element has no vertex_indices list)");

  for (const char* file : {"empty.obj", "garbage.obj", "garbage.ply", "truncated.obj", "nan.obj",
                           "nofaces.obj", "badindex.obj", "missing.obj", "badindex.ply", "zero.ply",
                           "short.ply", "cut.ply", "misnamed.ply", "cornerless.ply"}) {
    EXPECT_EQ(ImportError(dir / file).find('\n'), std::string::npos) << file;
  }
}

TEST(StoneMeshIo, MissingMaterialIsAWarningAndNothingIsPrinted) {
  TempDir dir("mtl");
  WriteText(dir / "t.obj", std::string("mtllib t.mtl\nusemtl stone\n") + kTetrahedronObj);
  std::vector<std::string> warnings;
  ::testing::internal::CaptureStderr();
  ::testing::internal::CaptureStdout();
  const TriangleMesh mesh = ImportMesh(dir / "t.obj", 1.0, &warnings);
  const std::string err = ::testing::internal::GetCapturedStderr();
  const std::string out = ::testing::internal::GetCapturedStdout();
  EXPECT_EQ(err, "");
  EXPECT_EQ(out, "");
  EXPECT_EQ(mesh.faces.size(), 4u);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_EQ(warnings[0], "material library 't.mtl' is missing (materials are not used)");
}

TEST(StoneMeshIo, KeepsVertexColours) {
  TempDir dir("colour");
  WriteText(dir / "c.obj",
            "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nv 0 0 1 1 1 1\nf 1 3 2\nf 1 2 4\nf 1 4 "
            "3\nf 2 3 4\n");
  const TriangleMesh mesh = ImportMesh(dir / "c.obj", 1.0);
  ASSERT_EQ(mesh.colors.size(), mesh.vertices.size());
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    if (mesh.vertices[i].isApprox(Eigen::Vector3d(1, 0, 0))) {
      EXPECT_TRUE(mesh.colors[i].isApprox(Eigen::Vector3f(0, 1, 0)));
    }
  }
}

std::string Base64(const std::string& bytes) {
  static const char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (size_t i = 0; i < bytes.size(); i += 3) {
    uint32_t chunk = static_cast<uint8_t>(bytes[i]) << 16;
    if (i + 1 < bytes.size()) chunk |= static_cast<uint8_t>(bytes[i + 1]) << 8;
    if (i + 2 < bytes.size()) chunk |= static_cast<uint8_t>(bytes[i + 2]);
    const size_t n = std::min<size_t>(3, bytes.size() - i);
    out += kAlphabet[(chunk >> 18) & 63];
    out += kAlphabet[(chunk >> 12) & 63];
    out += n > 1 ? kAlphabet[(chunk >> 6) & 63] : '=';
    out += n > 2 ? kAlphabet[chunk & 63] : '=';
  }
  return out;
}

TEST(StoneMeshIo, ReadsGltf) {
  // A tetrahedron in glTF 2.0 with its buffer embedded as a data URI.
  const float positions[12] = {0, 0, 0, 0.1f, 0, 0, 0, 0.1f, 0, 0, 0, 0.1f};
  const uint16_t indices[12] = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
  std::string buffer(reinterpret_cast<const char*>(positions), sizeof positions);
  buffer.append(reinterpret_cast<const char*>(indices), sizeof indices);
  const std::string gltf = R"({"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
    "nodes": [{"mesh": 0}],
    "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
    "buffers": [{"byteLength": 72, "uri": "data:application/octet-stream;base64,)" +
                           Base64(buffer) + R"("}],
    "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 48},
                    {"buffer": 0, "byteOffset": 48, "byteLength": 24}],
    "accessors": [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
                   "min": [0, 0, 0], "max": [0.1, 0.1, 0.1]},
                  {"bufferView": 1, "componentType": 5123, "count": 12, "type": "SCALAR"}]})";
  TempDir dir("gltf");
  WriteText(dir / "t.gltf", gltf);
  const TriangleMesh mesh = ImportMesh(dir / "t.gltf", 1.0);
  EXPECT_EQ(mesh.vertices.size(), 4u);
  EXPECT_EQ(mesh.faces.size(), 4u);
  EXPECT_TRUE(ValidateMesh(mesh).IsClosedManifold());
  EXPECT_NEAR(std::abs(mesh.SignedVolume()), 0.001 / 6.0, 1e-9);
}

TEST(StoneMeshIo, UnitScales) {
  EXPECT_EQ(UnitScale("mm"), 0.001);
  EXPECT_EQ(UnitScale("cm"), 0.01);
  EXPECT_EQ(UnitScale("m"), 1.0);
  try {
    UnitScale("in");
    FAIL();
  } catch (const InputError& error) {
    EXPECT_STREQ(error.what(), "unit 'in' is not one of mm, cm, m");
  }
}

}  // namespace
}  // namespace cairn::geometry
