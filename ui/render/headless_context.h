#pragma once

#include <memory>
#include <string>

namespace cairn::render {

/// Which EGL platform to open a headless display on.
enum class HeadlessPlatform {
  kAuto,         ///< EGL device platform (GPU drivers), then Mesa surfaceless.
  kSurfaceless,  ///< Mesa's EGL_PLATFORM_SURFACELESS_MESA (CPU rendering with llvmpipe).
  kDevice,       ///< EGL_EXT_platform_device (e.g. NVIDIA without an X server).
};

/// Facts about the OpenGL driver that a context got.
struct DriverInfo {
  std::string platform;  ///< "surfaceless" or "device"
  std::string vendor;    ///< GL_VENDOR
  std::string renderer;  ///< GL_RENDERER, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)"
  std::string version;   ///< GL_VERSION
};

/// An OpenGL 3.3 core context with no window, made current on the calling
/// thread for its lifetime. Render into framebuffer objects.
class HeadlessContext {
 public:
  /// Opens an EGL display on `platform`, creates a 3.3 core context and makes
  /// it current (surfaceless).
  /// @throws cairn::EnvironmentError naming the EGL step that failed
  ///         ("EGL: eglInitialize failed on the surfaceless platform (EGL_NOT_INITIALIZED)").
  explicit HeadlessContext(HeadlessPlatform platform = HeadlessPlatform::kAuto);
  ~HeadlessContext();
  HeadlessContext(const HeadlessContext&) = delete;
  HeadlessContext& operator=(const HeadlessContext&) = delete;

  const DriverInfo& driver() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cairn::render
