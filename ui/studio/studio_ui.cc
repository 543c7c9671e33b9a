#include "ui/studio/studio_ui.h"

#include <GL/gl.h>
#include <GL/glext.h>
#include <GLFW/glfw3.h>
#include <imgui.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>

#include "engine/core/atomic_file.h"
#include "engine/core/error.h"
#include "engine/core/text.h"
#include "engine/geometry/convex_hull.h"
#include "engine/geometry/mesh_io.h"
#include "engine/robot/arm_geometry.h"
#include "engine/robot/gripper.h"
#include "ui/render/framebuffer.h"
#include "ui/render/image.h"

namespace cairn::studio {

namespace fs = std::filesystem;
using planning::Placement;
using planning::PlacementStatus;

namespace {

// Every input of one render, as bytes: two frames with equal keys draw the
// same picture. Meshes are immutable and shared, so their address stands for
// their content.
template <typename T>
void AppendBytes(std::string& key, const T& value) {
  key.append(reinterpret_cast<const char*>(&value), sizeof value);
}
void AppendVector(std::string& key, const Eigen::Vector3d& v) {
  for (int i = 0; i < 3; ++i) AppendBytes(key, v[i]);
}
void AppendColor(std::string& key, const Eigen::Vector3f& c) {
  for (int i = 0; i < 3; ++i) AppendBytes(key, c[i]);
}
std::string ViewKey(const render::Scene& scene, const render::Camera& camera,
                    const render::Viewport& viewport, const render::RenderOptions& o) {
  std::string key;
  key.reserve(256 + 160 * scene.meshes.size());
  for (const render::SceneMesh& m : scene.meshes) {
    AppendBytes(key, m.mesh.get());
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) AppendBytes(key, m.pose.matrix()(r, c));
    AppendColor(key, m.color);
    key.push_back(static_cast<char>(m.use_vertex_colors | m.ghost << 1 | m.selected << 2 |
                                    m.stone_texture << 3));
  }
  key.push_back('|');
  for (const render::OverlayPolygon& p : scene.polygons) {
    for (const auto& q : p.points) AppendVector(key, q);
    AppendColor(key, p.color);
    AppendBytes(key, p.fill_opacity);
    AppendBytes(key, p.line_width_px);
    key.push_back(';');
  }
  key.push_back('|');
  for (const render::OverlayMarker& m : scene.markers) {
    AppendVector(key, m.position);
    AppendColor(key, m.color);
    AppendBytes(key, m.radius_px);
    AppendBytes(key, m.style);
  }
  key.push_back('|');
  for (const render::OverlaySegment& g : scene.segments) {
    AppendVector(key, g.a);
    AppendVector(key, g.b);
    AppendColor(key, g.color);
    AppendBytes(key, g.width_px);
    key.push_back(static_cast<char>(g.arrow | g.dashed << 1));
  }
  key.push_back('|');
  for (const render::OverlayLabel& l : scene.labels) {
    key += l.text;
    key.push_back('\0');
    AppendVector(key, l.world);
    AppendBytes(key, l.screen_px.x());
    AppendBytes(key, l.screen_px.y());
    AppendBytes(key, l.size_px);
    AppendColor(key, l.color);
    key.push_back(
        static_cast<char>(l.anchored_in_world | l.bold << 1 | l.background << 2 | l.centered << 3));
  }
  key.push_back('|');
  AppendVector(key, camera.target);
  AppendBytes(key, camera.distance);
  AppendBytes(key, camera.yaw);
  AppendBytes(key, camera.pitch);
  AppendBytes(key, camera.vertical_fov);
  AppendBytes(key, camera.orthographic);
  AppendBytes(key, viewport.x);
  AppendBytes(key, viewport.y);
  AppendBytes(key, viewport.width);
  AppendBytes(key, viewport.height);
  key.push_back(static_cast<char>(o.ground | o.grid << 1 | o.axes << 2 | o.shadows << 3));
  AppendBytes(key, o.msaa_samples);
  AppendBytes(key, o.shadow_map_size);
  AppendBytes(key, o.grid_spacing);
  AppendBytes(key, o.hidden_overlay_opacity);
  AppendBytes(key, o.exposure);
  AppendColor(key, o.background_top);
  AppendColor(key, o.background_horizon);
  AppendColor(key, o.ground_color);
  AppendColor(key, o.selection_color);
  return key;
}

constexpr double kPi = 3.14159265358979323846;

// The visible part of an ImGui label ("Plan tower (3)###plan" -> "Plan tower (3)").
std::string VisibleLabel(const char* label) {
  std::string text = label;
  const size_t hashes = text.find("##");
  return hashes == std::string::npos ? text : text.substr(0, hashes);
}

ImVec4 StatusColor(PlacementStatus status) {
  switch (status) {
    case PlacementStatus::kProposed:
      return ImVec4(0.55f, 0.75f, 1.0f, 1.0f);
    case PlacementStatus::kAccepted:
      return ImVec4(0.55f, 0.9f, 0.55f, 1.0f);
    case PlacementStatus::kLocked:
      return ImVec4(1.0f, 0.8f, 0.35f, 1.0f);
    case PlacementStatus::kExecuted:
      return ImVec4(0.8f, 0.8f, 0.8f, 1.0f);
    case PlacementStatus::kFailed:
      return ImVec4(1.0f, 0.4f, 0.4f, 1.0f);
  }
  return ImVec4(1, 1, 1, 1);
}

Eigen::Vector3d Extents(const geometry::TriangleMesh& mesh) {
  if (mesh.vertices.empty()) return Eigen::Vector3d::Zero();
  Eigen::AlignedBox3d box;
  for (const Eigen::Vector3d& v : mesh.vertices) box.extend(v);
  return box.sizes();
}

// Ray-triangle intersection (Möller–Trumbore); the distance along the ray or -1.
double RayTriangle(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                   const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d e1 = b - a, e2 = c - a;
  const Eigen::Vector3d p = direction.cross(e2);
  const double det = e1.dot(p);
  if (std::abs(det) < 1e-14) return -1;
  const double inv = 1.0 / det;
  const Eigen::Vector3d s = origin - a;
  const double u = s.dot(p) * inv;
  if (u < 0 || u > 1) return -1;
  const Eigen::Vector3d q = s.cross(e1);
  const double v = direction.dot(q) * inv;
  if (v < 0 || u + v > 1) return -1;
  const double t = e2.dot(q) * inv;
  return t > 0 ? t : -1;
}

// Roll, pitch, yaw (about x, then y, then z; degrees) of a rotation.
Eigen::Vector3d RollPitchYawDegrees(const Eigen::Matrix3d& rotation) {
  const Eigen::Vector3d zyx = rotation.eulerAngles(2, 1, 0);
  return Eigen::Vector3d(zyx[2], zyx[1], zyx[0]) * 180.0 / kPi;
}

Eigen::Matrix3d RotationFromRollPitchYawDegrees(const Eigen::Vector3d& rpy) {
  const Eigen::Vector3d r = rpy * kPi / 180.0;
  return (Eigen::AngleAxisd(r[2], Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(r[1], Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(r[0], Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

// Saves and restores the draw framebuffer and viewport around offscreen work.
struct FramebufferBindingGuard {
  GLint framebuffer = 0;
  GLint viewport[4] = {0, 0, 0, 0};
  FramebufferBindingGuard() {
    glGetIntegerv(GL_DRAW_FRAMEBUFFER_BINDING, &framebuffer);
    glGetIntegerv(GL_VIEWPORT, viewport);
  }
  ~FramebufferBindingGuard() {
    glBindFramebuffer(GL_FRAMEBUFFER, static_cast<GLuint>(framebuffer));
    glViewport(viewport[0], viewport[1], viewport[2], viewport[3]);
  }
};

void Tooltip(const char* text) {
  if (ImGui::IsItemHovered(ImGuiHoveredFlags_AllowWhenDisabled)) ImGui::SetTooltip("%s", text);
}

}  // namespace

StudioUi::StudioUi(session::Session& state)
    : state_(state), renderer_(std::make_unique<render::Renderer>()) {
  const project::ProjectCamera& c = state_.project().camera;
  camera.target = c.target;
  camera.distance = c.distance;
  camera.yaw = c.yaw;
  camera.pitch = c.pitch;
  render_options.shadow_map_size = 1024;
}

StudioUi::~StudioUi() {
  ReleaseLibraryCaches();
  ReleaseViewCache();
}

void StudioUi::SetDraftRendering(bool draft) {
  render_options.shadows = !draft;
  render_options.msaa_samples = draft ? 1 : 4;
}

void StudioUi::ReleaseLibraryCaches() {
  for (auto& [id, texture] : thumbnails_) {
    GLuint name = texture;
    glDeleteTextures(1, &name);
  }
  thumbnails_.clear();
  meshes_.clear();
  collision_meshes_.clear();
}

bool StudioUi::Button(const char* label, bool enabled, const char* disabled_reason) {
  if (!enabled) ImGui::BeginDisabled();
  bool pressed = ImGui::Button(label);
  if (!enabled) {
    ImGui::EndDisabled();
    if (disabled_reason) Tooltip(disabled_reason);
    return false;
  }
  if (!automation.pending_press.empty() && !automation.press_consumed &&
      VisibleLabel(label) == automation.pending_press) {
    automation.press_consumed = true;
    pressed = true;
  }
  return pressed;
}

bool StudioUi::TextField(const char* label, char* buffer, size_t size) {
  std::string key = label;  // "##library path" is found as "library path"
  key.erase(std::remove(key.begin(), key.end(), '#'), key.end());
  auto pending = automation.pending_text.find(key);
  if (pending != automation.pending_text.end()) {
    std::snprintf(buffer, size, "%s", pending->second.c_str());
    automation.pending_text.erase(pending);
  }
  return ImGui::InputText(label, buffer, size, ImGuiInputTextFlags_EnterReturnsTrue);
}

std::shared_ptr<const geometry::TriangleMesh> StudioUi::MeshOf(const stones::Stone& stone) {
  auto& mesh = meshes_[stone.id];
  if (!mesh) mesh = std::make_shared<geometry::TriangleMesh>(stone.mesh);
  return mesh;
}

std::shared_ptr<const geometry::TriangleMesh> StudioUi::SolidMeshOf(const robot::Solid& solid) {
  char key[96];
  std::snprintf(key, sizeof key, "%d %.6f %.6f %.6f %.6f %.6f", static_cast<int>(solid.kind),
                solid.box_size.x(), solid.box_size.y(), solid.box_size.z(), solid.radius,
                solid.length);
  auto& mesh = solid_meshes_[key];
  if (mesh) return mesh;
  switch (solid.kind) {
    case robot::Solid::Kind::kBox:
      mesh = std::make_shared<geometry::TriangleMesh>(geometry::MakeBox(solid.box_size));
      break;
    case robot::Solid::Kind::kCapsule: {
      // The hull of its two end spheres, sampled on rings: the capsule itself.
      std::vector<Eigen::Vector3d> points;
      constexpr int kRings = 8, kSegments = 20;
      for (double end : {-0.5 * solid.length, 0.5 * solid.length}) {
        for (int r = 0; r <= kRings; ++r) {
          const double polar = M_PI * r / kRings;
          for (int k = 0; k < kSegments; ++k) {
            const double azimuth = 2 * M_PI * k / kSegments;
            points.emplace_back(solid.radius * std::sin(polar) * std::cos(azimuth),
                                solid.radius * std::sin(polar) * std::sin(azimuth),
                                end + solid.radius * std::cos(polar));
          }
        }
      }
      mesh = std::make_shared<geometry::TriangleMesh>(geometry::ComputeConvexHull(points));
      break;
    }
    case robot::Solid::Kind::kConvex:
      mesh = std::make_shared<geometry::TriangleMesh>(geometry::ComputeConvexHull(solid.points));
      break;
  }
  return mesh;
}

void StudioUi::AddRobotCell(const session::ExecutionView& execution,
                            const Eigen::Isometry3d& beside, render::Scene& scene) {
  const robot::Cell& cell = *execution.cell;
  // The stones still in the tray (and the one in the gripper), where they really are.
  for (size_t i = 0; i < execution.cell_ids.size(); ++i) {
    if (std::find(execution.stack.begin(), execution.stack.end(), static_cast<int>(i)) !=
        execution.stack.end())
      continue;
    const stones::Stone* stone = state_.FindStone(execution.cell_ids[i]);
    if (!stone) continue;
    render::SceneMesh mesh;
    mesh.mesh = MeshOf(*stone);
    mesh.pose = beside * execution.cell_poses[i];
    mesh.color = stones::DisplayColor(*stone);
    scene.meshes.push_back(mesh);
  }
  // The arm's links (UR grey-blue), the gripper (dark), as their collision solids.
  robot::ToolGeometry tool;
  tool.tool = robot::GripperSolids(cell.gripper, execution.gripper_opening);
  const std::vector<robot::PlacedSolid> solids =
      robot::ArmSolids(cell.model, cell.mount, execution.arm_joints, tool);
  const size_t links = solids.size() - tool.tool.size();
  for (size_t i = 0; i < solids.size(); ++i) {
    render::SceneMesh mesh;
    mesh.mesh = SolidMeshOf(solids[i].solid);
    mesh.pose = beside * solids[i].pose;
    mesh.color =
        i < links ? Eigen::Vector3f(0.62f, 0.68f, 0.76f) : Eigen::Vector3f(0.2f, 0.2f, 0.22f);
    mesh.use_vertex_colors = false;
    mesh.stone_texture = false;
    scene.meshes.push_back(mesh);
  }
  // The TCP's path through its last motion.
  for (size_t i = 1; i < execution.arm_path.size(); ++i) {
    render::OverlaySegment segment;
    segment.a = beside * execution.arm_path[i - 1];
    segment.b = beside * execution.arm_path[i];
    segment.color = Eigen::Vector3f(0.95f, 0.55f, 0.1f);
    segment.width_px = 2.5f;
    scene.segments.push_back(segment);
  }
  if (!execution.arm_path.empty()) {
    render::OverlayLabel label;
    label.world = beside * execution.arm_path.back() + Eigen::Vector3d(0, 0, 0.05);
    label.text = "arm path";
    scene.labels.push_back(label);
  }
}

std::shared_ptr<const geometry::TriangleMesh> StudioUi::CollisionMeshOf(
    const stones::Stone& stone) {
  auto& mesh = collision_meshes_[stone.id];
  if (!mesh) {
    auto merged = std::make_shared<geometry::TriangleMesh>();
    for (const stones::ConvexPart& part : stone.collision_parts) {
      try {
        const geometry::TriangleMesh hull = geometry::ComputeConvexHull(part.points);
        const int offset = static_cast<int>(merged->vertices.size());
        merged->vertices.insert(merged->vertices.end(), hull.vertices.begin(), hull.vertices.end());
        for (const Eigen::Vector3i& f : hull.faces) {
          merged->faces.push_back(f + Eigen::Vector3i::Constant(offset));
        }
      } catch (const std::exception&) {
        // A degenerate part has no hull to show; the rest still draws.
      }
    }
    mesh = merged;
  }
  return mesh;
}

unsigned StudioUi::ThumbnailOf(const stones::Stone& stone, int* budget) {
  auto it = thumbnails_.find(stone.id);
  if (it != thumbnails_.end()) return it->second;
  if (*budget <= 0 || stone.mesh.vertices.empty()) return 0;
  --*budget;
  constexpr int kSize = 96;
  render::Image image;
  {
    FramebufferBindingGuard guard;
    render::Framebuffer target(kSize, kSize, 1);
    target.Bind();
    render::Scene scene;
    render::SceneMesh mesh;
    mesh.mesh = MeshOf(stone);
    mesh.color = stones::DisplayColor(stone);
    scene.meshes.push_back(mesh);
    render::Camera view;
    view.FitToBounds(scene.MeshBounds(), 1.0, 1.05);
    render::RenderOptions options;
    options.grid = false;
    options.axes = false;
    options.shadows = false;
    options.msaa_samples = 1;
    options.ground = false;
    renderer_->Render(scene, view, render::Viewport{0, 0, kSize, kSize}, options);
    image = target.Read();
  }
  GLuint texture = 0;
  glGenTextures(1, &texture);
  glBindTexture(GL_TEXTURE_2D, texture);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA, image.width, image.height, 0, GL_RGBA, GL_UNSIGNED_BYTE,
               image.rgba.data());
  thumbnails_[stone.id] = texture;
  return texture;
}

// ---------------------------------------------------------------- frame

void StudioUi::DrawPanels() {
  if (state_.library() != cached_library_) {
    ReleaseLibraryCaches();
    cached_library_ = state_.library();
  }
  // Overrides change a stone's physics, not its look; meshes stay cached.
  HandleShortcuts();
  Layout();
  DrawToolbar();
  DrawLibrary();
  DrawViewport();
  // Keep a growing design in view until the designer moves the camera.
  if (state_.placements().empty()) camera_moved_by_user_ = false;
  if (state_.placements().size() > last_placement_count_ && !camera_moved_by_user_) FrameDesign();
  last_placement_count_ = state_.placements().size();
  // An execution's as-built stack beside the design: keep both in view.
  const session::ExecutionView& execution = state_.execution().view();
  const int as_built = execution.active ? static_cast<int>(execution.stack.size()) + 1 : 0;
  if (as_built != last_as_built_count_ && !camera_moved_by_user_) FrameDesign();
  last_as_built_count_ = as_built;
  DrawStack();
  DrawInspector();
  DrawSimulation();
  DrawCostPlot();
  DrawLog();
  if (show_help_) DrawHelp();
  project::ProjectCamera saved;
  saved.target = camera.target;
  saved.distance = camera.distance;
  saved.yaw = camera.yaw;
  saved.pitch = camera.pitch;
  state_.SetCamera(saved);
}

namespace {
ImGuiCond layout_condition = ImGuiCond_FirstUseEver;
void PlacePanel(float x, float y, float w, float h) {
  ImGui::SetNextWindowPos(ImVec2(x, y), layout_condition);
  ImGui::SetNextWindowSize(ImVec2(w, h), layout_condition);
}
}  // namespace

void StudioUi::Layout() {
  const ImVec2 display = ImGui::GetIO().DisplaySize;
  layout_condition = (display.x != last_display_width_ || display.y != last_display_height_)
                         ? ImGuiCond_Always
                         : ImGuiCond_FirstUseEver;
  last_display_width_ = display.x;
  last_display_height_ = display.y;
}

void StudioUi::DrawToolbar() {
  const ImVec2 display = ImGui::GetIO().DisplaySize;
  PlacePanel(0, 0, display.x, 58);
  ImGui::Begin("Cairn Studio", nullptr,
               ImGuiWindowFlags_NoCollapse | ImGuiWindowFlags_NoScrollbar |
                   ImGuiWindowFlags_NoTitleBar | ImGuiWindowFlags_NoResize);
  ImGui::SetNextItemWidth(220);
  TextField("Project", project_path_, sizeof(project_path_));
  ImGui::SameLine();
  bool open_requested = Button("Open");
  ImGui::SameLine();
  if (Button("Save")) state_.Save(project_path_);
  ImGui::SameLine();
  if (ImGui::BeginCombo("##recent", "Recent", ImGuiComboFlags_NoPreview)) {
    if (state_.recent_files().entries().empty()) ImGui::TextDisabled("no recent projects");
    for (const fs::path& file : state_.recent_files().entries()) {
      if (ImGui::Selectable(file.string().c_str())) {
        std::snprintf(project_path_, sizeof(project_path_), "%s", file.string().c_str());
        open_requested = true;
      }
    }
    ImGui::EndCombo();
  }
  // Opening replaces the design: with unsaved changes, ask first.
  if (open_requested) {
    if (state_.dirty()) {
      ImGui::OpenPopup("Unsaved changes");
    } else {
      state_.Open(project_path_);
    }
  }
  if (ImGui::BeginPopupModal("Unsaved changes", nullptr, ImGuiWindowFlags_AlwaysAutoResize)) {
    ImGui::Text("The design has unsaved changes. Open %s and discard them?", project_path_);
    ImGui::TextDisabled("(the autosave keeps the last minute's state: %s)",
                        state_.autosave_path().string().c_str());
    if (Button("Discard and open")) {
      state_.Open(project_path_);
      ImGui::CloseCurrentPopup();
    }
    ImGui::SameLine();
    if (Button("Keep working")) ImGui::CloseCurrentPopup();
    ImGui::EndPopup();
  }
  ImGui::SameLine();
  ImGui::TextDisabled("|");
  ImGui::SameLine();
  ImGui::SetNextItemWidth(160);
  TextField("Export", export_path_, sizeof(export_path_));
  Tooltip(
      ".glb, .gltf or .obj: one named node per stone; .ply or .stl: one merged mesh; .png: a "
      "picture of the view");
  ImGui::SameLine();
  if (Button("Export stack", !state_.placements().empty(), "the design has no stones")) {
    const fs::path path = export_path_;
    if (path.extension() == ".png") {
      ExportPng(path, 1920, 1080);
    } else {
      state_.ExportStack(path);
    }
  }
  ImGui::SameLine();
  ImGui::TextDisabled("|");
  ImGui::SameLine();
  if (Button("Undo", state_.CanUndo(), "nothing to undo")) state_.Undo();
  if (state_.CanUndo()) Tooltip(("Ctrl+Z: " + state_.UndoLabel()).c_str());
  ImGui::SameLine();
  if (Button("Redo", state_.CanRedo(), "nothing to redo")) state_.Redo();
  if (state_.CanRedo()) Tooltip(("Ctrl+Y: " + state_.RedoLabel()).c_str());
  ImGui::SameLine();
  if (Button("Help (F1)")) show_help_ = !show_help_;

  // Status line.
  std::string status = state_.project_path().empty() ? std::string("untitled")
                                                     : state_.project_path().filename().string();
  if (state_.dirty()) status += " *";
  status += "   " + std::to_string(state_.placements().size()) + " placements";
  if (state_.library()) status += ", library " + std::to_string(state_.stones().size()) + " stones";
  ImGui::TextUnformatted(status.c_str());
  if (!deterministic) {
    ImGui::SameLine(ImGui::GetWindowWidth() - 150);
    ImGui::Text("frame %.1f ms", frame_ms);
  }
  ImGui::End();
}

void StudioUi::DrawLibrary() {
  const ImVec2 d = ImGui::GetIO().DisplaySize;
  const float top = 58, bottom = d.y * 0.30f;
  PlacePanel(0, top, d.x * 0.21f, d.y - top - bottom);
  ImGui::Begin("Stone library");
  ImGui::SetNextItemWidth(-90);
  const bool enter = TextField("##library path", library_path_, sizeof(library_path_));
  Tooltip(
      "a library folder (manifest.json) or a folder of mesh files (.obj .ply .stl .gltf .glb .off, "
      "in cm)");
  ImGui::SameLine();
  if (Button("Load library") || enter) state_.LoadLibrary(library_path_);

  ImGui::SetNextItemWidth(-90);
  TextField("##import files", import_files_, sizeof(import_files_));
  Tooltip("mesh files to add to the library, separated by ';' (in cm)");
  ImGui::SameLine();
  if (Button("Import files", import_files_[0] != 0,
             "type one or more mesh file paths, separated by ';'")) {
    std::vector<fs::path> files;
    std::string list = import_files_;
    for (size_t start = 0; start <= list.size();) {
      size_t end = list.find(';', start);
      if (end == std::string::npos) end = list.size();
      std::string item = list.substr(start, end - start);
      item.erase(0, item.find_first_not_of(' '));
      item.erase(item.find_last_not_of(' ') + 1);
      if (!item.empty()) files.emplace_back(item);
      start = end + 1;
    }
    if (state_.ImportFiles(files) > 0) import_files_[0] = 0;
  }
  if (!state_.library()) {
    ImGui::TextWrapped("No library loaded. Type a folder above and press Load library.");
    ImGui::End();
    return;
  }
  ImGui::SetNextItemWidth(110);
  ImGui::InputTextWithHint("##filter", "filter by id", filter_, sizeof(filter_));
  ImGui::SameLine();
  ImGui::SetNextItemWidth(-1);
  const char* sorts[] = {"sort: id", "sort: mass", "sort: size"};
  ImGui::Combo("##sort", &sort_column_, sorts, 3);

  std::vector<const stones::Stone*> shown;
  for (const stones::Stone& stone : state_.stones()) {
    if (filter_[0] && stone.id.find(filter_) == std::string::npos) continue;
    shown.push_back(&stone);
  }
  std::stable_sort(shown.begin(), shown.end(), [&](const stones::Stone* a, const stones::Stone* b) {
    if (sort_column_ == 1) return a->mass.mass > b->mass.mass;
    if (sort_column_ == 2) return Extents(a->mesh).maxCoeff() > Extents(b->mesh).maxCoeff();
    return a->id < b->id;
  });
  std::map<std::string, int> used;
  for (const Placement& p : state_.placements()) ++used[p.stone_id];

  int thumbnail_budget = 2;  // render at most two thumbnails a frame: loading never stalls
  if (ImGui::BeginTable("stones", 3, ImGuiTableFlags_RowBg | ImGuiTableFlags_ScrollY)) {
    ImGui::TableSetupColumn("", ImGuiTableColumnFlags_WidthFixed, 52);
    ImGui::TableSetupColumn("stone");
    ImGui::TableSetupColumn("", ImGuiTableColumnFlags_WidthFixed, 40);
    for (const stones::Stone* stone : shown) {
      ImGui::PushID(stone->id.c_str());
      ImGui::TableNextRow();
      ImGui::TableNextColumn();
      const unsigned texture = ThumbnailOf(*stone, &thumbnail_budget);
      if (texture) {
        ImGui::Image(reinterpret_cast<ImTextureID>(static_cast<intptr_t>(texture)), ImVec2(48, 48));
      } else {
        ImGui::Dummy(ImVec2(48, 48));
      }
      ImGui::TableNextColumn();
      const bool selected = state_.selected_stone == stone->id;
      if (ImGui::Selectable(stone->id.c_str(), selected)) state_.selected_stone = stone->id;
      if (stone->status == stones::StoneStatus::kRefused) {
        ImGui::TextColored(ImVec4(1, 0.4f, 0.4f, 1), "refused");
        Tooltip(stone->refusal.c_str());
      } else {
        const Eigen::Vector3d size = Extents(stone->mesh) * 100.0;
        ImGui::Text("%.0fx%.0fx%.0f cm  %.2f kg", size.x(), size.y(), size.z(), stone->mass.mass);
        if (!stone->warnings.empty()) {
          ImGui::SameLine();
          ImGui::TextColored(ImVec4(1, 0.75f, 0.3f, 1), "(!)");
          std::string all;
          for (const std::string& w : stone->warnings) all += w + "\n";
          Tooltip(all.c_str());
        }
        if (stone->estimate) {  // never scanned: its shape is a camera's estimate
          const Eigen::Vector3f c = stones::DisplayColor(*stone);
          ImGui::TextColored(ImVec4(c.x(), c.y(), c.z(), 1), "estimated");
          char what[320];
          std::snprintf(what, sizeof what,
                        "never scanned: its shape was estimated from %s (%s); volume %.0f-%.0f "
                        "cm3. The planner places it with a larger safety margin.",
                        stone->estimate->source.c_str(), stone->estimate->method.c_str(),
                        stone->estimate->volume_low * 1e6, stone->estimate->volume_high * 1e6);
          Tooltip(what);
        }
        if (used.count(stone->id)) ImGui::TextDisabled("in design");
      }
      ImGui::TableNextColumn();
      const bool usable = stone->status != stones::StoneStatus::kRefused && !used.count(stone->id);
      if (Button(("Add##" + stone->id).c_str(), usable,
                 "refused stones and stones already in the design cannot be added")) {
        // Beside the design, on the ground: the designer moves it from there.
        double x = 0.0;
        for (int i = 0; i < static_cast<int>(state_.placements().size()); ++i) {
          x = std::max(x, state_.DisplayPose(i).translation().x());
        }
        const Eigen::Vector3d size = Extents(stone->mesh);
        Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
        Eigen::AlignedBox3d box;
        for (const Eigen::Vector3d& v : stone->mesh.vertices) box.extend(v);
        pose.translation() = Eigen::Vector3d(state_.placements().empty() ? 0.0 : x + 0.25, 0.0,
                                             -box.min().z() + 0.0005);
        (void)size;
        state_.Place(stone->id, pose);
      }
      Tooltip("add this stone to the design by hand, on the ground beside it");
      ImGui::PopID();
    }
    ImGui::EndTable();
  }
  ImGui::End();
}

void StudioUi::DrawViewport() {
  const ImVec2 d = ImGui::GetIO().DisplaySize;
  const float top = 58, bottom = d.y * 0.30f;
  PlacePanel(d.x * 0.21f, top, d.x * 0.51f, d.y - top - bottom);
  ImGui::PushStyleVar(ImGuiStyleVar_WindowPadding, ImVec2(0, 0));
  ImGui::Begin("Viewport", nullptr,
               ImGuiWindowFlags_NoBackground | ImGuiWindowFlags_NoScrollbar |
                   ImGuiWindowFlags_NoScrollWithMouse | ImGuiWindowFlags_NoBringToFrontOnFocus);
  const ImVec2 origin = ImGui::GetCursorScreenPos();
  const ImVec2 size = ImGui::GetContentRegionAvail();
  viewport_x_ = origin.x;
  viewport_y_ = origin.y;
  viewport_width_ = std::max(1.0f, size.x);
  viewport_height_ = std::max(1.0f, size.y);
  ImGui::InvisibleButton("scene", ImVec2(viewport_width_, viewport_height_),
                         ImGuiButtonFlags_MouseButtonLeft | ImGuiButtonFlags_MouseButtonRight |
                             ImGuiButtonFlags_MouseButtonMiddle);
  ImGuiIO& io = ImGui::GetIO();
  const bool hovered = ImGui::IsItemHovered();
  const double mx = io.MousePos.x, my = io.MousePos.y;
  hovered_ = hovered && !dragging_stone_ ? PickPlacement(mx, my) : -1;

  const int selected = state_.selected();
  HandleGizmo(hovered);
  if (gizmo_hover_ != GizmoHandle::kNone || gizmo_active_ != GizmoHandle::kNone) hovered_ = -1;
  if (hovered && ImGui::IsMouseClicked(ImGuiMouseButton_Left) && io.KeyShift && selected >= 0 &&
      hovered_ == selected) {
    // Shift-drag moves the selected stone over the ground plane at its height.
    dragging_stone_ = true;
    drag_start_pose_ = state_.placements()[static_cast<size_t>(selected)].settled_pose;
    drag_offset_ = Eigen::Vector3d::Zero();
  }
  if (dragging_stone_) {
    if (ImGui::IsMouseDown(ImGuiMouseButton_Left)) {
      const ImVec2 delta = io.MouseDelta;
      const double metres_per_pixel =
          2.0 * camera.distance * std::tan(camera.vertical_fov / 2) / viewport_height_;
      Eigen::Vector3d right = camera.Right(), forward = -camera.Direction();
      right.z() = 0;
      forward.z() = 0;
      if (right.norm() > 1e-9) right.normalize();
      if (forward.norm() > 1e-9) forward.normalize();
      drag_offset_ += metres_per_pixel * (delta.x * right - delta.y * forward);
    } else {
      dragging_stone_ = false;
      if (drag_offset_.norm() > 0 && selected >= 0) state_.Translate(selected, drag_offset_);
    }
  } else if (ImGui::IsItemActive() && gizmo_active_ == GizmoHandle::kNone && !gizmo_released_) {
    const ImVec2 delta = io.MouseDelta;
    if (delta.x != 0 || delta.y != 0) camera_moved_by_user_ = true;
    if (ImGui::IsMouseDown(ImGuiMouseButton_Left)) {
      camera.Orbit(-delta.x * 0.008, delta.y * 0.008);
    } else if (ImGui::IsMouseDown(ImGuiMouseButton_Right) ||
               ImGui::IsMouseDown(ImGuiMouseButton_Middle)) {
      camera.Pan(delta.x, delta.y, static_cast<int>(viewport_height_));
    }
  }
  if (hovered && io.MouseWheel != 0) {
    camera.Zoom(std::pow(0.88, io.MouseWheel));
    camera_moved_by_user_ = true;
  }
  if (hovered && ImGui::IsMouseReleased(ImGuiMouseButton_Left) && !dragging_stone_ &&
      !gizmo_released_) {
    const ImVec2 drag = ImGui::GetMouseDragDelta(ImGuiMouseButton_Left, 0.0f);
    if (std::abs(drag.x) + std::abs(drag.y) < 3.0f) state_.Select(hovered_);
  }
  if (hovered_ >= 0) {
    const Placement& p = state_.placements()[static_cast<size_t>(hovered_)];
    const stones::Stone* stone = state_.FindStone(p.stone_id);
    ImGui::BeginTooltip();
    ImGui::Text("#%d %s  (%s)", hovered_, p.stone_id.c_str(), planning::ToString(p.status));
    if (stone) ImGui::Text("mass %.2f kg, friction %.2f", stone->mass.mass, stone->friction);
    ImGui::Text("cost %.3f, on %s", p.cost.total, p.supported_by.c_str());
    if (p.robust_trials > 0) {
      ImGui::Text("stayed in %d of %d placements with the robot's error", p.robust_passed,
                  p.robust_trials);
    }
    if (p.last_fit_trials > 0) {
      ImGui::Text("the last stone still fitted on %d of %d more such placements", p.last_fit_passed,
                  p.last_fit_trials);
    }
    const Eigen::Vector3d t = state_.DisplayPose(hovered_).translation() * 1000.0;
    ImGui::Text("at (%.0f, %.0f, %.0f) mm", t.x(), t.y(), t.z());
    ImGui::EndTooltip();
  }
  // Legend and state, drawn over the scene.
  DrawGizmo();
  ImDrawList* draw = ImGui::GetWindowDrawList();
  std::string caption =
      "drag: orbit  right-drag: pan  wheel: zoom  click: select  "
      "arrows/ring: move, turn  F: frame";
  draw->AddText(ImVec2(origin.x + 8, origin.y + viewport_height_ - 20), IM_COL32(30, 30, 35, 255),
                caption.c_str());
  if (state_.SimulationActive()) {
    char text[96];
    std::snprintf(text, sizeof(text), "simulation %s  t = %.2f s",
                  state_.simulation().playing ? "playing" : "paused", state_.simulation().time);
    draw->AddText(ImVec2(origin.x + 8, origin.y + 6), IM_COL32(20, 20, 25, 255), text);
  }
  ImGui::End();
  ImGui::PopStyleVar();
  framebuffer_scale_ = io.DisplayFramebufferScale.y > 0 ? io.DisplayFramebufferScale.y : 1.0f;
}

void StudioUi::MouseRay(double mouse_x, double mouse_y, Eigen::Vector3d* origin,
                        Eigen::Vector3d* direction) const {
  const double ndc_x = 2.0 * (mouse_x - viewport_x_) / viewport_width_ - 1.0;
  const double ndc_y = 1.0 - 2.0 * (mouse_y - viewport_y_) / viewport_height_;
  const double tangent = std::tan(camera.vertical_fov / 2);
  const double aspect = viewport_width_ / viewport_height_;
  *origin = camera.Eye();
  *direction = (-camera.Direction() + ndc_x * tangent * aspect * camera.Right() +
                ndc_y * tangent * camera.Up())
                   .normalized();
}

bool StudioUi::MouseAngleAbout(const Eigen::Vector3d& center, double mouse_x, double mouse_y,
                               double* angle) const {
  // Where the mouse ray meets the horizontal plane through `center` (exact
  // in any view but edge-on).
  Eigen::Vector3d origin, direction;
  MouseRay(mouse_x, mouse_y, &origin, &direction);
  if (std::abs(direction.z()) < 1e-9) return false;
  const Eigen::Vector3d on_plane =
      origin + (center.z() - origin.z()) / direction.z() * direction - center;
  *angle = std::atan2(on_plane.y(), on_plane.x());
  return true;
}

bool StudioUi::ToScreen(const Eigen::Vector3d& point, float* x, float* y) const {
  const Eigen::Vector3d d = point - camera.Eye();
  const double depth = d.dot(-camera.Direction());
  if (depth <= 1e-6 || viewport_height_ <= 1) return false;
  const double tangent = std::tan(camera.vertical_fov / 2);
  const double aspect = viewport_width_ / viewport_height_;
  const double ndc_x = d.dot(camera.Right()) / (depth * tangent * aspect);
  const double ndc_y = d.dot(camera.Up()) / (depth * tangent);
  *x = static_cast<float>(viewport_x_ + (ndc_x + 1.0) / 2.0 * viewport_width_);
  *y = static_cast<float>(viewport_y_ + (1.0 - ndc_y) / 2.0 * viewport_height_);
  return true;
}

int StudioUi::PickPlacement(double mouse_x, double mouse_y) const {
  if (viewport_width_ <= 1 || viewport_height_ <= 1) return -1;
  const double ndc_x = 2.0 * (mouse_x - viewport_x_) / viewport_width_ - 1.0;
  const double ndc_y = 1.0 - 2.0 * (mouse_y - viewport_y_) / viewport_height_;
  if (std::abs(ndc_x) > 1 || std::abs(ndc_y) > 1) return -1;
  Eigen::Vector3d origin, direction;
  MouseRay(mouse_x, mouse_y, &origin, &direction);
  int best = -1;
  double nearest = 1e30;
  for (int i = 0; i < static_cast<int>(state_.placements().size()); ++i) {
    const stones::Stone* stone =
        state_.FindStone(state_.placements()[static_cast<size_t>(i)].stone_id);
    if (!stone) continue;
    const Eigen::Isometry3d pose = state_.DisplayPose(i);
    // Quick reject with the bounding sphere.
    Eigen::AlignedBox3d box;
    for (const Eigen::Vector3d& v : stone->mesh.vertices) box.extend(v);
    const Eigen::Vector3d centre = pose * box.center();
    const double radius = box.sizes().norm() / 2;
    const Eigen::Vector3d to_centre = centre - origin;
    const double along = to_centre.dot(direction);
    if ((to_centre - along * direction).norm() > radius) continue;
    std::vector<Eigen::Vector3d> world(stone->mesh.vertices.size());
    for (size_t k = 0; k < world.size(); ++k) world[k] = pose * stone->mesh.vertices[k];
    for (const Eigen::Vector3i& f : stone->mesh.faces) {
      const double t =
          RayTriangle(origin, direction, world[static_cast<size_t>(f[0])],
                      world[static_cast<size_t>(f[1])], world[static_cast<size_t>(f[2])]);
      if (t > 0 && t < nearest) {
        nearest = t;
        best = i;
      }
    }
  }
  return best;
}

// ---------------------------------------------------------------- gizmo

struct StudioUi::Gizmo {
  bool shown = false;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();  ///< the stone's CoM, world
  double length = 0.0;                               ///< m, of each arrow
  ImVec2 center_px;
  ImVec2 tip_px[3];
  std::vector<ImVec2> ring_px;  ///< the ring, 48 points, angle k·2π/48 from +x
};

namespace {

constexpr int kRingPoints = 48;
constexpr float kGrabPixels = 7.0f;

float SegmentDistance(ImVec2 p, ImVec2 a, ImVec2 b) {
  const float dx = b.x - a.x, dy = b.y - a.y;
  const float length2 = dx * dx + dy * dy;
  float t = length2 > 0 ? ((p.x - a.x) * dx + (p.y - a.y) * dy) / length2 : 0.0f;
  t = std::clamp(t, 0.0f, 1.0f);
  const float ex = a.x + t * dx - p.x, ey = a.y + t * dy - p.y;
  return std::sqrt(ex * ex + ey * ey);
}

const ImU32 kAxisColors[3] = {IM_COL32(215, 50, 45, 255), IM_COL32(40, 160, 60, 255),
                              IM_COL32(40, 90, 215, 255)};

}  // namespace

Eigen::Isometry3d StudioUi::DragPreview(const Eigen::Isometry3d& pose) const {
  if (!dragging_stone_ && gizmo_active_ == GizmoHandle::kNone) return pose;
  Eigen::Isometry3d moved = pose;
  if (drag_yaw_ != 0.0 && state_.selected() >= 0) {
    const stones::Stone* stone =
        state_.FindStone(state_.placements()[static_cast<size_t>(state_.selected())].stone_id);
    const Eigen::Vector3d pivot =
        stone ? Eigen::Vector3d(pose * stone->mass.center_of_mass) : pose.translation();
    moved = Eigen::Translation3d(pivot) * Eigen::AngleAxisd(drag_yaw_, Eigen::Vector3d::UnitZ()) *
            Eigen::Translation3d(-pivot) * moved;
  }
  moved.pretranslate(drag_offset_);
  return moved;
}

StudioUi::Gizmo StudioUi::SelectedGizmo() const {
  Gizmo g;
  const int selected = state_.selected();
  if (selected < 0 || selected >= static_cast<int>(state_.placements().size()) ||
      state_.SimulationActive() || viewport_height_ <= 1) {
    return g;
  }
  const stones::Stone* stone =
      state_.FindStone(state_.placements()[static_cast<size_t>(selected)].stone_id);
  if (!stone) return g;
  const Eigen::Isometry3d pose = DragPreview(state_.DisplayPose(selected));
  g.center = pose * stone->mass.center_of_mass;
  // A fixed share of the view's height, whatever the zoom.
  const double depth = std::max(1e-3, (g.center - camera.Eye()).dot(-camera.Direction()));
  g.length = 0.16 * depth * std::tan(camera.vertical_fov / 2) * 2.0;
  if (!ToScreen(g.center, &g.center_px.x, &g.center_px.y)) return g;
  for (int k = 0; k < 3; ++k) {
    if (!ToScreen(g.center + g.length * Eigen::Vector3d::Unit(k), &g.tip_px[k].x, &g.tip_px[k].y)) {
      return g;
    }
  }
  for (int k = 0; k < kRingPoints; ++k) {
    const double angle = 2 * M_PI * k / kRingPoints;
    ImVec2 p;
    if (!ToScreen(g.center + 0.8 * g.length * Eigen::Vector3d(std::cos(angle), std::sin(angle), 0),
                  &p.x, &p.y)) {
      return g;
    }
    g.ring_px.push_back(p);
  }
  g.shown = true;
  return g;
}

void StudioUi::HandleGizmo(bool viewport_hovered) {
  gizmo_released_ = false;
  const Gizmo g = SelectedGizmo();
  ImGuiIO& io = ImGui::GetIO();
  const ImVec2 mouse = io.MousePos;
  if (gizmo_active_ == GizmoHandle::kNone) {
    gizmo_hover_ = GizmoHandle::kNone;
    if (!g.shown || !viewport_hovered || dragging_stone_) return;
    float nearest = kGrabPixels;
    for (int k = 0; k < 3; ++k) {
      const float d = SegmentDistance(mouse, g.center_px, g.tip_px[k]);
      if (d < nearest) {
        nearest = d;
        gizmo_hover_ = static_cast<GizmoHandle>(k);
      }
    }
    if (gizmo_hover_ == GizmoHandle::kNone) {
      for (int k = 0; k < kRingPoints; ++k) {
        if (SegmentDistance(mouse, g.ring_px[static_cast<size_t>(k)],
                            g.ring_px[static_cast<size_t>((k + 1) % kRingPoints)]) < nearest) {
          gizmo_hover_ = GizmoHandle::kYaw;
        }
      }
    }
    if (gizmo_hover_ != GizmoHandle::kNone && ImGui::IsMouseClicked(ImGuiMouseButton_Left) &&
        !io.KeyShift) {
      gizmo_active_ = gizmo_hover_;
      gizmo_press_x_ = mouse.x;
      gizmo_press_y_ = mouse.y;
      if (gizmo_active_ != GizmoHandle::kYaw) {
        const int k = static_cast<int>(gizmo_active_);
        gizmo_press_axis_x_ = g.tip_px[k].x - g.center_px.x;
        gizmo_press_axis_y_ = g.tip_px[k].y - g.center_px.y;
        gizmo_press_length_ = g.length;
      }
      drag_offset_.setZero();
      drag_yaw_ = 0.0;
      gizmo_press_angle_ = 0.0;
      MouseAngleAbout(g.center, mouse.x, mouse.y, &gizmo_press_angle_);
    }
    return;
  }
  const int selected = state_.selected();
  if (!ImGui::IsMouseDown(ImGuiMouseButton_Left) || selected < 0) {
    // Released: the previewed move becomes one edit.
    if (selected >= 0 && gizmo_active_ == GizmoHandle::kYaw && drag_yaw_ != 0.0) {
      state_.Rotate(selected, Eigen::Vector3d::UnitZ(), drag_yaw_);
    } else if (selected >= 0 && drag_offset_.norm() > 0.0) {
      state_.Translate(selected, drag_offset_);
    }
    gizmo_active_ = GizmoHandle::kNone;
    gizmo_released_ = true;
    drag_offset_.setZero();
    drag_yaw_ = 0.0;
    return;
  }
  if (!g.shown) return;
  if (gizmo_active_ == GizmoHandle::kYaw) {
    double angle = 0.0;
    if (MouseAngleAbout(g.center, mouse.x, mouse.y, &angle)) {
      drag_yaw_ = std::remainder(angle - gizmo_press_angle_, 2 * M_PI);
    }
    return;
  }
  // Along an axis: the mouse's travel projected on the arrow's screen
  // direction, in metres by the arrow's screen length, both as they were at
  // the press (the arrow moves with the stone and changes with perspective).
  const int k = static_cast<int>(gizmo_active_);
  const float sx = gizmo_press_axis_x_, sy = gizmo_press_axis_y_;
  const float pixels = std::sqrt(sx * sx + sy * sy);
  if (pixels < 1.0f) return;
  const float along = ((mouse.x - gizmo_press_x_) * sx + (mouse.y - gizmo_press_y_) * sy) / pixels;
  drag_offset_ = Eigen::Vector3d::Unit(k) * (along / pixels * gizmo_press_length_);
}

void StudioUi::DrawGizmo() const {
  const Gizmo g = SelectedGizmo();
  if (!g.shown) return;
  ImDrawList* draw = ImGui::GetWindowDrawList();
  const GizmoHandle lit = gizmo_active_ != GizmoHandle::kNone ? gizmo_active_ : gizmo_hover_;
  const ImU32 ring_color =
      lit == GizmoHandle::kYaw ? IM_COL32(250, 190, 30, 255) : IM_COL32(230, 160, 30, 200);
  draw->AddPolyline(g.ring_px.data(), static_cast<int>(g.ring_px.size()), ring_color,
                    ImDrawFlags_Closed, lit == GizmoHandle::kYaw ? 4.0f : 2.5f);
  static const char* kNames[3] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k) {
    const bool on = lit == static_cast<GizmoHandle>(k);
    const ImU32 color = on ? IM_COL32(250, 190, 30, 255) : kAxisColors[k];
    const ImVec2 a = g.center_px, b = g.tip_px[k];
    draw->AddLine(a, b, color, on ? 5.0f : 3.0f);
    const float dx = b.x - a.x, dy = b.y - a.y;
    const float length = std::max(1.0f, std::sqrt(dx * dx + dy * dy));
    const float ux = dx / length, uy = dy / length;
    const float head = 11.0f;
    draw->AddTriangleFilled(ImVec2(b.x + ux * head, b.y + uy * head),
                            ImVec2(b.x - uy * head * 0.5f, b.y + ux * head * 0.5f),
                            ImVec2(b.x + uy * head * 0.5f, b.y - ux * head * 0.5f), color);
    draw->AddText(ImVec2(b.x + ux * (head + 6) - 3, b.y + uy * (head + 6) - 7), color, kNames[k]);
  }
  draw->AddCircleFilled(g.center_px, 4.0f, IM_COL32(250, 250, 250, 255));
  if (gizmo_active_ != GizmoHandle::kNone) {
    char text[96];
    if (gizmo_active_ == GizmoHandle::kYaw) {
      std::snprintf(text, sizeof(text), "turn %+.1f deg", drag_yaw_ * 180.0 / M_PI);
    } else {
      const Eigen::Vector3d mm = drag_offset_ * 1000.0;
      std::snprintf(text, sizeof(text), "move %+.1f, %+.1f, %+.1f mm", mm.x(), mm.y(), mm.z());
    }
    draw->AddText(ImVec2(g.center_px.x + 12, g.center_px.y + 10), IM_COL32(20, 20, 25, 255), text);
  }
}

bool StudioUi::GizmoDragPoints(GizmoHandle handle, double amount, float* press_x, float* press_y,
                               float* release_x, float* release_y) const {
  const Gizmo g = SelectedGizmo();
  if (!g.shown || handle == GizmoHandle::kNone) return false;
  if (handle == GizmoHandle::kYaw) {
    // Grab the ring where it is farthest from every arrow on screen, release
    // it `amount` degrees on.
    size_t grab = 0;
    float clearest = -1.0f;
    for (size_t k = 0; k < g.ring_px.size(); ++k) {
      float clear = 1e9f;
      for (int axis = 0; axis < 3; ++axis) {
        clear = std::min(clear, SegmentDistance(g.ring_px[k], g.center_px, g.tip_px[axis]));
      }
      if (clear > clearest) {
        clearest = clear;
        grab = k;
      }
    }
    const double start = 2 * M_PI * static_cast<double>(grab) / kRingPoints;
    const double end = start + amount * M_PI / 180.0;
    *press_x = g.ring_px[grab].x;
    *press_y = g.ring_px[grab].y;
    return ToScreen(g.center + 0.8 * g.length * Eigen::Vector3d(std::cos(end), std::sin(end), 0),
                    release_x, release_y);
  }
  const int k = static_cast<int>(handle);
  // Grab half-way along the arrow (inside the ring), release moved along it.
  const ImVec2 base = g.center_px, tip = g.tip_px[k];
  *press_x = base.x + 0.5f * (tip.x - base.x);
  *press_y = base.y + 0.5f * (tip.y - base.y);
  const float scale = static_cast<float>(amount / g.length);
  *release_x = *press_x + scale * (tip.x - base.x);
  *release_y = *press_y + scale * (tip.y - base.y);
  return true;
}

render::Scene StudioUi::BuildScene() {
  render::Scene scene;
  const project::DisplayToggles& toggles = state_.project().toggles;
  const auto& placements = state_.placements();
  for (int i = 0; i < static_cast<int>(placements.size()); ++i) {
    const Placement& p = placements[static_cast<size_t>(i)];
    const stones::Stone* stone = state_.FindStone(p.stone_id);
    if (!stone || stone->mesh.vertices.empty()) continue;
    Eigen::Isometry3d pose = state_.DisplayPose(i);
    if (i == state_.selected()) pose = DragPreview(pose);
    const bool proposed = p.status == PlacementStatus::kProposed;
    if (proposed && !toggles.ghosts) continue;
    render::SceneMesh mesh;
    mesh.mesh = MeshOf(*stone);
    mesh.pose = pose;
    mesh.color = stones::DisplayColor(*stone);
    mesh.ghost = proposed;
    mesh.selected = i == state_.selected() || i == hovered_;
    scene.meshes.push_back(mesh);
    if (toggles.collision_shapes) {
      render::SceneMesh hull;
      hull.mesh = CollisionMeshOf(*stone);
      hull.pose = pose;
      hull.color = Eigen::Vector3f(0.2f, 0.55f, 1.0f);
      hull.ghost = true;
      hull.stone_texture = false;
      if (!hull.mesh->faces.empty()) scene.meshes.push_back(hull);
    }
    if (toggles.centers_of_mass) {
      render::OverlayMarker marker;
      marker.position = pose * stone->mass.center_of_mass;
      marker.style = render::MarkerStyle::kCenterOfMass;
      marker.radius_px = 7;
      scene.markers.push_back(marker);
    }
    if (toggles.support_polygons && p.support.points.size() >= 3) {
      // The polygon was found at the settled pose; it moves with the stone.
      const Eigen::Isometry3d moved = pose * p.settled_pose.inverse();
      render::OverlayPolygon polygon;
      for (const Eigen::Vector3d& point : p.support.points) polygon.points.push_back(moved * point);
      polygon.color =
          proposed ? Eigen::Vector3f(0.3f, 0.6f, 1.0f) : Eigen::Vector3f(0.1f, 0.7f, 0.3f);
      scene.polygons.push_back(polygon);
    }
  }
  // An execution: the sim cell's stack as it really stands, beside the
  // design, and the next placement as a green ghost with its margin.
  const session::ExecutionView& execution = state_.execution().view();
  if (execution.active) {
    Eigen::Isometry3d beside = Eigen::Isometry3d::Identity();
    beside.translation().x() = kAsBuiltOffset;
    for (int index : execution.stack) {
      const stones::Stone* stone = state_.FindStone(execution.cell_ids[static_cast<size_t>(index)]);
      if (!stone) continue;
      render::SceneMesh mesh;
      mesh.mesh = MeshOf(*stone);
      mesh.pose = beside * execution.cell_poses[static_cast<size_t>(index)];
      mesh.color = stones::DisplayColor(*stone);
      scene.meshes.push_back(mesh);
    }
    if (execution.pending) {
      if (const stones::Stone* stone = state_.FindStone(execution.pending->stone_id)) {
        render::SceneMesh ghost;
        ghost.mesh = MeshOf(*stone);
        ghost.pose = beside * execution.pending->target;
        ghost.color = Eigen::Vector3f(0.2f, 0.75f, 0.35f);
        ghost.ghost = true;
        scene.meshes.push_back(ghost);
        render::OverlayLabel label;
        label.world = ghost.pose * stone->mass.center_of_mass + Eigen::Vector3d(0, 0, 0.08);
        label.text = "next: " + execution.pending->stone_id + " margin " +
                     std::to_string(execution.pending->robust_passed) + "/" +
                     std::to_string(execution.pending->robust_trials);
        scene.labels.push_back(label);
      }
    }
    if (execution.cell) AddRobotCell(execution, beside, scene);
    render::OverlayLabel caption;
    caption.world = beside * Eigen::Vector3d(0.0, -0.16, 0.0);  // in front of the stack
    caption.text = "as built";
    scene.labels.push_back(caption);
  }
  if (toggles.contacts && state_.simulation().world &&
      state_.simulation().revision == state_.revision()) {
    for (const physics::Contact& contact : state_.simulation().world->Contacts()) {
      render::OverlayMarker marker;
      marker.position = contact.position;
      marker.color = Eigen::Vector3f(0.95f, 0.2f, 0.15f);
      marker.radius_px = 3.5f;
      scene.markers.push_back(marker);
      render::OverlaySegment normal;
      normal.a = contact.position;
      normal.b = contact.position + 0.02 * contact.normal_on_b;
      normal.color = Eigen::Vector3f(0.95f, 0.2f, 0.15f);
      normal.arrow = true;
      normal.width_px = 1.5f;
      scene.segments.push_back(normal);
    }
  }
  return scene;
}

void StudioUi::RenderScene(int framebuffer_height) {
  if (viewport_width_ < 2 || viewport_height_ < 2) return;
  const float s = framebuffer_scale_;
  render::Viewport viewport;
  viewport.x = static_cast<int>(std::lround(viewport_x_ * s));
  viewport.width = static_cast<int>(std::lround(viewport_width_ * s));
  viewport.height = static_cast<int>(std::lround(viewport_height_ * s));
  viewport.y =
      framebuffer_height - static_cast<int>(std::lround(viewport_y_ * s)) - viewport.height;
  if (viewport.width <= 0 || viewport.height <= 0) return;
  const render::Scene scene = BuildScene();
  // While a background job shares the cores, the view drops to draft
  // quality so frames keep coming; it renders in full again when the job ends.
  render::RenderOptions options = render_options;
  if (state_.job().running()) {
    options.shadows = false;
    options.msaa_samples = 1;
  }
  const std::string key = ViewKey(scene, camera, viewport, options);
  GLint target = 0;
  glGetIntegerv(GL_DRAW_FRAMEBUFFER_BINDING, &target);
  const bool cached = view_cache_framebuffer_ != 0 && view_cache_width_ == viewport.width &&
                      view_cache_height_ == viewport.height && key == view_key_;
  if (cached && !always_render_scene) {
    glBindFramebuffer(GL_READ_FRAMEBUFFER, view_cache_framebuffer_);
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, static_cast<GLuint>(target));
    glBlitFramebuffer(0, 0, viewport.width, viewport.height, viewport.x, viewport.y,
                      viewport.x + viewport.width, viewport.y + viewport.height,
                      GL_COLOR_BUFFER_BIT, GL_NEAREST);
    glBindFramebuffer(GL_FRAMEBUFFER, static_cast<GLuint>(target));
    return;
  }
  renderer_->Render(scene, camera, viewport, options);
  ++scene_renders_;
  // Keep the picture: a plain colour target of the viewport's size.
  if (view_cache_width_ != viewport.width || view_cache_height_ != viewport.height) {
    ReleaseViewCache();
    glGenFramebuffers(1, &view_cache_framebuffer_);
    glGenRenderbuffers(1, &view_cache_color_);
    glBindRenderbuffer(GL_RENDERBUFFER, view_cache_color_);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, viewport.width, viewport.height);
    glBindFramebuffer(GL_FRAMEBUFFER, view_cache_framebuffer_);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER,
                              view_cache_color_);
    view_cache_width_ = viewport.width;
    view_cache_height_ = viewport.height;
  }
  glBindFramebuffer(GL_READ_FRAMEBUFFER, static_cast<GLuint>(target));
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, view_cache_framebuffer_);
  glBlitFramebuffer(viewport.x, viewport.y, viewport.x + viewport.width,
                    viewport.y + viewport.height, 0, 0, viewport.width, viewport.height,
                    GL_COLOR_BUFFER_BIT, GL_NEAREST);
  glBindFramebuffer(GL_FRAMEBUFFER, static_cast<GLuint>(target));
  view_key_ = key;
}

