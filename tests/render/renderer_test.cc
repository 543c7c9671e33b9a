// Properties of the renderer that hold on any driver: it really draws, into
// the bound framebuffer's viewport only, in sRGB, and each feature shows.
#include "ui/render/renderer.h"

#include <GL/gl.h>
#include <gtest/gtest.h>

#include <iostream>

#include "tests/render/render_test_support.h"
#include "ui/render/demo_scene.h"
#include "ui/render/framebuffer.h"

namespace cairn::render::testing {
namespace {

TEST(RenderDriver, LoadsARealDriverAndDrawsANonBlankFrame) {
  GlFixture& gl = GlFixture::Get();
  const DriverInfo& driver = gl.backend->driver();
  std::cout << "[ driver ] " << gl.backend->name() << ": " << driver.vendor << " / "
            << driver.renderer << " / " << driver.version << "\n";
  ASSERT_FALSE(driver.renderer.empty()) << "GL_RENDERER is empty: no driver loaded";
  const Image image = RenderScene(MakeDemoStack(6, 1), ViewPreset::kIso, 320, 240);
  EXPECT_TRUE(HasContent(image, 0.05)) << "the frame is blank";
  // Stones are darker than the light studio background around them.
  const std::uint8_t* corner = image.Pixel(2, 2);
  int darker = 0;
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width; ++x) darker += image.Pixel(x, y)[1] + 60 < corner[1];
  }
  EXPECT_GT(darker, image.width * image.height / 50);
}

TEST(Renderer, OutputIsSrgbEncoded) {
  Scene empty;
  RenderOptions options;
  options.ground = false;
  options.axes = false;
  options.background_top = options.background_horizon = {0.5f, 0.5f, 0.5f};
  const Image image = RenderScene(empty, ViewPreset::kIso, 64, 64, options);
  // Linear 0.5 is sRGB 188; a plain 8-bit write would give 128.
  const std::uint8_t* centre = image.Pixel(32, 32);
  EXPECT_NEAR(centre[0], 188, 2);
  EXPECT_EQ(centre[3], 255);
}

TEST(Renderer, DrawsOnlyIntoTheViewportOfTheBoundFramebuffer) {
  GlFixture& gl = GlFixture::Get();
  Framebuffer target(200, 100, 1);
  target.Clear({1.0f, 0.0f, 1.0f, 1.0f});
  target.Bind();
  Camera camera;
  const Scene scene = PrimitivesScene();
  camera.FitToBounds(scene.Bounds(), 1.0);
  gl.renderer->Render(scene, camera, Viewport{100, 0, 100, 100});
  GLint bound = -1;
  glGetIntegerv(GL_DRAW_FRAMEBUFFER_BINDING, &bound);
  const Image image = target.Read();
  for (int y = 0; y < 100; y += 9) {
    for (int x = 0; x < 100; x += 9) {
      const std::uint8_t* p = image.Pixel(x, y);
      ASSERT_TRUE(p[0] == 255 && p[1] == 0 && p[2] == 255)
          << "left half touched at " << x << "," << y;
    }
  }
  int magenta = 0;
  for (int y = 0; y < 100; ++y) {
    for (int x = 100; x < 200; ++x) {
      const std::uint8_t* p = image.Pixel(x, y);
      magenta += p[0] == 255 && p[1] == 0 && p[2] == 255;
    }
  }
  EXPECT_EQ(magenta, 0) << "right half not drawn";
  EXPECT_NE(bound, 0) << "the renderer did not restore the caller's framebuffer";
}

TEST(Renderer, RejectsAnEmptyViewport) {
  GlFixture& gl = GlFixture::Get();
  EXPECT_THROW(gl.renderer->Render(Scene{}, Camera{}, Viewport{0, 0, 0, 10}),
               std::invalid_argument);
}

/// Fraction of pixels where two renders differ by more than 12 in a channel.
double Changed(const Image& a, const Image& b) {
  return 1.0 - CompareImages(a, b, 12).pass_fraction;
}

