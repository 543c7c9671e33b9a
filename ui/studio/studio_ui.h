#pragma once

#include <Eigen/Geometry>
#include <filesystem>
#include <map>
#include <memory>
#include <string>

#include "engine/robot/collision.h"
#include "engine/session/session.h"
#include "ui/render/camera.h"
#include "ui/render/renderer.h"
#include "ui/render/scene.h"

namespace cairn::studio {

/// How a script or a test drives the UI from outside, through the same
/// widgets a person uses: a button is pressed by its visible label on the next
/// frame it is drawn enabled; a text field is filled by its label.
struct UiAutomation {
  std::string pending_press;    ///< visible label of the button to press; "" for none
  bool press_consumed = false;  ///< set by the frame that pressed it
  std::map<std::string, std::string> pending_text;  ///< text field label -> text to put in it
  /// A scripted mouse (ImGui screen pixels, left button) for the next frame.
  bool mouse_override = false;
  float mouse_x = 0, mouse_y = 0;
  bool mouse_down = false;
  /// Who approves placements in the operator console ("" for the user name).
  std::string operator_name;
};

/// The studio's panels over an session::Session, drawn with Dear ImGui, and its 3-D
/// viewport drawn with the shared render::Renderer. Layout: a toolbar on top,
/// the library on the left, the viewport in the middle, the stack and the
/// inspector on the right, the simulation, cost plot and log along the
/// bottom. ImGui 1.86 (Debian) has no docking, so panels sit in this fixed
/// arrangement (re-laid out when the window size changes); each can be
/// resized and moved, and collapsed.
///
/// Per frame: ImGui::NewFrame(), DrawPanels(), ImGui::Render(),
/// RenderScene(), then the ImGui draw data. Input to the viewport (orbit,
/// pan, zoom, pick, drag) comes through ImGui's IO, so the headless mode
/// feeds the same code.
class StudioUi {
 public:
  /// Preconditions: an OpenGL 3.3 core context is current on this thread and
  /// an ImGui context exists. @throws cairn::EnvironmentError from the renderer.
  explicit StudioUi(session::Session& state);
  ~StudioUi();
  StudioUi(const StudioUi&) = delete;
  StudioUi& operator=(const StudioUi&) = delete;

  /// Draws every panel and handles shortcuts; records requests in the session::Session.
  void DrawPanels();
  /// Draws the 3-D scene into the viewport panel's rectangle of the bound
  /// draw framebuffer of `framebuffer_height` pixels (restores the binding).
  void RenderScene(int framebuffer_height);

  /// The scene the viewport shows (also used by PNG export and tests).
  render::Scene BuildScene();
  /// Points the camera at the selected stone (or the whole design).
  void FrameSelection();
  /// Points the camera at the whole design.
  void FrameDesign();
  /// Renders the viewport's view at `width` x `height` to a PNG file.
  bool ExportPng(const std::filesystem::path& path, int width, int height);

  /// Draft rendering: no shadows, no multisampling (for slow, software GL).
  void SetDraftRendering(bool draft);
  bool draft_rendering() const { return render_options.msaa_samples == 1; }

  /// The move/rotate gizmo on the selected stone: three axis arrows (drag
  /// to move along world x, y, z) and a ring (drag to turn about the vertical
  /// through the centre of mass). A drag is one undo step.
  enum class GizmoHandle { kNone = -1, kX = 0, kY = 1, kZ = 2, kYaw = 3 };
  /// Where to press and where to release the mouse (ImGui screen pixels) to
  /// drag `handle` of the selected stone by `amount` (metres; degrees for
  /// kYaw) in the current view. False when no gizmo is shown (for scripts).
  bool GizmoDragPoints(GizmoHandle handle, double amount, float* press_x, float* press_y,
                       float* release_x, float* release_y) const;
  GizmoHandle gizmo_hovered() const { return gizmo_hover_; }

  bool quit_requested() const { return quit_requested_; }
  /// Frames whose 3-D view was rendered; the others reused the last picture
  /// because nothing it shows had changed (the planner running, the user
  /// reading a panel).
  long long scene_renders() const { return scene_renders_; }
  /// Re-render the 3-D view every frame (for measuring the renderer).
  bool always_render_scene = false;
  UiAutomation automation;
  /// Hide wall-clock numbers (frame times, planner seconds) so screenshots
  /// are reproducible.
  bool deterministic = false;
  double frame_ms = 0.0;  ///< last frame's duration, shown in the status bar
  render::Camera camera;
  render::RenderOptions render_options;