void StudioUi::ReleaseViewCache() {
  if (view_cache_framebuffer_ != 0) glDeleteFramebuffers(1, &view_cache_framebuffer_);
  if (view_cache_color_ != 0) glDeleteRenderbuffers(1, &view_cache_color_);
  view_cache_framebuffer_ = view_cache_color_ = 0;
  view_cache_width_ = view_cache_height_ = 0;
  view_key_.clear();
}

void StudioUi::FrameDesign() {
  const Eigen::AlignedBox3d bounds = BuildScene().MeshBounds();
  if (bounds.isEmpty()) return;
  camera.FitToBounds(bounds, viewport_width_ / std::max(1.0f, viewport_height_), 1.5);
}

void StudioUi::FrameSelection() {
  render::Scene scene = BuildScene();
  Eigen::AlignedBox3d bounds;
  const int selected = state_.selected();
  if (selected >= 0) {
    const stones::Stone* stone =
        state_.FindStone(state_.placements()[static_cast<size_t>(selected)].stone_id);
    if (stone) {
      const Eigen::Isometry3d pose = state_.DisplayPose(selected);
      for (const Eigen::Vector3d& v : stone->mesh.vertices) bounds.extend(pose * v);
    }
  }
  if (bounds.isEmpty()) bounds = scene.MeshBounds();
  if (bounds.isEmpty()) return;
  camera.FitToBounds(bounds, viewport_width_ / std::max(1.0f, viewport_height_), 1.6);
}