TEST(Renderer, ShadowsDarkenTheGround) {
  const Scene scene = PrimitivesScene();
  RenderOptions no_shadows;
  no_shadows.shadows = false;
  const Image lit = RenderScene(scene, ViewPreset::kIso, 240, 180, no_shadows);
  const Image shaded = RenderScene(scene, ViewPreset::kIso, 240, 180);
  long sum_lit = 0, sum_shaded = 0;
  for (size_t i = 0; i < lit.rgba.size(); i += 4) {
    sum_lit += lit.rgba[i + 1];
    sum_shaded += shaded.rgba[i + 1];
  }
  EXPECT_LT(sum_shaded,
            sum_lit - static_cast<long>(lit.width) * lit.height);  // > 1 level on average
}

TEST(Renderer, SelectionGhostAndOverlaysEachChangeThePicture) {
  Scene base = OverlayStackScene();
  Scene plain = base;
  plain.polygons.clear();
  plain.markers.clear();
  plain.segments.clear();
  plain.labels.clear();
  for (SceneMesh& m : plain.meshes) m.selected = false;
  Scene unselected = base;
  for (SceneMesh& m : unselected.meshes) m.selected = false;
  Scene no_ghost = base;
  no_ghost.meshes.erase(std::remove_if(no_ghost.meshes.begin(), no_ghost.meshes.end(),
                                       [](const SceneMesh& m) { return m.ghost; }),
                        no_ghost.meshes.end());
  const Image full = RenderScene(base, ViewPreset::kIso, 320, 240);
  EXPECT_GT(Changed(full, RenderScene(plain, ViewPreset::kIso, 320, 240)), 0.01);
  EXPECT_GT(Changed(full, RenderScene(unselected, ViewPreset::kIso, 320, 240)), 0.003);
  EXPECT_GT(Changed(full, RenderScene(no_ghost, ViewPreset::kIso, 320, 240)), 0.005);
}

TEST(Renderer, GhostIsTranslucent) {
  auto box = std::make_shared<geometry::TriangleMesh>(geometry::MakeBox({0.1, 0.1, 0.1}));
  Scene solid;
  solid.meshes.push_back(
      {box, Eigen::Isometry3d(Eigen::Translation3d(0, 0, 0.05)), {0.05f, 0.05f, 0.6f}});
  solid.meshes[0].stone_texture = false;
  Scene ghost = solid;
  ghost.meshes[0].ghost = true;
  RenderOptions options;
  options.grid = false;
  options.axes = false;
  Camera camera;
  camera.FitToBounds(solid.Bounds(), 1.0);
  GlFixture& gl = GlFixture::Get();
  const Image a = RenderImage(*gl.backend, *gl.renderer, solid, camera, 100, 100, options);
  const Image b = RenderImage(*gl.backend, *gl.renderer, ghost, camera, 100, 100, options);
  const Image c = RenderImage(*gl.backend, *gl.renderer, Scene{}, camera, 100, 100, options);
  // At the centre the ghost's red lies between the opaque box and the empty ground.
  const int solid_red = a.Pixel(50, 50)[0], ghost_red = b.Pixel(50, 50)[0],
            ground_red = c.Pixel(50, 50)[0];
  EXPECT_LT(solid_red + 20, ghost_red);
  EXPECT_LT(ghost_red + 5, ground_red);
}

TEST(Renderer, MarkerDrawsItsColourWhereItProjects) {
  Scene scene;
  OverlayMarker marker;
  marker.position = Eigen::Vector3d(0, 0, 0.05);
  marker.color = {0.0f, 1.0f, 0.0f};
  marker.radius_px = 8.0f;
  scene.markers.push_back(marker);
  RenderOptions options;
  options.axes = false;
  Camera camera;
  camera.target = marker.position;
  camera.distance = 0.5;
  GlFixture& gl = GlFixture::Get();
  const Image image = RenderImage(*gl.backend, *gl.renderer, scene, camera, 80, 80, options);
  const std::uint8_t* p = image.Pixel(40, 40);
  EXPECT_GT(p[1], 200);
  EXPECT_LT(p[0], 60);
  EXPECT_LT(p[2], 60);
}

}  // namespace
}  // namespace cairn::render::testing
