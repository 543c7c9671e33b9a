// The renderer gets a real headless OpenGL 3.3 core context through EGL
// (Mesa's surfaceless platform on CPU-only machines) and draws into an FBO.
#include <gtest/gtest.h>

#include <cstdio>
#include <iostream>

#include "engine/core/error.h"
#include "ui/render/framebuffer.h"
#include "ui/render/headless_context.h"

namespace cairn::render {
namespace {

TEST(RenderSmoke, HeadlessContextClearsFramebufferAndReadsColourBack) {
  std::unique_ptr<HeadlessContext> context;
  try {
    context = std::make_unique<HeadlessContext>(HeadlessPlatform::kSurfaceless);
  } catch (const EnvironmentError& error) {
    FAIL() << "no headless OpenGL context: " << error.what();
  }
  const DriverInfo& driver = context->driver();
  std::cout << "[ driver ] " << driver.platform << ": " << driver.renderer << " / "
            << driver.version << "\n";
  EXPECT_FALSE(driver.renderer.empty()) << "GL_RENDERER is empty: the driver did not load";
  int major = 0, minor = 0;
  ASSERT_EQ(std::sscanf(driver.version.c_str(), "%d.%d", &major, &minor), 2) << driver.version;
  EXPECT_GE(major * 10 + minor, 33) << "need OpenGL 3.3 core, got " << driver.version;

  Framebuffer framebuffer(64, 48, 4);
  framebuffer.Clear({0.2f, 0.4f, 0.6f, 1.0f});
  const Image image = framebuffer.Read();
  ASSERT_EQ(image.width, 64);
  ASSERT_EQ(image.height, 48);
  for (const auto& [x, y] : {std::pair{0, 0}, std::pair{63, 47}, std::pair{31, 20}}) {
    const std::uint8_t* p = image.Pixel(x, y);
    EXPECT_NEAR(p[0], 51, 1) << "at " << x << "," << y;
    EXPECT_NEAR(p[1], 102, 1);
    EXPECT_NEAR(p[2], 153, 1);
    EXPECT_EQ(p[3], 255);
  }
}

TEST(RenderSmoke, RejectsEmptyFramebuffer) {
  HeadlessContext context(HeadlessPlatform::kSurfaceless);
  EXPECT_THROW(Framebuffer(0, 10), std::invalid_argument);
}

}  // namespace
}  // namespace cairn::render