bool StudioUi::ExportPng(const fs::path& path, int width, int height) {
  try {
    render::Image image;
    {
      FramebufferBindingGuard guard;
      render::Framebuffer target(width, height, 4);
      target.Bind();
      renderer_->Render(BuildScene(), camera, render::Viewport{0, 0, width, height},
                        render_options);
      image = target.Read();
    }
    render::WritePng(image, path.string());
    state_.Info("Wrote picture " + path.string());
    return true;
  } catch (const std::exception& error) {
    state_.Error(std::string("PNG export failed: ") + error.what());
    return false;
  }
}

// ---------------------------------------------------------------- right column

void StudioUi::DrawStack() {
  const ImVec2 d = ImGui::GetIO().DisplaySize;
  const float top = 58, bottom = d.y * 0.30f;
  const float height = (d.y - top - bottom) * 0.58f;
  PlacePanel(d.x * 0.72f, top, d.x * 0.28f, height);
  ImGui::Begin("Stack");
  const bool busy = state_.job().running();
  const bool has_library = state_.library() != nullptr;
  const char* why = !has_library ? "load a stone library first" : "the planner is busy";
  if (Button("Propose next", has_library && !busy, why)) state_.ProposeNext();
  Tooltip("plan one more stone above the stack (proposals are replaced)");
  ImGui::SameLine();
  const std::string plan_label =
      "Plan tower (" + std::to_string(state_.project().tower_count) + ")###plan";
  if (Button(plan_label.c_str(), has_library && !busy, why)) state_.PlanTower();
  ImGui::SameLine();
  int count = state_.project().tower_count;
  ImGui::SetNextItemWidth(80);
  if (ImGui::InputInt("##count", &count, 1, 1)) state_.SetTowerCount(count);
  Tooltip("N, the stones \"Plan tower\" proposes above the kept stack");
  if (busy) {
    ImGui::ProgressBar(state_.job().progress(), ImVec2(-70, 0), state_.job().stage().c_str());
    ImGui::SameLine();
    if (Button("Cancel")) state_.CancelJob();
    ImGui::TextDisabled("%s running in the background", state_.job().label().c_str());
  }
  int proposals = 0;
  for (const Placement& p : state_.placements())
    proposals += p.status == PlacementStatus::kProposed;
  if (Button("Accept all", proposals > 0, "no proposals")) state_.AcceptAllProposals();
  ImGui::SameLine();
  if (Button("Reject all", proposals > 0, "no proposals")) state_.RejectAllProposals();

  if (ImGui::BeginTable(
          "placements", 5,
          ImGuiTableFlags_RowBg | ImGuiTableFlags_BordersInnerV | ImGuiTableFlags_ScrollY,
          ImVec2(0, ImGui::GetContentRegionAvail().y - 60))) {
    ImGui::TableSetupScrollFreeze(0, 1);
    ImGui::TableSetupColumn("#", ImGuiTableColumnFlags_WidthFixed, 22);
    ImGui::TableSetupColumn("stone");
    ImGui::TableSetupColumn("status", ImGuiTableColumnFlags_WidthFixed, 62);
    ImGui::TableSetupColumn("cost", ImGuiTableColumnFlags_WidthFixed, 44);
    ImGui::TableSetupColumn("on");
    ImGui::TableHeadersRow();
    // Top of the tower first, as it stands.
    for (int i = static_cast<int>(state_.placements().size()) - 1; i >= 0; --i) {
      const Placement& p = state_.placements()[static_cast<size_t>(i)];
      ImGui::PushID(i);
      ImGui::TableNextRow();
      ImGui::TableNextColumn();
      ImGui::Text("%d", i);
      ImGui::TableNextColumn();
      if (ImGui::Selectable(p.stone_id.c_str(), state_.selected() == i,
                            ImGuiSelectableFlags_SpanAllColumns)) {
        state_.Select(i);
      }
      if (ImGui::IsItemHovered()) {
        // Every weighted term, so that the sum shown is the total.
        std::string sum = "cost " + Fixed(p.cost.total, 3) + " =";
        for (const planning::WeightedTerm& term :
             planning::WeightedTerms(p.cost, state_.project().plan.parameters)) {
          if (term.weight == 0.0) continue;
          sum += std::string(sum.back() == '=' ? " " : " + ") + Fixed(term.weighted, 3) + " " +
                 term.name;
        }
        ImGui::SetTooltip(
            "%s\n"
            "support %.1f cm2, E_kin %.2g J, CoM offset %.1f mm, tilt %.1f deg\n"
            "%d contacts, %d of %d candidates valid\n%s",
            sum.c_str(), p.cost.support_area * 1e4, p.cost.kinetic_energy,
            p.cost.com_distance * 1000, p.cost.normal_tilt * 180 / kPi, p.contact_count,
            p.candidates.valid, p.candidates.tried,
            (p.robust_trials > 0
                 ? "stayed in " + std::to_string(p.robust_passed) + " of " +
                       std::to_string(p.robust_trials) + " placements with the robot's error" +
                       (p.last_fit_trials > 0 ? "; the last stone still fitted on " +
                                                    std::to_string(p.last_fit_passed) + " of " +
                                                    std::to_string(p.last_fit_trials) + " more"
                                              : std::string())
                 : std::string("robustness not estimated"))
                .c_str());
      }
      ImGui::TableNextColumn();
      ImGui::TextColored(StatusColor(p.status), "%s", planning::ToString(p.status));
      ImGui::TableNextColumn();
      if (p.candidates.tried > 0) {
        ImGui::Text("%.3f", p.cost.total);
      } else {
        ImGui::TextDisabled("hand");
      }
      ImGui::TableNextColumn();
      ImGui::TextUnformatted(p.supported_by.c_str());
      ImGui::PopID();
    }
    ImGui::EndTable();
  }
  if (state_.placements().empty()) ImGui::TextDisabled("The design is empty.");
  // The operator console runs the executor with the sim robot; it takes the
  // inspector's place while an execution is shown (DrawOperatorConsole).
  if (ImGui::CollapsingHeader("Execution", ImGuiTreeNodeFlags_DefaultOpen)) {
    const bool executing = state_.execution().busy();
    const char* execute_why =
        state_.placements().empty() ? "the design has no stones" : "an execution is running";
    if (Button("Execute (sim)", !state_.placements().empty() && !executing, execute_why)) {
      state_.StartExecution(OperatorName());
    }
    Tooltip("build the design with the sim robot, approving each placement here");
    ImGui::SameLine();
    if (const std::optional<robot::Cell>& cell = state_.robot_cell()) {
      ImGui::TextDisabled("sim %s arm; a UR: cairn execute", cell->model.name.c_str());
    } else {
      ImGui::TextDisabled("sim only: no UR driver yet");
    }
  }
  ImGui::End();
}

