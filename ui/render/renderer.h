#pragma once

#include <Eigen/Core>
#include <memory>

#include "ui/render/camera.h"
#include "ui/render/scene.h"

namespace cairn::render {

/// A rectangle of the bound framebuffer in OpenGL convention: (x, y) is the
/// bottom left corner, pixels.
struct Viewport {
  int x = 0, y = 0, width = 0, height = 0;
  double aspect() const { return height > 0 ? static_cast<double>(width) / height : 1.0; }
};

/// How a frame looks. Defaults make presentation pictures.
struct RenderOptions {
  bool ground = true;    ///< light ground plane at z = 0, receiving shadows
  bool grid = true;      ///< grid lines on the ground
  bool axes = true;      ///< x (red), y (green), z (blue) at the origin
  bool shadows = true;   ///< soft shadows of the key light (shadow map + PCF)
  int msaa_samples = 4;  ///< clamped to what the driver offers; 1 turns MSAA off
  int shadow_map_size = 2048;
  double grid_spacing = 0.0;  ///< minor grid step, m; 0 picks a round step from the scene size
  /// Opacity of the parts of overlays hidden behind stones (x-ray), 0..1.
  float hidden_overlay_opacity = 0.35f;
  float exposure = 1.0f;
  /// Sky gradient behind the scene, linear RGB.
  Eigen::Vector3f background_top{0.47f, 0.55f, 0.66f};
  Eigen::Vector3f background_horizon{0.86f, 0.87f, 0.88f};
  Eigen::Vector3f ground_color{0.46f, 0.45f, 0.43f};
  Eigen::Vector3f selection_color{1.0f, 0.42f, 0.05f};
};

/// The OpenGL 3.3 core renderer of Cairn: stones lit by a key light with soft
/// shadows, a fill light and hemispheric ambient, in linear light, multisampled
/// and converted to sRGB on output; ground grid and axes; overlays (support
/// polygons, markers, segments and arrows, ghosts, selection, text labels).
///
/// A Renderer belongs to the OpenGL context that was current when it was
/// made: construct, render and destroy it with that context current, on one
/// thread. It draws into whatever draw framebuffer is bound (a window's
/// default framebuffer, a Framebuffer, an ImGui viewport's FBO) at the given
/// viewport, so the studio and the headless tools share it.
class Renderer {
 public:
  /// Compiles the shaders. Precondition: an OpenGL 3.3 core context is current.
  /// @throws cairn::EnvironmentError naming the shader or GL call that failed.
  Renderer();
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  /// Draws `scene` seen by `camera` into `viewport` of the currently bound draw
  /// framebuffer, replacing what was there (opaque: alpha 1). Restores the
  /// draw framebuffer binding and the viewport; leaves depth test, blending,
  /// culling, stencil and scissor disabled.
  /// Preconditions: viewport.width and height > 0.
  /// @throws std::invalid_argument for an empty viewport; cairn::EnvironmentError
  ///         when the driver fails (out of memory, missing font for labels).
  void Render(const Scene& scene, const Camera& camera, const Viewport& viewport,
              const RenderOptions& options = {});

  /// Forgets GPU buffers of meshes no scene has used since the last call.
  void ReleaseUnusedMeshes();

  /// Clip planes the last Render used (near, far), for tests and pickers.
  Eigen::Vector2d last_clip_planes() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cairn::render
