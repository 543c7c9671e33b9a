#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "ui/render/image.h"
#include "ui/studio/studio_ui.h"

namespace cairn::studio {

class StudioUi;

/// One line of a studio script.
struct ScriptCommand {
  std::string name;               ///< e.g. "press"
  std::vector<std::string> args;  ///< words; "quoted text" is one word
  int line = 0;                   ///< 1-based line in the script file
};

/// Parses a studio script: one command per line, words separated by spaces,
/// "double quotes" around words with spaces, '#' starts a comment. Commands:
///   load_library PATH          type PATH into the library field, press Load library
///   press "LABEL"              press the button with this visible label
///   wait_planner               wait until the background job has finished
///   set_count N                N of "Plan tower (N)"
///   select STONE_ID            select the placement of that stone ("@N": the
///                              N-th placement from the bottom, 0-based)
///   move STONE_ID DX DY DZ     translate it (metres)
///   rotate STONE_ID AX AY AZ DEGREES   rotate it about its centre of mass
///   gizmo x|y|z|yaw AMOUNT     drag the selected stone's gizmo with the mouse
///                              by AMOUNT metres (yaw: degrees), one edit
///   toggle NAME on|off         contacts, support_polygons, centers_of_mass,
///                              collision_shapes, ghosts
///   run_sim SECONDS            play the preview for SECONDS of simulated time
///   frames N                   draw N frames
///   camera YAW_DEG PITCH_DEG DISTANCE_M   place the camera (target unchanged)
///   frame                      frame the whole design
///   screenshot NAME [BITS]     write OUT/NAME.png of the whole window (BITS < 8
///                              keeps that many bits per channel: smaller files)
///   save PATH / open PATH      project file (relative paths: inside OUT)
///   export PATH                the stack as .obj/.ply/.stl/.gltf, or the view as .png
///   expect_placements N        fail unless the design has N placements
///   expect_stands true|false   fail unless the last drop test says so
///   load_cell PATH             the robot cell the sim robot works in (its arm)
///   execute [OPERATOR]         execute the design with the sim robot
///   approve / reject skip|replan|stop / stop / resume   the operator's decisions
///   wait_execution             wait until the executor's worker is idle
///   expect_execution N awaiting|stopped|finished   fail unless N placed and so
///   expect_arm                 fail unless the console shows the cell's arm and its path
/// @throws InputError "FILE:LINE: ..." for an unknown command or wrong arguments.
std::vector<ScriptCommand> ParseScript(const std::string& text, const std::string& source);

/// Plays a script one frame at a time through the UI's own widgets.
class ScriptPlayer {
 public:
  ScriptPlayer(std::vector<ScriptCommand> commands, std::filesystem::path out_dir,
               std::string source);

  /// Called before the frame's panels are drawn: starts or continues the
  /// current command. Returns false when the script has finished.
  /// @throws InputError "SOURCE:LINE: ..." when a command fails (a button that
  ///   is never shown enabled, an unknown stone, a failed expectation).
  bool BeforeFrame(session::Session& state, StudioUi& ui);
  /// Called after the frame was drawn; `screenshot()` is asked for the
  /// frame's picture when a screenshot command is due.
  template <typename Screenshot>
  void AfterFrame(StudioUi& ui, Screenshot&& screenshot) {
    if (!pending_screenshot_.empty()) {
      render::Image image = screenshot();
      Posterize(image);
      render::WritePng(image, pending_screenshot_);
      pending_screenshot_.clear();
      in_progress_ = false;
    }
    CheckPress(ui);
  }

  /// Seconds each scripted frame lasts (fixed, so runs are reproducible).
  static constexpr double kFrameSeconds = 1.0 / 30.0;

 private:
  void CheckPress(StudioUi& ui);
  void Posterize(render::Image& image) const;
  [[noreturn]] void Fail(const std::string& message) const;
  std::filesystem::path Resolve(const std::string& path) const;

  std::vector<ScriptCommand> commands_;
  std::filesystem::path out_dir_;
  std::string source_;
  size_t next_ = 0;
  // State of the command in progress.
  bool in_progress_ = false;
  int frames_left_ = 0;
  double sim_until_ = 0.0;
  std::string pending_screenshot_;
  int press_frames_ = 0;
  int screenshot_bits_ = 8;
  StudioUi::GizmoHandle gizmo_handle_ = StudioUi::GizmoHandle::kNone;
  int gizmo_phase_ = 0;
  float gizmo_from_x_ = 0, gizmo_from_y_ = 0, gizmo_to_x_ = 0, gizmo_to_y_ = 0;
};

}  // namespace cairn::studio
