#pragma once

#include <Eigen/Geometry>
#include <memory>
#include <string>
#include <vector>

#include "engine/geometry/triangle_mesh.h"

namespace cairn::render {

/// What the renderer draws: a plain description, independent of where the
/// meshes came from (a plan, a library, a live physics world, a test). All
/// positions are in the world frame, metres, z up. Colours are linear RGB in
/// 0..1 unless a field says otherwise.
///
/// A Scene holds meshes by shared pointer: the renderer caches GPU buffers per
/// mesh object, so reusing the same TriangleMesh across frames (and across
/// several SceneMesh entries) uploads it once. A mesh must not be modified
/// while a Renderer has it cached; make a new one instead.
struct SceneMesh {
  std::shared_ptr<const geometry::TriangleMesh> mesh;
  /// Pose of the mesh's own frame in the world.
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  Eigen::Vector3f color{0.62f, 0.58f, 0.52f};
  /// Use the mesh's per-vertex colours (a scan's) instead of `color`, when it has them.
  bool use_vertex_colors = true;
  /// Drawn as a transparent ghost (e.g. a target pose beside the measured one);
  /// ghosts cast no shadow.
  bool ghost = false;
  /// Drawn with a selection outline and a slight tint.
  bool selected = false;
  /// Adds a subtle procedural mottling to flat colours so stones read as stone.
  bool stone_texture = true;
};

/// A closed planar polygon drawn as a translucent fill and an outline (e.g. a
/// support polygon). Points in order around the boundary; at least 3.
struct OverlayPolygon {
  std::vector<Eigen::Vector3d> points;
  Eigen::Vector3f color{0.10f, 0.45f, 0.95f};
  float fill_opacity = 0.35f;  ///< 0 draws the outline only
  float line_width_px = 2.5f;
};

/// How a point marker looks.
enum class MarkerStyle {
  kDot,           ///< filled disc with a dark rim
  kCenterOfMass,  ///< the engineering CoM symbol: quartered black/white disc
  kRing,          ///< hollow ring
};

/// A point drawn as a screen-space disc of constant pixel size.
struct OverlayMarker {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Vector3f color{0.95f, 0.30f, 0.10f};
  float radius_px = 5.0f;
  MarkerStyle style = MarkerStyle::kDot;
};

/// A straight line segment of constant pixel width, optionally dashed or
/// ending in an arrow head at `b` (e.g. contact normals).
struct OverlaySegment {
  Eigen::Vector3d a = Eigen::Vector3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  Eigen::Vector3f color{0.1f, 0.1f, 0.1f};
  float width_px = 2.0f;
  bool arrow = false;
  bool dashed = false;
};

/// Text drawn over the picture. Either anchored to a world point (projected,
/// hidden when behind the camera) or placed in pixels from the viewport's top
/// left corner.
struct OverlayLabel {
  std::string text;  ///< printable ASCII; other bytes are drawn as '?'
  bool anchored_in_world = true;
  Eigen::Vector3d world = Eigen::Vector3d::Zero();
  Eigen::Vector2f screen_px = Eigen::Vector2f::Zero();  ///< top left of the text box
  float size_px = 14.0f;
  /// Text colour, sRGB 0..1 (text is composited after the sRGB conversion).
  Eigen::Vector3f color{0.08f, 0.08f, 0.09f};
  bool bold = false;
  bool background = true;  ///< a translucent light box behind the text
  /// For world anchors: centre the text horizontally on the anchor.
  bool centered = true;
};

struct Scene {
  std::vector<SceneMesh> meshes;
  std::vector<OverlayPolygon> polygons;
  std::vector<OverlayMarker> markers;
  std::vector<OverlaySegment> segments;
  std::vector<OverlayLabel> labels;

  /// World-space bounds of all posed meshes and 3-D overlays (labels excluded);
  /// empty when the scene has none.
  Eigen::AlignedBox3d Bounds() const;
  /// Points to frame the scene by (Camera::FitToPoints): the posed mesh
  /// vertices (evenly thinned to at most about `max_points`) and the 3-D
  /// overlay points.
  std::vector<Eigen::Vector3d> FramingPoints(size_t max_points = 50000) const;
  /// World-space bounds of the posed meshes only.
  Eigen::AlignedBox3d MeshBounds() const;
};

}  // namespace cairn::render