std::string StudioUi::OperatorName() {
  if (!automation.operator_name.empty()) return automation.operator_name;
  const char* user = std::getenv("USER");
  return user != nullptr && *user != '\0' ? user : "operator";
}

void StudioUi::DrawOperatorConsole() {
  const session::ExecutionView& view = state_.execution().view();
  const bool busy = state_.execution().busy();
  const int placed = view.placed;
  switch (view.status) {
    case execution::ExecutorStatus::kRunning:
      ImGui::Text("Robot working... %d of %d placed", placed, view.requested);
      break;
    case execution::ExecutorStatus::kAwaitingApproval:
      ImGui::Text("Awaiting approval - %d of %d placed", placed, view.requested);
      break;
    case execution::ExecutorStatus::kStopped:
      ImGui::TextColored(ImVec4(0.85f, 0.45f, 0.1f, 1.0f), "Stopped - %d of %d placed", placed,
                         view.requested);
      break;
    case execution::ExecutorStatus::kFinished:
      ImGui::Text("Finished: %s - %d of %d placed", view.outcome.c_str(), placed, view.requested);
      break;
  }
  if (view.pending) {
    const execution::ApprovalRequest& next = *view.pending;
    ImGui::Text("Next: step %d, %s, cost %.2f, margin %d/%d%s", next.step, next.stone_id.c_str(),
                next.cost.total, next.robust_passed, next.robust_trials,
                next.verified ? "" : " (unverified)");
  }
  const bool can_decide = view.pending.has_value() && !busy;
  if (Button("Approve", can_decide, "no placement is awaiting approval")) state_.ApproveExecution();
  Tooltip("place this stone (the robot moves only now)");
  ImGui::SameLine();
  if (Button("Skip", can_decide, "no placement is awaiting approval")) {
    state_.RejectExecution(execution::RejectChoice::kSkip);
  }
  Tooltip("reject: leave this stone out of this step");
  ImGui::SameLine();
  if (Button("Re-plan without", can_decide, "no placement is awaiting approval")) {
    state_.RejectExecution(execution::RejectChoice::kReplanWithout);
  }
  Tooltip("reject: leave this stone out of the rest of the execution");
  ImGui::SameLine();
  const bool stopped = view.status == execution::ExecutorStatus::kStopped;
  if (stopped) {
    if (Button("Resume", !busy, "the robot is still stopping")) state_.ResumeExecution();
    Tooltip("measure the cell afresh and ask again");
  } else if (Button("Stop", view.status != execution::ExecutorStatus::kFinished,
                    "the execution has finished")) {
    state_.StopExecution();
  }
  if (ImGui::BeginTable(
          "execution", 4,
          ImGuiTableFlags_RowBg | ImGuiTableFlags_BordersInnerV | ImGuiTableFlags_ScrollY)) {
    ImGui::TableSetupColumn("step", ImGuiTableColumnFlags_WidthFixed, 34);
    ImGui::TableSetupColumn("stone");
    ImGui::TableSetupColumn("state");
    ImGui::TableSetupColumn("by", ImGuiTableColumnFlags_WidthFixed, 60);
    ImGui::TableHeadersRow();
    for (const session::ExecutionRow& row : view.rows) {
      ImGui::TableNextRow();
      ImGui::TableNextColumn();
      ImGui::Text("%d", row.step);
      ImGui::TableNextColumn();
      ImGui::TextUnformatted(row.stone_id.c_str());
      ImGui::TableNextColumn();
      const bool failed = row.state == execution::PlacementState::kFailed;
      if (failed) {
        ImGui::TextColored(ImVec4(0.85f, 0.2f, 0.15f, 1.0f), "failed");
        Tooltip(row.failure.c_str());
      } else {
        ImGui::TextUnformatted(execution::ToString(row.state));
      }
      ImGui::TableNextColumn();
      ImGui::TextUnformatted(row.approved_by.c_str());
    }
    ImGui::EndTable();
  }
}

