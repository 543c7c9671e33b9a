#pragma once

#include <memory>
#include <string>

#include "ui/render/headless_context.h"
#include "ui/render/image.h"
#include "ui/render/renderer.h"

struct GLFWwindow;

namespace cairn::render {

/// Opens a GLFW window with a current OpenGL 3.3 core context (the studio and
/// the window backend share this one path). The caller owns the window and
/// ends GLFW with glfwDestroyWindow + glfwTerminate.
/// @throws cairn::EnvironmentError naming the GLFW failure, and saying so
///   when neither DISPLAY nor WAYLAND_DISPLAY is set.
GLFWwindow* OpenGlfwWindow(int width, int height, const std::string& title, bool visible);

/// Reads the bound window's back buffer, `width` x `height` (RGBA, rows top to
/// bottom). Needs the window's context current.
Image ReadBackBuffer(int width, int height);

/// Where frames go. Chosen at run time; every backend gives an OpenGL 3.3
/// core context and a draw target the Renderer draws into.
enum class BackendKind {
  kAuto,      ///< EGL headless, then a hidden GLFW window
  kHeadless,  ///< EGL: the device platform on GPUs, Mesa's surfaceless platform on CPUs
  kWindow,    ///< a GLFW window (needs a display)
};

/// Parses "auto", "headless" or "window". @throws cairn::InputError otherwise.
BackendKind ParseBackendKind(const std::string& name);

struct BackendOptions {
  BackendKind kind = BackendKind::kAuto;
  HeadlessPlatform headless_platform = HeadlessPlatform::kAuto;  ///< EGL_PLATFORM overrides kAuto
  /// Window size in screen coordinates, title and visibility (kWindow only;
  /// kAuto's fallback window is hidden).
  int window_width = 1280, window_height = 720;
  std::string window_title = "Cairn";
  bool window_visible = true;
};

/// An OpenGL context plus a draw target, with one interface for a window and
/// for headless rendering (in the manner of Polyscope's backends). The
/// context is current on the creating thread for the backend's lifetime.
class RenderBackend {
 public:
  virtual ~RenderBackend() = default;

  /// Short human name, e.g. "EGL headless (surfaceless)" or "GLFW window".
  virtual std::string name() const = 0;
  virtual const DriverInfo& driver() const = 0;

  /// Binds a draw target for a frame and returns its viewport. Headless
  /// backends make an offscreen target of `width` x `height`; a visible window
  /// draws to its own framebuffer at its current size (the arguments are
  /// ignored), a hidden window to an offscreen target like headless.
  /// @throws std::invalid_argument for a non-positive size.
  virtual Viewport BeginFrame(int width, int height) = 0;
  /// Reads back what was drawn since BeginFrame (RGBA, rows top to bottom).
  virtual Image ReadFrame() = 0;
  /// Shows the frame (swaps a window's buffers); nothing for headless.
  virtual void Present() {}
  /// Polls window events; true once the user asked to close it.
  virtual bool ShouldClose() { return false; }
};

/// Starts a backend of `options.kind`.
/// @throws cairn::EnvironmentError with one line naming each backend tried
///   and why it failed, e.g. "no OpenGL 3.3 backend could start: EGL headless:
///   EGL: EGL_PLATFORM=bogus is not a headless platform …; GLFW window: X11:
///   The DISPLAY environment variable is missing".
std::unique_ptr<RenderBackend> CreateBackend(const BackendOptions& options = {});

/// Convenience for tools and tests: renders one frame of `scene` at
/// `width` x `height` with `renderer` on `backend` and reads it back.
Image RenderImage(RenderBackend& backend, Renderer& renderer, const Scene& scene,
                  const Camera& camera, int width, int height, const RenderOptions& options = {});

}  // namespace cairn::render
