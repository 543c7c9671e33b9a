#pragma once

#include <Eigen/Geometry>
#include <string>
#include <vector>

namespace cairn::render {

/// Standard views. World z is up; "front" looks along +y (from -y), "side"
/// along -x (from +x), "top" straight down with +y up on screen, "iso" from
/// (+x, -y, +z) at the isometric elevation of 35.26 degrees.
enum class ViewPreset { kIso, kFront, kSide, kTop };

/// Parses "iso", "front", "side" or "top".
/// @throws cairn::InputError naming the value otherwise.
ViewPreset ParseViewPreset(const std::string& name);
const char* ViewPresetName(ViewPreset preset);

/// An orbit camera around a target point: the eye sits at `distance` from
/// `target` in the direction given by `yaw` (azimuth from +x, counter-clockwise
/// seen from above) and `pitch` (elevation above the ground plane), both in
/// radians. Pure math: usable without an OpenGL context.
struct Camera {
  Eigen::Vector3d target = Eigen::Vector3d::Zero();
  double distance = 1.0;  ///< metres, > 0
  double yaw = -0.7853981633974483;
  double pitch = 0.6154797086703874;
  double vertical_fov = 0.5235987755982988;  ///< radians (30 degrees), in (0, pi)
  bool orthographic = false;

  /// Unit vector from the target to the eye.
  Eigen::Vector3d Direction() const;
  Eigen::Vector3d Eye() const { return target + distance * Direction(); }
  /// Screen right and screen up in the world (orthonormal with Direction()).
  Eigen::Vector3d Right() const;
  Eigen::Vector3d Up() const;

  /// Rotates the eye around the target. Pitch is clamped to [-89.9, 90] degrees.
  void Orbit(double delta_yaw, double delta_pitch);
  /// Moves target and eye in the view plane so that a point at the target's
  /// depth follows a mouse drag of (dx, dy) pixels (y down) in a viewport
  /// `viewport_height` pixels tall. Precondition: viewport_height > 0.
  void Pan(double dx_px, double dy_px, int viewport_height);
  /// Multiplies the distance by `factor` (< 1 moves closer). Ignored unless > 0.
  void Zoom(double factor);
  /// Sets yaw and pitch of a standard view; keeps target and distance.
  void SetPreset(ViewPreset preset);
  /// Chooses target and distance so that `bounds` fills the view of aspect
  /// ratio `aspect` (width / height), leaving `margin` (1.1 = 10 % each way)
  /// around it; keeps the direction. An empty box leaves the camera unchanged.
  void FitToBounds(const Eigen::AlignedBox3d& bounds, double aspect, double margin = 1.12);
  /// The same for a set of points (tighter than their box: e.g. the posed
  /// vertices of a scene, Scene::FramingPoints()). No points: unchanged.
  void FitToPoints(const std::vector<Eigen::Vector3d>& points, double aspect, double margin = 1.12);

  /// World to eye transform (OpenGL convention, looking down -z).
  Eigen::Matrix4d ViewMatrix() const;
  /// Eye to clip transform. Preconditions: aspect > 0, 0 < near < far.
  Eigen::Matrix4d ProjectionMatrix(double aspect, double near, double far) const;
};

}  // namespace cairn::render