void StudioUi::DrawInspector() {
  const ImVec2 d = ImGui::GetIO().DisplaySize;
  const float top = 58, bottom = d.y * 0.30f;
  const float stack_height = (d.y - top - bottom) * 0.58f;
  PlacePanel(d.x * 0.72f, top + stack_height, d.x * 0.28f, d.y - top - bottom - stack_height);
  if (state_.execution().view().active) {
    ImGui::Begin("Operator console");
    DrawOperatorConsole();
    ImGui::End();
    return;
  }
  ImGui::Begin("Inspector");
  const int index = state_.selected();
  if (index < 0) {
    ImGui::TextDisabled("Select a stone in the viewport or the stack.");
    ImGui::End();
    return;
  }
  const Placement& p = state_.placements()[static_cast<size_t>(index)];
  const stones::Stone* stone = state_.FindStone(p.stone_id);
  ImGui::Text("#%d %s", index, p.stone_id.c_str());
  ImGui::SameLine();
  ImGui::TextColored(StatusColor(p.status), "%s", planning::ToString(p.status));
  if (!stone) ImGui::TextColored(ImVec4(1, 0.4f, 0.4f, 1), "not in the loaded library");

  // Numeric pose of the stone's mesh frame: position in mm, roll/pitch/yaw in degrees.
  const Eigen::Isometry3d pose = p.settled_pose;
  float position[3] = {static_cast<float>(pose.translation().x() * 1000),
                       static_cast<float>(pose.translation().y() * 1000),
                       static_cast<float>(pose.translation().z() * 1000)};
  const Eigen::Vector3d rpy = RollPitchYawDegrees(pose.linear());
  float angles[3] = {static_cast<float>(rpy.x()), static_cast<float>(rpy.y()),
                     static_cast<float>(rpy.z())};
  ImGui::SetNextItemWidth(-80);
  ImGui::InputFloat3("xyz mm", position, "%.1f");
  if (ImGui::IsItemDeactivatedAfterEdit()) {
    Eigen::Isometry3d moved = pose;
    moved.translation() = Eigen::Vector3d(position[0], position[1], position[2]) / 1000.0;
    state_.SetPose(index, moved, "Move");
  }
  ImGui::SetNextItemWidth(-80);
  ImGui::InputFloat3("rpy deg", angles, "%.1f");
  if (ImGui::IsItemDeactivatedAfterEdit()) {
    Eigen::Isometry3d turned = pose;
    turned.linear() =
        RotationFromRollPitchYawDegrees(Eigen::Vector3d(angles[0], angles[1], angles[2]));
    state_.SetPose(index, turned, "Rotate");
  }
  const bool editable = p.status != PlacementStatus::kExecuted;
  if (Button("-x", editable)) state_.Translate(index, {-0.005, 0, 0});
  ImGui::SameLine();
  if (Button("+x", editable)) state_.Translate(index, {0.005, 0, 0});
  ImGui::SameLine();
  if (Button("-y", editable)) state_.Translate(index, {0, -0.005, 0});
  ImGui::SameLine();
  if (Button("+y", editable)) state_.Translate(index, {0, 0.005, 0});
  ImGui::SameLine();
  if (Button("+z", editable)) state_.Translate(index, {0, 0, 0.005});
  ImGui::SameLine();
  if (Button("yaw+15", editable)) state_.Rotate(index, Eigen::Vector3d::UnitZ(), 15 * kPi / 180);
  Tooltip("nudges: 5 mm, 15 degrees about the stone's centre of mass");

  const bool busy = state_.job().running();
  if (Button("Settle", stone && !busy, "needs the stone in the library and an idle planner")) {
    state_.Settle(index);
  }
  Tooltip("let the stack up to this stone come to rest under gravity");
  ImGui::SameLine();
  if (Button("Down", index > 0)) state_.Reorder(index, -1);
  ImGui::SameLine();
  if (Button("Up", index + 1 < static_cast<int>(state_.placements().size())))
    state_.Reorder(index, +1);
  ImGui::SameLine();
  if (Button("Remove")) state_.Remove(index);
  if (p.status == PlacementStatus::kProposed) {
    if (Button("Accept")) state_.Accept(index);
    ImGui::SameLine();
    if (Button("Reject")) state_.Reject(index);
  } else {
    bool locked = p.status == PlacementStatus::kLocked;
    if (ImGui::Checkbox("Locked", &locked)) state_.SetLocked(index, locked);
    Tooltip("a locked placement is kept when re-planning; Re-plan above replaces what is above it");
    ImGui::SameLine();
    if (Button("Re-plan above", locked && !busy,
               "lock this placement first (and wait for the planner)")) {
      state_.ReplanAbove(index);
    }
  }
  if (stone) {
    ImGui::Separator();
    project::StoneOverride values;
    auto it = state_.project().overrides.find(stone->id);
    if (it != state_.project().overrides.end()) values = it->second;
    float density = static_cast<float>(stone->mass.mass / std::max(1e-12, stone->mass.volume));
    float friction = static_cast<float>(stone->friction);
    ImGui::SetNextItemWidth(120);
    ImGui::InputFloat("density kg/m3", &density, 0, 0, "%.0f");
    if (ImGui::IsItemDeactivatedAfterEdit()) {
      values.density = density;
      state_.SetOverride(stone->id, values);
    }
    ImGui::SetNextItemWidth(120);
    ImGui::InputFloat("friction", &friction, 0, 0, "%.2f");
    if (ImGui::IsItemDeactivatedAfterEdit()) {
      values.friction = friction;
      state_.SetOverride(stone->id, values);
    }
    ImGui::Text("mass %.3f kg   volume %.0f cm3", stone->mass.mass, stone->mass.volume * 1e6);
    if (!values.empty()) {
      if (Button("Reset to library")) state_.SetOverride(stone->id, project::StoneOverride{});
      ImGui::SameLine();
      ImGui::TextDisabled("overridden in this project");
    }
    ImGui::TextDisabled(
        "the preview and drop test use these values; the planner's pose search uses "
        "its global friction");
  }
  ImGui::End();
}

