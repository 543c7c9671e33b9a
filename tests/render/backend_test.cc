// Backends chosen at run time, and a one-line error naming each failure when
// none can start.
#include "ui/render/backend.h"

#include <gtest/gtest.h>

#include <cstdlib>

#include "engine/core/error.h"

namespace cairn::render {
namespace {

TEST(RenderBackend, HeadlessStartsWithoutADisplay) {
  unsetenv("DISPLAY");
  unsetenv("WAYLAND_DISPLAY");
  BackendOptions options;
  options.kind = BackendKind::kHeadless;
  std::unique_ptr<RenderBackend> backend = CreateBackend(options);
  EXPECT_NE(backend->name().find("EGL headless"), std::string::npos) << backend->name();
  EXPECT_FALSE(backend->driver().renderer.empty());
  const Viewport viewport = backend->BeginFrame(32, 16);
  EXPECT_EQ(viewport.width, 32);
  EXPECT_EQ(backend->ReadFrame().height, 16);
  EXPECT_THROW(backend->BeginFrame(0, 16), std::invalid_argument);
}

TEST(RenderBackend, BogusEglPlatformFailsWithOneLineNamingEveryBackend) {
  setenv("EGL_PLATFORM", "bogus", 1);
  unsetenv("DISPLAY");
  unsetenv("WAYLAND_DISPLAY");
  try {
    CreateBackend(BackendOptions{});
    ADD_FAILURE() << "a backend started with EGL_PLATFORM=bogus and no display";
  } catch (const EnvironmentError& error) {
    const std::string message = error.what();
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
    EXPECT_NE(message.find("EGL_PLATFORM=bogus"), std::string::npos) << message;
    EXPECT_NE(message.find("EGL headless"), std::string::npos) << message;
    EXPECT_NE(message.find("GLFW window"), std::string::npos) << message;
  }
  unsetenv("EGL_PLATFORM");
}

TEST(RenderBackend, ParsesKinds) {
  EXPECT_EQ(ParseBackendKind("headless"), BackendKind::kHeadless);
  EXPECT_THROW(ParseBackendKind("vulkan"), InputError);
}

}  // namespace
}  // namespace cairn::render
