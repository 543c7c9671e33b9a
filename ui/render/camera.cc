#include "ui/render/camera.h"

#include <algorithm>
#include <cmath>

#include "engine/core/error.h"

namespace cairn::render {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kDegree = kPi / 180.0;
}  // namespace

ViewPreset ParseViewPreset(const std::string& name) {
  if (name == "iso") return ViewPreset::kIso;
  if (name == "front") return ViewPreset::kFront;
  if (name == "side") return ViewPreset::kSide;
  if (name == "top") return ViewPreset::kTop;
  throw InputError("view '" + name + "' is not one of iso, front, side, top");
}

const char* ViewPresetName(ViewPreset preset) {
  switch (preset) {
    case ViewPreset::kIso:
      return "iso";
    case ViewPreset::kFront:
      return "front";
    case ViewPreset::kSide:
      return "side";
    case ViewPreset::kTop:
      return "top";
  }
  return "iso";
}

Eigen::Vector3d Camera::Direction() const {
  return {std::cos(pitch) * std::cos(yaw), std::cos(pitch) * std::sin(yaw), std::sin(pitch)};
}

Eigen::Vector3d Camera::Right() const {
  return {-std::sin(yaw), std::cos(yaw), 0.0};
}

Eigen::Vector3d Camera::Up() const {
  return Direction().cross(Right());
}

void Camera::Orbit(double delta_yaw, double delta_pitch) {
  yaw = std::remainder(yaw + delta_yaw, 2.0 * kPi);
  pitch = std::clamp(pitch + delta_pitch, -89.9 * kDegree, 90.0 * kDegree);
}

void Camera::Pan(double dx_px, double dy_px, int viewport_height) {
  if (viewport_height <= 0) return;
  const double metres_per_pixel =
      2.0 * distance * std::tan(vertical_fov / 2.0) / static_cast<double>(viewport_height);
  target += metres_per_pixel * (-dx_px * Right() + dy_px * Up());
}

void Camera::Zoom(double factor) {
  if (factor > 0.0 && std::isfinite(factor)) distance = std::max(distance * factor, 1e-4);
}

void Camera::SetPreset(ViewPreset preset) {
  switch (preset) {
    case ViewPreset::kIso:
      yaw = -45.0 * kDegree;
      pitch = std::atan(1.0 / std::sqrt(2.0));
      break;
    case ViewPreset::kFront:
      yaw = -90.0 * kDegree;
      pitch = 0.0;
      break;
    case ViewPreset::kSide:
      yaw = 0.0;
      pitch = 0.0;
      break;
    case ViewPreset::kTop:
      yaw = -90.0 * kDegree;
      pitch = 90.0 * kDegree;
      break;
  }
}

void Camera::FitToBounds(const Eigen::AlignedBox3d& bounds, double aspect, double margin) {
  if (bounds.isEmpty()) return;
  std::vector<Eigen::Vector3d> corners;
  for (int i = 0; i < 8; ++i) {
    corners.push_back(bounds.corner(static_cast<Eigen::AlignedBox3d::CornerType>(i)));
  }
  FitToPoints(corners, aspect, margin);
}

void Camera::FitToPoints(const std::vector<Eigen::Vector3d>& corners, double aspect,
                         double margin) {
  if (corners.empty() || !(aspect > 0.0)) return;
  margin = std::max(margin, 1.0);
  Eigen::AlignedBox3d bounds;
  for (const Eigen::Vector3d& p : corners) bounds.extend(p);
  const Eigen::Vector3d right = Right(), up = Up(), dir = Direction();
  const double tan_v = std::tan(vertical_fov / 2.0) / margin;
  const double tan_h = tan_v * aspect;
  target = bounds.center();
  // A minimal size keeps a degenerate box (a single point) viewable.
  const double floor_distance = 0.05 / std::tan(vertical_fov / 2.0);
  if (orthographic) {
    double half_height = 0.0, depth = 0.0;
    for (const Eigen::Vector3d& c : corners) {
      const Eigen::Vector3d d = c - target;
      half_height = std::max({half_height, std::abs(d.dot(up)), std::abs(d.dot(right)) / aspect});
      depth = std::max(depth, d.dot(dir));
    }
    distance = std::max({half_height / tan_v, depth * 2.0 + 0.01, floor_distance});
    return;
  }
  // Perspective: the distance at which every corner lies inside the frustum,
  // then re-centre on the projected extent (perspective shifts it) and repeat.
  auto fit_distance = [&] {
    double needed = 0.0;
    for (const Eigen::Vector3d& c : corners) {
      const Eigen::Vector3d d = c - target;
      const double z = d.dot(dir);
      needed =
          std::max({needed, z + std::abs(d.dot(right)) / tan_h, z + std::abs(d.dot(up)) / tan_v});
    }
    distance = std::max(needed, floor_distance);
  };
  for (int iteration = 0; iteration < 4; ++iteration) {
    fit_distance();
    double min_x = 1e300, max_x = -1e300, min_y = 1e300, max_y = -1e300;
    for (const Eigen::Vector3d& c : corners) {
      const Eigen::Vector3d d = c - target;
      const double depth = distance - d.dot(dir);
      const double x = d.dot(right) / depth, y = d.dot(up) / depth;
      min_x = std::min(min_x, x);
      max_x = std::max(max_x, x);
      min_y = std::min(min_y, y);
      max_y = std::max(max_y, y);
    }
    target += distance * (0.5 * (min_x + max_x) * right + 0.5 * (min_y + max_y) * up);
  }
  fit_distance();
}

Eigen::Matrix4d Camera::ViewMatrix() const {
  const Eigen::Vector3d r = Right(), u = Up(), d = Direction(), eye = Eye();
  Eigen::Matrix4d view = Eigen::Matrix4d::Identity();
  view.block<1, 3>(0, 0) = r.transpose();
  view.block<1, 3>(1, 0) = u.transpose();
  view.block<1, 3>(2, 0) = d.transpose();
  view(0, 3) = -r.dot(eye);
  view(1, 3) = -u.dot(eye);
  view(2, 3) = -d.dot(eye);
  return view;
}

Eigen::Matrix4d Camera::ProjectionMatrix(double aspect, double near, double far) const {
  Eigen::Matrix4d p = Eigen::Matrix4d::Zero();
  const double t = std::tan(vertical_fov / 2.0);
  if (orthographic) {
    const double half_h = distance * t, half_w = half_h * aspect;
    p(0, 0) = 1.0 / half_w;
    p(1, 1) = 1.0 / half_h;
    p(2, 2) = -2.0 / (far - near);
    p(2, 3) = -(far + near) / (far - near);
    p(3, 3) = 1.0;
    return p;
  }
  p(0, 0) = 1.0 / (t * aspect);
  p(1, 1) = 1.0 / t;
  p(2, 2) = -(far + near) / (far - near);
  p(2, 3) = -2.0 * far * near / (far - near);
  p(3, 2) = -1.0;
  return p;
}

}  // namespace cairn::render