// ---------------------------------------------------------------- bottom row

void StudioUi::DrawSimulation() {
  const ImVec2 d = ImGui::GetIO().DisplaySize;
  const float height = d.y * 0.30f;
  PlacePanel(0, d.y - height, d.x * 0.34f, height);
  ImGui::Begin("Simulation");
  const session::SimulationPreview& sim = state_.simulation();
  const bool has_design = !state_.placements().empty();
  if (Button(sim.playing ? "Pause###play" : "Play###play", has_design,
             "the design has no stones")) {
    state_.RequestSimulation(sim.playing ? session::SimulationRequest::kPause
                                         : session::SimulationRequest::kPlay);
  }
  ImGui::SameLine();
  if (Button("Step", has_design, "the design has no stones"))
    state_.RequestSimulation(session::SimulationRequest::kStep);
  ImGui::SameLine();
  if (Button("Reset", has_design, "the design has no stones"))
    state_.RequestSimulation(session::SimulationRequest::kReset);
  ImGui::SameLine();
  float speed = static_cast<float>(sim.speed);
  ImGui::SetNextItemWidth(100);
  if (ImGui::SliderFloat("speed", &speed, 0.1f, 2.0f, "%.2fx")) state_.SetSimulationSpeed(speed);
  ImGui::Text("t = %.2f s", sim.time);

  project::DisplayToggles toggles = state_.project().toggles;
  bool changed = false;
  changed |= ImGui::Checkbox("contacts", &toggles.contacts);
  ImGui::SameLine();
  changed |= ImGui::Checkbox("support polygons", &toggles.support_polygons);
  changed |= ImGui::Checkbox("centres of mass", &toggles.centers_of_mass);
  ImGui::SameLine();
  changed |= ImGui::Checkbox("collision shapes", &toggles.collision_shapes);
  ImGui::SameLine();
  changed |= ImGui::Checkbox("ghosts", &toggles.ghosts);
  if (changed) state_.SetToggles(toggles);
  ImGui::SameLine();
  bool draft = draft_rendering();
  if (ImGui::Checkbox("draft", &draft)) SetDraftRendering(draft);
  Tooltip("draft rendering: no shadows or multisampling, for software OpenGL");

  ImGui::Separator();
  const bool busy = state_.job().running();
  if (Button("Drop test", has_design && !busy, "needs a design and an idle planner"))
    state_.DropTest();
  Tooltip(
      "does it stand? every stone mobile for the verdict time in Bullet and in MuJoCo, and "
      "rigid-block equilibrium with each level's margin; also plays the preview");
  const auto& result = state_.drop_test();
  if (result) {
    const planning::StabilityVerdict& v = result->verdict;
    const planning::EquilibriumVerdict& e = result->equilibrium;
    const ImVec4 good(0.4f, 0.95f, 0.4f, 1);
    const ImVec4 bad(1, 0.35f, 0.3f, 1);
    const ImVec4 weak(1, 0.75f, 0.25f, 1);
    ImGui::SameLine();
    if (result->stands()) {
      ImGui::TextColored(good, "IT STANDS");
    } else {
      ImGui::TextColored(bad, "IT DOES NOT STAND");
    }
    if (result->revision != state_.revision()) {
      ImGui::SameLine();
      ImGui::TextDisabled("(design changed since)");
    }
    ImGui::SameLine();
    ImGui::TextColored(v.stands ? good : bad, "Bullet %s,", v.stands ? "stands" : "falls");
    ImGui::SameLine();
    ImGui::TextColored(result->mujoco.stands ? good : bad, "MuJoCo %s",
                       result->mujoco.stands ? "stands" : "falls");
    char limits[160];
    std::snprintf(limits, sizeof limits,
                  "both engines: every stone mobile for %.1f s, limits %.1f mm and %.1f deg",
                  v.duration, v.max_displacement * 1000, v.max_rotation * 180 / kPi);
    Tooltip(limits);
    if (e.feasible) {
      ImGui::TextColored(
          e.load_factor >= state_.project().plan.parameters.min_load_factor ? good : weak,
          "load factor %.3f (tilt %.1f deg)", e.load_factor, e.tilt_angle * 180 / kPi);
      Tooltip(
          "the smallest sideways acceleration, as a fraction of g, the tower takes in any of 16 "
          "directions before it cannot stand (rigid blocks, Coulomb friction)");
    } else {
      ImGui::TextColored(bad, "not in equilibrium");
      Tooltip(e.failure.c_str());
    }
    ImGui::SameLine();
    ImGui::TextDisabled("mm; orange: weakest");
    Tooltip(
        "margin: from the vertical through the centre of mass of the stone and all it carries to "
        "the nearest edge of its support; load: the lateral load its level takes; Bullet, "
        "MuJoCo: how far it moved");
    if (ImGui::BeginTable("verdict", 6, ImGuiTableFlags_RowBg | ImGuiTableFlags_ScrollY)) {
      ImGui::TableSetupColumn("stone", ImGuiTableColumnFlags_WidthStretch, 2.0f);
      ImGui::TableSetupColumn("margin", ImGuiTableColumnFlags_WidthStretch, 1.0f);
      ImGui::TableSetupColumn("load", ImGuiTableColumnFlags_WidthStretch, 1.0f);
      ImGui::TableSetupColumn("Bullet", ImGuiTableColumnFlags_WidthStretch, 1.0f);
      ImGui::TableSetupColumn("MuJoCo", ImGuiTableColumnFlags_WidthStretch, 1.0f);
      ImGui::TableSetupColumn("", ImGuiTableColumnFlags_WidthStretch, 1.0f);
      ImGui::TableHeadersRow();
      for (size_t k = 0; k < v.stones.size(); ++k) {
        const planning::StoneStability& s = v.stones[k];
        const bool weakest = static_cast<int>(k) == e.weakest_level;
        const planning::LevelMargin* level = k < e.levels.size() ? &e.levels[k] : nullptr;
        const planning::StoneStability* m =
            k < result->mujoco.stones.size() ? &result->mujoco.stones[k] : nullptr;
        ImGui::TableNextRow();
        ImGui::TableNextColumn();
        if (weakest) {
          ImGui::TextColored(weak, "%s", s.stone_id.c_str());
        } else {
          ImGui::TextUnformatted(s.stone_id.c_str());
        }
        ImGui::TableNextColumn();
        if (level && std::isfinite(level->min_com_margin)) {
          ImGui::TextColored(weakest ? weak : ImGui::GetStyleColorVec4(ImGuiCol_Text), "%.1f",
                             level->min_com_margin * 1000);
        } else {
          ImGui::TextDisabled("-");
        }
        ImGui::TableNextColumn();
        if (level && std::isfinite(level->level_load_factor)) {
          ImGui::Text("%.3f", level->level_load_factor);
        } else {
          ImGui::TextDisabled("-");
        }
        ImGui::TableNextColumn();
        ImGui::Text("%.2f", s.max_displacement * 1000);
        ImGui::TableNextColumn();
        if (m) {
          ImGui::Text("%.2f", m->max_displacement * 1000);
        } else {
          ImGui::TextDisabled("-");
        }
        ImGui::TableNextColumn();
        const bool holds = level == nullptr || level->holds;
        if (s.stands && (m == nullptr || m->stands) && holds) {
          ImGui::TextColored(good, "ok");
        } else {
          ImGui::TextColored(bad, !holds ? "no equilibrium" : "moves");
        }
      }
      ImGui::EndTable();
    }
  }
  ImGui::End();
}

