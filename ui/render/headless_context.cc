#include "ui/render/headless_context.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GL/gl.h>

#include <cstdlib>
#include <string>
#include <vector>

#include "engine/core/error.h"

namespace cairn::render {

namespace {

std::string EglErrorName(EGLint error) {
  switch (error) {
    case EGL_SUCCESS:
      return "EGL_SUCCESS";
    case EGL_NOT_INITIALIZED:
      return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ACCESS:
      return "EGL_BAD_ACCESS";
    case EGL_BAD_ALLOC:
      return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE:
      return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONFIG:
      return "EGL_BAD_CONFIG";
    case EGL_BAD_CONTEXT:
      return "EGL_BAD_CONTEXT";
    case EGL_BAD_DISPLAY:
      return "EGL_BAD_DISPLAY";
    case EGL_BAD_MATCH:
      return "EGL_BAD_MATCH";
    case EGL_BAD_PARAMETER:
      return "EGL_BAD_PARAMETER";
    default:
      return "EGL error 0x" + [&] {
        char buffer[16];
        snprintf(buffer, sizeof buffer, "%x", static_cast<unsigned>(error));
        return std::string(buffer);
      }();
  }
}

[[noreturn]] void Fail(const std::string& step, const std::string& platform) {
  throw EnvironmentError("EGL: " + step + " failed on the " + platform + " platform (" +
                         EglErrorName(eglGetError()) + ")");
}

bool HasExtension(const char* list, const std::string& name) {
  if (list == nullptr) return false;
  const std::string all = std::string(" ") + list + " ";
  return all.find(" " + name + " ") != std::string::npos;
}

template <typename F>
F Load(const char* name) {
  return reinterpret_cast<F>(eglGetProcAddress(name));
}

EGLDisplay OpenDisplay(HeadlessPlatform platform, std::string* platform_name) {
  const char* client_extensions = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  if (!HasExtension(client_extensions, "EGL_EXT_platform_base")) {
    throw EnvironmentError(
        "EGL: no EGL driver found (the client library offers no EGL_EXT_platform_base); "
        "install libegl1 and libegl-mesa0");
  }
  auto get_platform_display = Load<PFNEGLGETPLATFORMDISPLAYEXTPROC>("eglGetPlatformDisplayEXT");
  if (get_platform_display == nullptr) {
    throw EnvironmentError("EGL: eglGetPlatformDisplayEXT is not available");
  }

  if (platform == HeadlessPlatform::kDevice || platform == HeadlessPlatform::kAuto) {
    auto query_devices = Load<PFNEGLQUERYDEVICESEXTPROC>("eglQueryDevicesEXT");
    auto query_device_string = Load<PFNEGLQUERYDEVICESTRINGEXTPROC>("eglQueryDeviceStringEXT");
    EGLint count = 0;
    if (query_devices != nullptr && query_devices(0, nullptr, &count) && count > 0) {
      std::vector<EGLDeviceEXT> devices(static_cast<size_t>(count));
      query_devices(count, devices.data(), &count);
      for (EGLDeviceEXT device : devices) {
        // Mesa lists its software device too; in auto mode prefer a real GPU
        // and leave software rendering to the surfaceless platform.
        const char* extensions =
            query_device_string ? query_device_string(device, EGL_EXTENSIONS) : nullptr;
        if (platform == HeadlessPlatform::kAuto &&
            HasExtension(extensions, "EGL_MESA_device_software")) {
          continue;
        }
        EGLDisplay display = get_platform_display(EGL_PLATFORM_DEVICE_EXT, device, nullptr);
        if (display != EGL_NO_DISPLAY && eglInitialize(display, nullptr, nullptr)) {
          *platform_name = "device";
          return display;
        }
      }
    }
    if (platform == HeadlessPlatform::kDevice) {
      throw EnvironmentError("EGL: no usable EGL device (EGL_EXT_platform_device)");
    }
  }

  *platform_name = "surfaceless";
  if (!HasExtension(client_extensions, "EGL_MESA_platform_surfaceless")) {
    throw EnvironmentError(
        "EGL: Mesa's surfaceless platform (EGL_MESA_platform_surfaceless) is not available; "
        "install libegl-mesa0");
  }
  EGLDisplay display =
      get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
  if (display == EGL_NO_DISPLAY) Fail("eglGetPlatformDisplayEXT", *platform_name);
  if (!eglInitialize(display, nullptr, nullptr)) Fail("eglInitialize", *platform_name);
  return display;
}

const char* GlString(GLenum name) {
  const GLubyte* s = glGetString(name);
  return s ? reinterpret_cast<const char*>(s) : "";
}

}  // namespace

struct HeadlessContext::Impl {
  EGLDisplay display = EGL_NO_DISPLAY;
  EGLContext context = EGL_NO_CONTEXT;
  DriverInfo driver;
};

HeadlessContext::HeadlessContext(HeadlessPlatform platform) : impl_(std::make_unique<Impl>()) {
  // EGL_PLATFORM is Mesa's way for a user to pick a platform; honour it in
  // auto mode rather than silently ignoring it.
  if (const char* requested = std::getenv("EGL_PLATFORM");
      platform == HeadlessPlatform::kAuto && requested != nullptr && *requested != '\0') {
    const std::string name = requested;
    if (name == "surfaceless") {
      platform = HeadlessPlatform::kSurfaceless;
    } else if (name == "device") {
      platform = HeadlessPlatform::kDevice;
    } else {
      throw EnvironmentError(
          "EGL: EGL_PLATFORM=" + name +
          " is not a headless platform (use surfaceless or device, or unset it)");
    }
  }
  impl_->display = OpenDisplay(platform, &impl_->driver.platform);
  const std::string& name = impl_->driver.platform;
  try {
    const char* display_extensions = eglQueryString(impl_->display, EGL_EXTENSIONS);
    if (!HasExtension(display_extensions, "EGL_KHR_surfaceless_context")) {
      throw EnvironmentError("EGL: the " + name + " display lacks EGL_KHR_surfaceless_context");
    }
    if (!eglBindAPI(EGL_OPENGL_API)) Fail("eglBindAPI(EGL_OPENGL_API)", name);
    const EGLint config_attributes[] = {EGL_SURFACE_TYPE, EGL_PBUFFER_BIT, EGL_RENDERABLE_TYPE,
                                        EGL_OPENGL_BIT, EGL_NONE};
    EGLConfig config = nullptr;
    EGLint config_count = 0;
    // Surfaceless Mesa may offer configs without pbuffer support; accept any.
    if (!eglChooseConfig(impl_->display, config_attributes, &config, 1, &config_count) ||
        config_count == 0) {
      const EGLint any[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
      if (!eglChooseConfig(impl_->display, any, &config, 1, &config_count) || config_count == 0) {
        Fail("eglChooseConfig (no OpenGL config)", name);
      }
    }
    const EGLint context_attributes[] = {EGL_CONTEXT_MAJOR_VERSION,
                                         3,
                                         EGL_CONTEXT_MINOR_VERSION,
                                         3,
                                         EGL_CONTEXT_OPENGL_PROFILE_MASK,
                                         EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                                         EGL_NONE};
    impl_->context = eglCreateContext(impl_->display, config, EGL_NO_CONTEXT, context_attributes);
    if (impl_->context == EGL_NO_CONTEXT) Fail("eglCreateContext (OpenGL 3.3 core)", name);
    if (!eglMakeCurrent(impl_->display, EGL_NO_SURFACE, EGL_NO_SURFACE, impl_->context)) {
      Fail("eglMakeCurrent", name);
    }
  } catch (...) {
    if (impl_->context != EGL_NO_CONTEXT) eglDestroyContext(impl_->display, impl_->context);
    eglTerminate(impl_->display);
    eglReleaseThread();
    throw;
  }
  impl_->driver.vendor = GlString(GL_VENDOR);
  impl_->driver.renderer = GlString(GL_RENDERER);
  impl_->driver.version = GlString(GL_VERSION);
}

HeadlessContext::~HeadlessContext() {
  eglMakeCurrent(impl_->display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  eglDestroyContext(impl_->display, impl_->context);
  eglTerminate(impl_->display);
  // The thread's own EGL state (its last error, its bound API), which EGL
  // keeps until the thread releases it (EGL 1.5 §3.11): a thread that
  // rendered and ended would otherwise leave it behind.
  eglReleaseThread();
}

const DriverInfo& HeadlessContext::driver() const {
  return impl_->driver;
}

}  // namespace cairn::render
