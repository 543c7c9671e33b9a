#include "tests/render/render_test_support.h"

#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "ui/render/demo_scene.h"

namespace cairn::render::testing {

namespace {

/// Puts `mesh` with yaw `yaw` so that its lowest point is at height `base`
/// over (x, y); returns the pose and, through `top`, the height of its highest point.
Eigen::Isometry3d Rest(const geometry::TriangleMesh& mesh, double x, double y, double base,
                       double yaw, double* top) {
  const Eigen::Isometry3d rotation(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()));
  Eigen::AlignedBox3d box;
  for (const Eigen::Vector3d& v : mesh.vertices) box.extend(rotation * v);
  Eigen::Isometry3d pose = Eigen::Translation3d(x, y, base - box.min().z()) * rotation;
  *top = base + box.sizes().z();
  return pose;
}

void AddSupport(Scene* scene, const Eigen::Vector3d& center, double radius, double z,
                const Eigen::Vector3d& com) {
  OverlayPolygon polygon;
  for (int k = 0; k < 6; ++k) {
    const double a = 2.0 * 3.14159265358979 * k / 6.0 + 0.3;
    const double r = radius * (k % 2 == 0 ? 1.0 : 0.7);
    polygon.points.emplace_back(center.x() + r * std::cos(a), center.y() + r * std::sin(a), z);
  }
  for (const Eigen::Vector3d& p : polygon.points) {
    OverlayMarker contact;
    contact.position = p;
    contact.radius_px = 3.5f;
    contact.color = {0.95f, 0.55f, 0.05f};
    scene->markers.push_back(contact);
    OverlaySegment normal;
    normal.a = p;
    normal.b = p + Eigen::Vector3d(0, 0, 0.02);
    normal.arrow = true;
    normal.width_px = 1.5f;
    normal.color = {0.95f, 0.55f, 0.05f};
    scene->segments.push_back(normal);
  }
  scene->polygons.push_back(polygon);
  OverlayMarker mass;
  mass.position = com;
  mass.style = MarkerStyle::kCenterOfMass;
  mass.radius_px = 6.0f;
  scene->markers.push_back(mass);
  OverlaySegment drop;
  drop.a = com;
  drop.b = Eigen::Vector3d(com.x(), com.y(), z);
  drop.dashed = true;
  drop.width_px = 1.5f;
  scene->segments.push_back(drop);
  OverlayMarker foot;
  foot.position = drop.b;
  foot.style = MarkerStyle::kRing;
  foot.radius_px = 5.0f;
  foot.color = {0.1f, 0.6f, 0.15f};
  scene->markers.push_back(foot);
}

}  // namespace

Scene OverlayStackScene(double shift_x_m) {
  Scene scene;
  auto a = std::make_shared<geometry::TriangleMesh>(MakeRubbleMesh(11, {0.08, 0.06, 0.03}));
  auto b = std::make_shared<geometry::TriangleMesh>(MakeRubbleMesh(22, {0.065, 0.05, 0.028}));
  auto c = std::make_shared<geometry::TriangleMesh>(MakeRubbleMesh(33, {0.05, 0.04, 0.025}));
  double top_a = 0, top_b = 0, top_c = 0;
  SceneMesh stone_a{a, Rest(*a, 0, 0, 0, 0.2, &top_a), StoneColor(0)};
  SceneMesh stone_b{b, Rest(*b, 0.005 + shift_x_m, 0.004, top_a, 0.9, &top_b), StoneColor(1)};
  stone_b.selected = true;
  SceneMesh stone_c{c, Rest(*c, -0.004 + shift_x_m, 0.0, top_b, -0.4, &top_c), StoneColor(4)};
  scene.meshes = {stone_a, stone_b, stone_c};

  SceneMesh target = stone_c;
  target.pose = Eigen::Translation3d(0.0, -0.11, 0.0) * stone_c.pose;
  target.ghost = true;
  target.color = {0.25f, 0.5f, 0.95f};
  scene.meshes.push_back(target);

  auto box = std::make_shared<geometry::TriangleMesh>(geometry::MakeBox({0.06, 0.06, 0.06}));
  SceneMesh block{
      box, Eigen::Isometry3d(Eigen::Translation3d(0.14, 0.07, 0.03)), {0.7f, 0.68f, 0.64f}};
  block.stone_texture = false;
  scene.meshes.push_back(block);

  AddSupport(&scene, stone_b.pose.translation(), 0.03, top_a, stone_b.pose.translation());
  AddSupport(&scene, stone_c.pose.translation(), 0.022, top_b, stone_c.pose.translation());

  OverlayLabel label;
  label.text = "target";
  label.world = target.pose.translation() + Eigen::Vector3d(0, 0, 0.03);
  scene.labels.push_back(label);
  return scene;
}