void StudioUi::DrawCostPlot() {
  const ImVec2 d = ImGui::GetIO().DisplaySize;
  const float height = d.y * 0.30f;
  PlacePanel(d.x * 0.34f, d.y - height, d.x * 0.33f, height);
  ImGui::Begin("Cost per level");
  const auto& placements = state_.placements();
  const planning::PlannerParameters& w = state_.project().plan.parameters;
  // Stacked bars of the weighted terms of Eq. 3 per level, like Fig. 7 of the
  // paper, and Cairn's mass and top terms (0 in the paper preset).
  constexpr int kTerms = planning::kCostTerms;
  const ImU32 colors[kTerms] = {IM_COL32(86, 156, 214, 255),  IM_COL32(230, 126, 60, 255),
                                IM_COL32(110, 190, 100, 255), IM_COL32(200, 110, 200, 255),
                                IM_COL32(150, 150, 150, 255), IM_COL32(220, 200, 90, 255)};
  const auto names = planning::WeightedTerms({}, w);
  for (int k = 0; k < kTerms; ++k) {
    ImGui::ColorButton(names[k].name, ImGui::ColorConvertU32ToFloat4(colors[k]),
                       ImGuiColorEditFlags_NoTooltip, ImVec2(10, 10));
    ImGui::SameLine();
    ImGui::TextUnformatted(names[k].name);
    if (k < kTerms - 1) ImGui::SameLine();
  }
  const ImVec2 origin = ImGui::GetCursorScreenPos();
  const ImVec2 size = ImGui::GetContentRegionAvail();
  ImDrawList* draw = ImGui::GetWindowDrawList();
  const float left = origin.x + 36, bottom = origin.y + size.y - 18;
  const float plot_w = size.x - 44, plot_h = size.y - 26;
  draw->AddRectFilled(ImVec2(left, origin.y), ImVec2(left + plot_w, bottom),
                      IM_COL32(30, 32, 36, 255));
  std::vector<std::array<double, kTerms>> terms;
  double highest = 0.0;
  for (const Placement& p : placements) {
    std::array<double, kTerms> t{};
    const auto weighted = planning::WeightedTerms(p.cost, w);
    for (int k = 0; k < kTerms; ++k)
      t[static_cast<size_t>(k)] = weighted[static_cast<size_t>(k)].weighted;
    terms.push_back(t);
    double sum = 0.0;
    for (double v : t) sum += v;
    highest = std::max(highest, sum);
  }
  if (terms.empty() || plot_w < 20 || plot_h < 20) {
    ImGui::Dummy(size);
    ImGui::End();
    return;
  }
  const double scale = highest > 0 ? plot_h / (highest * 1.1) : 0.0;
  const float slot = plot_w / static_cast<float>(terms.size());
  const float bar = std::min(40.0f, slot * 0.7f);
  for (size_t i = 0; i < terms.size(); ++i) {
    const float x0 = left + slot * (static_cast<float>(i) + 0.5f) - bar / 2;
    float y = bottom;
    for (int k = 0; k < kTerms; ++k) {
      const float h = static_cast<float>(terms[i][static_cast<size_t>(k)] * scale);
      draw->AddRectFilled(ImVec2(x0, y - h), ImVec2(x0 + bar, y), colors[k]);
      y -= h;
    }
    if (static_cast<int>(i) == state_.selected()) {
      draw->AddRect(ImVec2(x0 - 2, y - 2), ImVec2(x0 + bar + 2, bottom),
                    IM_COL32(255, 140, 30, 255), 0, 0, 2);
    }
    char level[24];
    std::snprintf(level, sizeof(level), "%zu", i);
    draw->AddText(ImVec2(x0 + bar / 2 - 4, bottom + 2), IM_COL32(200, 200, 200, 255), level);
  }
  char top_label[16];
  std::snprintf(top_label, sizeof(top_label), "%.2f", highest * 1.1);
  draw->AddText(ImVec2(origin.x, origin.y), IM_COL32(200, 200, 200, 255), top_label);
  draw->AddText(ImVec2(origin.x + 8, bottom - 14), IM_COL32(200, 200, 200, 255), "0");
  ImGui::Dummy(size);
  ImGui::End();
}