 private:
  bool Button(const char* label, bool enabled = true, const char* disabled_reason = nullptr);
  bool TextField(const char* label, char* buffer, size_t size);
  void Layout();
  void DrawToolbar();
  void DrawLibrary();
  void DrawViewport();
  void DrawStack();
  void DrawOperatorConsole();
  /// Who approves: the script's operator, else the user name.
  std::string OperatorName();
  /// Where the execution's as-built stack is drawn: this far (m) along +x
  /// from the design, clear of a design's ~25 cm footprint.
  static constexpr double kAsBuiltOffset = 0.4;
  void DrawInspector();
  void DrawSimulation();
  void DrawCostPlot();
  void DrawLog();
  void DrawHelp();
  void HandleShortcuts();
  int PickPlacement(double mouse_x, double mouse_y) const;
  /// The ray under a mouse position: from the eye, unit direction.
  void MouseRay(double mouse_x, double mouse_y, Eigen::Vector3d* origin,
                Eigen::Vector3d* direction) const;
  /// The angle (rad, from +x) about the vertical through `center` at which
  /// the mouse ray meets the horizontal plane through it; false edge-on.
  bool MouseAngleAbout(const Eigen::Vector3d& center, double mouse_x, double mouse_y,
                       double* angle) const;
  /// Screen position (ImGui pixels) of a world point; false behind the eye.
  bool ToScreen(const Eigen::Vector3d& point, float* x, float* y) const;
  /// The gizmo of the selected stone in this frame's view (complete in the .cc).
  struct Gizmo;
  Gizmo SelectedGizmo() const;
  void HandleGizmo(bool viewport_hovered);
  void DrawGizmo() const;
  /// The selected stone's pose while a drag (shift-drag or gizmo) previews a move.
  Eigen::Isometry3d DragPreview(const Eigen::Isometry3d& pose) const;
  std::shared_ptr<const geometry::TriangleMesh> MeshOf(const stones::Stone& stone);
  std::shared_ptr<const geometry::TriangleMesh> CollisionMeshOf(const stones::Stone& stone);
  /// A robot solid (an arm link's capsule, a gripper box) as a mesh, cached by its dimensions.
  std::shared_ptr<const geometry::TriangleMesh> SolidMeshOf(const robot::Solid& solid);
  /// The execution's robot cell in `scene` at `beside`: the tray's stones,
  /// the arm at its joints with its gripper, and the TCP's last path.
  void AddRobotCell(const session::ExecutionView& execution, const Eigen::Isometry3d& beside,
                    render::Scene& scene);
  unsigned ThumbnailOf(const stones::Stone& stone, int* budget);
  void ReleaseLibraryCaches();
  void ReleaseViewCache();

  session::Session& state_;
  std::unique_ptr<render::Renderer> renderer_;
  bool quit_requested_ = false;
  bool show_help_ = false;
  float last_display_width_ = 0, last_display_height_ = 0;
  // Viewport rectangle in ImGui (top-left origin) coordinates.
  float viewport_x_ = 0, viewport_y_ = 0, viewport_width_ = 0, viewport_height_ = 0;
  float framebuffer_scale_ = 1;
  int hovered_ = -1;
  bool dragging_stone_ = false;
  Eigen::Isometry3d drag_start_pose_ = Eigen::Isometry3d::Identity();
  Eigen::Vector3d drag_offset_ = Eigen::Vector3d::Zero();
  double drag_yaw_ = 0.0;  ///< rad, about the vertical through the CoM (gizmo ring)
  GizmoHandle gizmo_hover_ = GizmoHandle::kNone, gizmo_active_ = GizmoHandle::kNone;
  float gizmo_press_x_ = 0, gizmo_press_y_ = 0;
  float gizmo_press_axis_x_ = 0, gizmo_press_axis_y_ = 0;  ///< the arrow on screen at the press
  double gizmo_press_length_ = 0.0;                        ///< m, its length then
  double gizmo_press_angle_ = 0.0;
  bool gizmo_released_ = false;  ///< a gizmo drag ended this frame (no pick on release)
  const stones::StoneLibrary* cached_library_ = nullptr;
  std::map<std::string, std::shared_ptr<const geometry::TriangleMesh>> meshes_, collision_meshes_,
      solid_meshes_;
  std::map<std::string, unsigned> thumbnails_;
  char library_path_[512] = "assets/stones/default";
  char project_path_[512] = "tower.cairn";
  char export_path_[512] = "tower.obj";
  char filter_[64] = "";
  char import_files_[1024] = "";
  int sort_column_ = 0;
  bool log_scroll_to_bottom_ = false;
  size_t log_size_seen_ = 0;
  size_t last_placement_count_ = 0;
  int last_as_built_count_ = 0;  ///< the execution's stack size + 1, 0 without one
  // The last rendered 3-D view, kept to be copied back while nothing it
  // shows changes (ViewKey: every input of the renderer, byte for byte).
  std::string view_key_;
  unsigned view_cache_framebuffer_ = 0, view_cache_color_ = 0;
  int view_cache_width_ = 0, view_cache_height_ = 0;
  long long scene_renders_ = 0;
  bool camera_moved_by_user_ = false;  ///< stops the automatic framing of a growing design  ///< to
                                       ///< frame the design when it first gets stones
};

}  // namespace cairn::studio
