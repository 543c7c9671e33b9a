// Fuzz targets for the files Cairn reads: meshes (import and repair), the
// stone library's manifest, point clouds and RGB-D pairs, the plan,
// project and cell documents, and the execution journal. Each writes the
// input where the reader expects a file and reads it as the commands do.
#include <string>

#include "engine/core/error.h"
#include "engine/execution/journal.h"
#include "engine/perception/point_cloud.h"
#include "engine/perception/rgbd_io.h"
#include "engine/planning/plan.h"
#include "engine/project/project.h"
#include "engine/robot/cell.h"
#include "engine/stones/stone_library.h"
#include "tests/fuzz/fuzz_target.h"

namespace {

using namespace cairn;

// Import, validation, repair, mass properties and collision shape: what
// `cairn stones import` does with one file. Refusals are a stone's status,
// not an exception (stone_library.h).
void ImportMesh(const std::uint8_t* data, std::size_t size, const char* name) {
  stones::ImportOptions options;
  options.unit = "m";
  (void)stones::ImportStone(fuzz::ScratchFile(data, size, name), options);
}

// The input written as the file `name` and read by `read` (a path in, the
// document out); refusals are InputErrors, one line naming the input.
template <typename Read>
void ReadAsFile(const std::uint8_t* data, std::size_t size, const char* name, Read read) {
  const std::filesystem::path path = fuzz::ScratchFile(data, size, name);
  try {
    (void)read(path);
  } catch (const InputError&) {
    // Documented: one line naming the input.
  }
}

}  // namespace

CAIRN_FUZZ_TARGET(mesh_obj) {
  ImportMesh(data, size, "stone.obj");
}
CAIRN_FUZZ_TARGET(mesh_ply) {
  ImportMesh(data, size, "stone.ply");
}
CAIRN_FUZZ_TARGET(mesh_stl) {
  ImportMesh(data, size, "stone.stl");
}
CAIRN_FUZZ_TARGET(mesh_gltf) {
  ImportMesh(data, size, "stone.gltf");
}

// The manifest of a library folder holding one small valid mesh, so that
// the manifest's own fields are what varies.
CAIRN_FUZZ_TARGET(library_manifest) {
  static const std::string kTetrahedron =
      "v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
  const std::filesystem::path folder = fuzz::ScratchFolder("library");
  fuzz::ScratchFile(reinterpret_cast<const std::uint8_t*>(kTetrahedron.data()), kTetrahedron.size(),
                    "library/a.obj");
  ReadAsFile(data, size, "library/manifest.json",
             [&](const std::filesystem::path&) { return stones::StoneLibrary::Load(folder); });
}

CAIRN_FUZZ_TARGET(cloud_pcd) {
  ReadAsFile(data, size, "scene.pcd", perception::ReadPointCloud);
}
CAIRN_FUZZ_TARGET(cloud_ply) {
  ReadAsFile(data, size, "scene.ply", perception::ReadPointCloud);
}

CAIRN_FUZZ_TARGET(rgbd_intrinsics) {
  ReadAsFile(data, size, "intrinsics.json", perception::ReadDepthIntrinsics);
}
// A depth PNG read with a fixed, valid 64 × 48 camera.
CAIRN_FUZZ_TARGET(rgbd_depth_png) {
  perception::DepthIntrinsics intrinsics;
  intrinsics.camera.width = 64;
  intrinsics.camera.height = 48;
  intrinsics.camera.fx = intrinsics.camera.fy = 60.0;
  intrinsics.camera.cx = 32.0;
  intrinsics.camera.cy = 24.0;
  intrinsics.depth_scale = 1000.0;
  ReadAsFile(data, size, "depth.png", [&](const std::filesystem::path& path) {
    return perception::ReadDepthImage(path, intrinsics);
  });
}

CAIRN_FUZZ_TARGET(plan) {
  ReadAsFile(data, size, "tower.plan.json", planning::ReadPlan);
}
CAIRN_FUZZ_TARGET(project) {
  ReadAsFile(data, size, "design.cairn", project::ReadProject);
}
CAIRN_FUZZ_TARGET(cell) {
  ReadAsFile(data, size, "cell.json", robot::ReadCell);
}
CAIRN_FUZZ_TARGET(journal) {
  ReadAsFile(data, size, "execution.journal", execution::ReadJournal);
}