void StudioUi::DrawLog() {
  const ImVec2 d = ImGui::GetIO().DisplaySize;
  const float height = d.y * 0.30f;
  PlacePanel(d.x * 0.67f, d.y - height, d.x * 0.33f, height);
  ImGui::Begin("Messages");
  for (const session::LogEntry& entry : state_.log()) {
    const ImVec4 color = entry.level == session::LogEntry::Level::kError ? ImVec4(1, 0.45f, 0.4f, 1)
                         : entry.level == session::LogEntry::Level::kWarning
                             ? ImVec4(1, 0.8f, 0.4f, 1)
                             : ImVec4(0.85f, 0.85f, 0.85f, 1);
    ImGui::PushStyleColor(ImGuiCol_Text, color);
    ImGui::TextWrapped("%s", entry.text.c_str());
    ImGui::PopStyleColor();
  }
  if (state_.log().size() != log_size_seen_) {
    log_size_seen_ = state_.log().size();
    ImGui::SetScrollHereY(1.0f);
  }
  ImGui::End();
}

void StudioUi::DrawHelp() {
  const ImVec2 d = ImGui::GetIO().DisplaySize;
  ImGui::SetNextWindowPos(ImVec2(d.x / 2, d.y / 2), ImGuiCond_Always, ImVec2(0.5f, 0.5f));
  ImGui::SetNextWindowBgAlpha(0.94f);
  ImGui::Begin("Help", &show_help_,
               ImGuiWindowFlags_AlwaysAutoResize | ImGuiWindowFlags_NoCollapse);
  ImGui::TextUnformatted("Keyboard");
  ImGui::BulletText("Space          play / pause the simulation preview");
  ImGui::BulletText("Ctrl+Z         undo        Ctrl+Y or Ctrl+Shift+Z   redo");
  ImGui::BulletText("Ctrl+S         save the project (to the Project field's file)");
  ImGui::BulletText("F              frame the selected stone (or the whole design)");
  ImGui::BulletText("Delete         remove the selected placement");
  ImGui::BulletText("Esc            stop: cancel the planner and pause the preview");
  ImGui::BulletText("F1             this help");
  ImGui::Separator();
  ImGui::TextUnformatted("Viewport");
  ImGui::BulletText("left drag: orbit, right or middle drag: pan, wheel: zoom");
  ImGui::BulletText("click: select a stone, hover: its details");
  ImGui::BulletText("shift + drag on the selected stone: move it over the ground plane");
  ImGui::BulletText(
      "drag the selected stone's arrows (x, y, z) or its ring (turn about the vertical)");
  ImGui::Separator();
  ImGui::TextUnformatted("Proposals are ghosts: accept or reject them in the Stack or Inspector.");
  ImGui::TextUnformatted(
      "Every edit can be undone. Autosave keeps a hidden copy beside the project.");
  ImGui::End();
}

void StudioUi::HandleShortcuts() {
  ImGuiIO& io = ImGui::GetIO();
  if (ImGui::IsKeyPressed(GLFW_KEY_F1, false)) show_help_ = !show_help_;
  if (io.WantTextInput) return;
  const bool ctrl = io.KeyCtrl;
  if (ctrl && ImGui::IsKeyPressed(ImGui::GetKeyIndex(ImGuiKey_Z), false)) {
    if (io.KeyShift) {
      state_.Redo();
    } else {
      state_.Undo();
    }
  }
  if (ctrl && ImGui::IsKeyPressed(ImGui::GetKeyIndex(ImGuiKey_Y), false)) state_.Redo();
  if (ctrl && ImGui::IsKeyPressed(GLFW_KEY_S, false)) state_.Save(project_path_);
  if (!ctrl && ImGui::IsKeyPressed(ImGui::GetKeyIndex(ImGuiKey_Space), false) &&
      !state_.placements().empty()) {
    state_.RequestSimulation(state_.simulation().playing ? session::SimulationRequest::kPause
                                                         : session::SimulationRequest::kPlay);
  }
  if (!ctrl && ImGui::IsKeyPressed(GLFW_KEY_F, false)) {
    FrameSelection();
    camera_moved_by_user_ = true;
  }
  if (ImGui::IsKeyPressed(ImGui::GetKeyIndex(ImGuiKey_Delete), false) && state_.selected() >= 0) {
    state_.Remove(state_.selected());
  }
  if (ImGui::IsKeyPressed(ImGui::GetKeyIndex(ImGuiKey_Escape), false)) {
    if (show_help_) {
      show_help_ = false;
    } else {
      state_.CancelJob();
      state_.RequestSimulation(session::SimulationRequest::kPause);
    }
  }
}

}  // namespace cairn::studio
