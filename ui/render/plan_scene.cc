#include "ui/render/plan_scene.h"

#include <cmath>
#include <map>
#include <memory>
#include <sstream>

#include "engine/core/error.h"

namespace cairn::render {

PlanOverlays ParsePlanOverlays(const std::string& list) {
  PlanOverlays overlays;
  std::stringstream stream(list);
  std::string item;
  while (std::getline(stream, item, ',')) {
    while (!item.empty() && item.front() == ' ') item.erase(item.begin());
    while (!item.empty() && item.back() == ' ') item.pop_back();
    if (item.empty() || item == "none") continue;
    if (item == "support") {
      overlays.support = true;
    } else if (item == "com") {
      overlays.com = true;
    } else if (item == "contacts") {
      overlays.contacts = true;
    } else if (item == "labels") {
      overlays.labels = true;
    } else if (item == "all") {
      overlays = {true, true, true, true};
    } else {
      throw InputError("overlay '" + item +
                       "' is not one of support, com, contacts, labels, all, none");
    }
  }
  return overlays;
}

Scene MakePlanScene(const planning::Plan& plan, const stones::StoneLibrary& library,
                    const PlanOverlays& overlays) {
  Scene scene;
  // Share one mesh per stone id: a stone used twice uploads once.
  std::map<std::string, std::shared_ptr<const geometry::TriangleMesh>> meshes;
  const Eigen::Vector3f support_color(0.10f, 0.42f, 0.95f);
  const Eigen::Vector3f contact_color(0.98f, 0.52f, 0.04f);
  for (const planning::Placement& placement : plan.placements) {
    const stones::Stone& stone = library.Get(placement.stone_id);
    if (stone.mesh.empty()) {
      throw InputError("stone '" + stone.id + "' of the plan has no mesh in the library (" +
                       (stone.refusal.empty() ? "empty" : stone.refusal) + ")");
    }
    auto& mesh = meshes[stone.id];
    if (!mesh) mesh = std::make_shared<geometry::TriangleMesh>(stone.mesh);
    SceneMesh item;
    item.mesh = mesh;
    item.pose = placement.pose;
    item.color = stones::DisplayColor(stone);
    scene.meshes.push_back(item);

    const geometry::SupportPolygon& support = placement.support;
    const bool has_polygon = support.points.size() >= 3 && support.area > 0;
    if (overlays.support && has_polygon) {
      OverlayPolygon polygon;
      polygon.points = support.points;
      polygon.color = support_color;
      polygon.fill_opacity = 0.38f;
      scene.polygons.push_back(polygon);
    }
    if (overlays.contacts) {
      const double arrow = 0.018;
      for (const Eigen::Vector3d& p : support.points) {
        OverlayMarker contact;
        contact.position = p;
        contact.color = contact_color;
        contact.radius_px = 3.5f;
        scene.markers.push_back(contact);
        OverlaySegment normal;
        normal.a = p;
        normal.b = p + support.normal.normalized() * arrow;
        normal.color = contact_color;
        normal.width_px = 1.6f;
        normal.arrow = true;
        scene.segments.push_back(normal);
      }
    }
    if (overlays.com) {
      const Eigen::Vector3d com = placement.center_of_mass;
      OverlayMarker marker;
      marker.position = com;
      marker.style = MarkerStyle::kCenterOfMass;
      marker.radius_px = 6.5f;
      scene.markers.push_back(marker);
      // Drop the CoM along gravity onto the support plane.
      const Eigen::Vector3d n = support.normal.normalized();
      if (has_polygon && std::abs(n.z()) > 1e-3) {
        const double s = n.dot(com - support.centroid) / n.z();
        const Eigen::Vector3d foot = com - Eigen::Vector3d(0, 0, s);
        OverlaySegment drop;
        drop.a = com;
        drop.b = foot;
        drop.dashed = true;
        drop.width_px = 1.6f;
        drop.color = {0.05f, 0.05f, 0.05f};
        scene.segments.push_back(drop);
        OverlayMarker at;
        at.position = foot;
        at.style = MarkerStyle::kRing;
        at.radius_px = 6.0f;
        at.color = support.ContainsProjection(com, Eigen::Vector3d(0, 0, -1))
                       ? Eigen::Vector3f(0.05f, 0.65f, 0.15f)
                       : Eigen::Vector3f(0.90f, 0.08f, 0.05f);
        scene.markers.push_back(at);
      }
    }
    if (overlays.labels) {
      Eigen::AlignedBox3d box;
      for (const Eigen::Vector3d& v : stone.mesh.vertices) box.extend(placement.pose * v);
      OverlayLabel label;
      label.text = std::to_string(placement.step + 1) + "  " + stone.id;
      label.world = Eigen::Vector3d(box.center().x(), box.center().y(), box.max().z());
      label.size_px = 13.0f;
      scene.labels.push_back(label);
    }
  }
  return scene;
}

}  // namespace cairn::render
