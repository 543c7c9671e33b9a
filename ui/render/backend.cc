#include "ui/render/backend.h"

#include <GL/gl.h>
#include <GLFW/glfw3.h>

#include <cstdlib>
#include <optional>
#include <stdexcept>

#include "engine/core/error.h"
#include "ui/render/framebuffer.h"

namespace cairn::render {

namespace {

const char* GlString(GLenum name) {
  const GLubyte* s = glGetString(name);
  return s ? reinterpret_cast<const char*>(s) : "";
}

void CheckSize(int width, int height) {
  if (width <= 0 || height <= 0) {
    throw std::invalid_argument("frame size must be positive, got " + std::to_string(width) + "x" +
                                std::to_string(height));
  }
}

/// An offscreen RGBA8 target reused while the size stays the same. The
/// Renderer multisamples internally, so this target needs no samples.
class OffscreenTarget {
 public:
  Viewport Begin(int width, int height) {
    CheckSize(width, height);
    if (!framebuffer_ || framebuffer_->width() != width || framebuffer_->height() != height) {
      framebuffer_.reset();
      framebuffer_ = std::make_unique<Framebuffer>(width, height, 1);
    }
    framebuffer_->Clear({0, 0, 0, 1});
    return {0, 0, width, height};
  }
  Image Read() const {
    if (!framebuffer_) throw std::logic_error("ReadFrame called before BeginFrame");
    return framebuffer_->Read();
  }
  void Release() { framebuffer_.reset(); }

 private:
  std::unique_ptr<Framebuffer> framebuffer_;
};

class HeadlessBackend final : public RenderBackend {
 public:
  explicit HeadlessBackend(HeadlessPlatform platform) : context_(platform) {}
  ~HeadlessBackend() override { target_.Release(); }  // while the context lives
  std::string name() const override { return "EGL headless (" + context_.driver().platform + ")"; }
  const DriverInfo& driver() const override { return context_.driver(); }
  Viewport BeginFrame(int width, int height) override { return target_.Begin(width, height); }
  Image ReadFrame() override { return target_.Read(); }

 private:
  HeadlessContext context_;
  OffscreenTarget target_;
};

std::string& LastGlfwError() {
  static std::string error;  // GLFW reports errors through a C callback
  return error;
}

}  // namespace

GLFWwindow* OpenGlfwWindow(int width, int height, const std::string& title, bool visible) {
  glfwSetErrorCallback([](int code, const char* text) {
    LastGlfwError() = std::string(text) + " (GLFW error " + std::to_string(code) + ")";
  });
  LastGlfwError().clear();
  if (!glfwInit()) {
    const bool no_display =
        std::getenv("DISPLAY") == nullptr && std::getenv("WAYLAND_DISPLAY") == nullptr;
    throw EnvironmentError("GLFW: cannot initialise: " + LastGlfwError() +
                           (no_display ? " (neither DISPLAY nor WAYLAND_DISPLAY is set)" : ""));
  }
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
  glfwWindowHint(GLFW_VISIBLE, visible ? GLFW_TRUE : GLFW_FALSE);
  GLFWwindow* window = glfwCreateWindow(width, height, title.c_str(), nullptr, nullptr);
  if (window == nullptr) {
    glfwTerminate();
    throw EnvironmentError("GLFW: cannot create an OpenGL 3.3 core window: " + LastGlfwError());
  }
  glfwMakeContextCurrent(window);
  return window;
}

Image ReadBackBuffer(int width, int height) {
  Image image;
  image.width = width;
  image.height = height;
  std::vector<std::uint8_t> bottom_up(static_cast<size_t>(width) * height * 4);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
  glReadBuffer(GL_BACK);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, width, height, GL_RGBA, GL_UNSIGNED_BYTE, bottom_up.data());
  image.rgba.resize(bottom_up.size());
  const size_t row = static_cast<size_t>(width) * 4;
  for (int y = 0; y < height; ++y) {
    std::copy_n(bottom_up.data() + static_cast<size_t>(height - 1 - y) * row, row,
                image.rgba.data() + static_cast<size_t>(y) * row);
  }
  return image;
}

namespace {

class WindowBackend final : public RenderBackend {
 public:
  explicit WindowBackend(const BackendOptions& options) : visible_(options.window_visible) {
    window_ = OpenGlfwWindow(std::max(options.window_width, 1), std::max(options.window_height, 1),
                             options.window_title, visible_);
    glfwSwapInterval(1);
    driver_.platform = "glfw";
    driver_.vendor = GlString(GL_VENDOR);
    driver_.renderer = GlString(GL_RENDERER);
    driver_.version = GlString(GL_VERSION);
  }
  ~WindowBackend() override {
    target_.Release();
    glfwDestroyWindow(window_);
    glfwTerminate();
  }
  std::string name() const override { return visible_ ? "GLFW window" : "GLFW hidden window"; }
  const DriverInfo& driver() const override { return driver_; }
  Viewport BeginFrame(int width, int height) override {
    if (!visible_) return target_.Begin(width, height);
    int w = 0, h = 0;
    glfwGetFramebufferSize(window_, &w, &h);
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    glViewport(0, 0, w, h);
    window_size_ = {w, h};
    return {0, 0, std::max(w, 1), std::max(h, 1)};
  }
  Image ReadFrame() override {
    if (!visible_) return target_.Read();
    return ReadBackBuffer(window_size_.first, window_size_.second);
  }
  void Present() override {
    if (visible_) glfwSwapBuffers(window_);
  }
  bool ShouldClose() override {
    glfwPollEvents();
    return glfwWindowShouldClose(window_) != 0;
  }

 private:
  bool visible_;
  GLFWwindow* window_ = nullptr;
  DriverInfo driver_;
  OffscreenTarget target_;
  std::pair<int, int> window_size_{0, 0};
};

}  // namespace

BackendKind ParseBackendKind(const std::string& name) {
  if (name == "auto") return BackendKind::kAuto;
  if (name == "headless") return BackendKind::kHeadless;
  if (name == "window") return BackendKind::kWindow;
  throw InputError("backend '" + name + "' is not one of auto, headless, window");
}

std::unique_ptr<RenderBackend> CreateBackend(const BackendOptions& options) {
  std::string failures;
  auto note = [&](const std::string& what, const std::exception& error) {
    failures += (failures.empty() ? "" : "; ") + what + ": " + error.what();
  };
  if (options.kind == BackendKind::kAuto || options.kind == BackendKind::kHeadless) {
    try {
      return std::make_unique<HeadlessBackend>(options.headless_platform);
    } catch (const EnvironmentError& error) {
      note("EGL headless", error);
    }
  }
  if (options.kind == BackendKind::kAuto || options.kind == BackendKind::kWindow) {
    BackendOptions window = options;
    if (options.kind == BackendKind::kAuto) window.window_visible = false;
    try {
      return std::make_unique<WindowBackend>(window);
    } catch (const EnvironmentError& error) {
      note("GLFW window", error);
    }
  }
  throw EnvironmentError("no OpenGL 3.3 backend could start: " + failures);
}

Image RenderImage(RenderBackend& backend, Renderer& renderer, const Scene& scene,
                  const Camera& camera, int width, int height, const RenderOptions& options) {
  const Viewport viewport = backend.BeginFrame(width, height);
  renderer.Render(scene, camera, viewport, options);
  return backend.ReadFrame();
}

}  // namespace cairn::render