Scene PrimitivesScene() {
  Scene scene;
  auto cube = std::make_shared<geometry::TriangleMesh>(geometry::MakeBox({0.1, 0.1, 0.1}));
  auto slab = std::make_shared<geometry::TriangleMesh>(geometry::MakeBox({0.16, 0.08, 0.03}));
  auto egg = std::make_shared<geometry::TriangleMesh>(geometry::MakeEllipsoid({0.05, 0.04, 0.06}));
  scene.meshes.push_back(
      {cube, Eigen::Isometry3d(Eigen::Translation3d(0, 0, 0.05)), {0.7f, 0.2f, 0.15f}});
  scene.meshes.push_back(
      {slab,
       Eigen::Translation3d(0.02, 0.0, 0.115) * Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()),
       {0.2f, 0.35f, 0.7f}});
  scene.meshes.push_back(
      {egg, Eigen::Isometry3d(Eigen::Translation3d(0.15, 0.1, 0.06)), {0.8f, 0.75f, 0.6f}});
  for (SceneMesh& m : scene.meshes) m.stone_texture = false;
  return scene;
}

std::vector<SheetEntry> SheetEntries() {
  std::vector<SheetEntry> entries;
  const Eigen::Vector3d radii[] = {
      {0.08, 0.06, 0.03}, {0.06, 0.05, 0.035}, {0.05, 0.045, 0.04}, {0.09, 0.04, 0.025}};
  for (int i = 0; i < 4; ++i) {
    SheetEntry entry;
    entry.id = "stone_" + std::to_string(100 + i);
    entry.mesh = std::make_shared<geometry::TriangleMesh>(MakeRubbleMesh(40 + i, radii[i]));
    entry.color = StoneColor(i);
    entry.size_m = entry.mesh->Bounds().sizes();
    entry.mass_kg = entry.mesh->SignedVolume() * 2600.0;
    entries.push_back(entry);
  }
  entries[2].note = "repaired";
  return entries;
}

GlFixture& GlFixture::Get() {
  static GlFixture fixture = [] {
    GlFixture f;
    BackendOptions options;
    options.kind = BackendKind::kHeadless;
    f.backend = CreateBackend(options);
    f.renderer = std::make_unique<Renderer>();
    return f;
  }();
  return fixture;
}

Image RenderScene(const Scene& scene, ViewPreset view, int width, int height,
                  const RenderOptions& options) {
  GlFixture& gl = GlFixture::Get();
  Camera camera;
  camera.SetPreset(view);
  camera.FitToPoints(scene.FramingPoints(), static_cast<double>(width) / height);
  return RenderImage(*gl.backend, *gl.renderer, scene, camera, width, height, options);
}

GoldenResult CompareWithGolden(const Image& actual, const std::string& name,
                               const std::string& output_name, const GoldenTolerance& tolerance,
                               bool allow_update) {
  namespace fs = std::filesystem;
  GoldenResult result;
  const fs::path golden = fs::path(CAIRN_SOURCE_DIR) / "tests" / "golden" / (name + ".png");
  const char* update = std::getenv("CAIRN_UPDATE_GOLDEN");
  if (allow_update && update != nullptr && std::string(update) == "1") {
    WritePng(actual, golden.string());
    result.matched = result.updated = true;
    result.message = "updated reference " + golden.string();
    return result;
  }
  if (!fs::exists(golden)) {
    result.message = "no reference " + golden.string() +
                     "; make one deliberately with CAIRN_UPDATE_GOLDEN=1 (docs/rendering.md)";
  } else {
    const Image expected = ReadPng(golden.string());
    result.comparison = CompareImages(actual, expected, tolerance.channel);
    result.matched =
        result.comparison.same_size && result.comparison.pass_fraction >= tolerance.pass_fraction;
    char summary[200];
    std::snprintf(summary, sizeof summary,
                  "%s: %.4f of pixels within %d per channel (need %.4f), max difference %d",
                  name.c_str(), result.comparison.pass_fraction, tolerance.channel,
                  tolerance.pass_fraction, result.comparison.max_channel_difference);
    result.message = result.comparison.same_size
                         ? summary
                         : name + ": size " + std::to_string(actual.width) + "x" +
                               std::to_string(actual.height) + " differs from the reference's " +
                               std::to_string(expected.width) + "x" +
                               std::to_string(expected.height);
  }
  if (!result.matched) {
    const fs::path out = fs::path(CAIRN_BINARY_DIR) / "test-output" / "render";
    fs::create_directories(out);
    result.actual_path = (out / (output_name + ".actual.png")).string();
    WritePng(actual, result.actual_path);
    result.message += "\n  actual: " + result.actual_path;
    if (!result.comparison.diff.rgba.empty()) {
      result.diff_path = (out / (output_name + ".diff.png")).string();
      WritePng(result.comparison.diff, result.diff_path);
      result.message += "\n  diff:   " + result.diff_path;
    }
  }
  return result;
}

}  // namespace cairn::render::testing
