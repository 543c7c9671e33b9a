#include "ui/render/scene.h"

#include <algorithm>

namespace cairn::render {

Eigen::AlignedBox3d Scene::MeshBounds() const {
  Eigen::AlignedBox3d box;
  for (const SceneMesh& item : meshes) {
    if (!item.mesh) continue;
    for (const Eigen::Vector3d& v : item.mesh->vertices) box.extend(item.pose * v);
  }
  return box;
}

std::vector<Eigen::Vector3d> Scene::FramingPoints(size_t max_points) const {
  size_t total = 0;
  for (const SceneMesh& item : meshes) total += item.mesh ? item.mesh->vertices.size() : 0;
  const size_t stride = std::max<size_t>(1, total / std::max<size_t>(max_points, 1));
  std::vector<Eigen::Vector3d> points;
  for (const SceneMesh& item : meshes) {
    if (!item.mesh) continue;
    const auto& vertices = item.mesh->vertices;
    for (size_t i = 0; i < vertices.size(); i += stride) points.push_back(item.pose * vertices[i]);
  }
  for (const OverlayPolygon& polygon : polygons) {
    points.insert(points.end(), polygon.points.begin(), polygon.points.end());
  }
  for (const OverlayMarker& marker : markers) points.push_back(marker.position);
  for (const OverlaySegment& segment : segments) {
    points.push_back(segment.a);
    points.push_back(segment.b);
  }
  return points;
}

Eigen::AlignedBox3d Scene::Bounds() const {
  Eigen::AlignedBox3d box = MeshBounds();
  for (const OverlayPolygon& polygon : polygons) {
    for (const Eigen::Vector3d& p : polygon.points) box.extend(p);
  }
  for (const OverlayMarker& marker : markers) box.extend(marker.position);
  for (const OverlaySegment& segment : segments) {
    box.extend(segment.a);
    box.extend(segment.b);
  }
  return box;
}

}  // namespace cairn::render
