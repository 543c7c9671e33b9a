#pragma once

// Figures the CLI, the studio and the web share: the twin's Fig. 7-like
// cost plot and a sweep's contact sheet (drawn on the CPU with the
// renderer's font, render/canvas.h: no OpenGL needed), and renders of the
// cell (each final tower, each executed placement) with the OpenGL renderer.

#include <Eigen/Geometry>
#include <memory>
#include <string>
#include <vector>

#include "engine/execution/twin_loop.h"
#include "ui/render/image.h"

namespace cairn::stones {
struct Stone;
class StoneLibrary;
}  // namespace cairn::stones
namespace cairn::planning {
struct Plan;
}

namespace cairn::render {

/// The cost of each selected pose per level (x: stack level 1..requested,
/// each run a little apart; y: cost), successes as green discs, failures as
/// red crosses, steps with no feasible pose as grey rings at the bottom of
/// their level, each run's placements joined, the mean success and failure
/// costs as dashed lines. `width` × `height` ≥ 400 × 300.
render::Image DrawCostPlot(const std::vector<execution::RunRecord>& runs, int requested,
                           const std::string& title, int width = 960, int height = 600);

/// One tile of a contact sheet of results: a picture with its caption.
struct SheetTile {
  Image picture;        ///< empty: the tile says "no picture"
  std::string title;    ///< first line, bold ("#1  task 0007")
  std::string caption;  ///< second line ("4/4 stands, twin 3/3, 21.4 cm")
  bool good = false;    ///< a green band under the picture, else red
};

/// A sheet of `tiles` in rows (about 3:2, at most 8 columns), each picture
/// scaled into a `tile_width` × `tile_height` box above its two lines, under
/// a `title` line. Drawn on the CPU. @throws cairn::EnvironmentError when
/// the renderer's font cannot be read.
Image DrawTileSheet(const std::vector<SheetTile>& tiles, const std::string& title,
                    int tile_width = 240, int tile_height = 180);

/// A picture of the cell: each stone at a pose, some of them framed, and
/// ghosts (a stone's mesh at another pose, tinted).
struct CellPicture {
  std::vector<const stones::Stone*> stones;
  std::vector<Eigen::Isometry3d> poses;  ///< one per stone
  std::vector<int> framed;               ///< indices the camera frames (all when empty)
  struct Ghost {
    int stone = 0;
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    Eigen::Vector3f color{0.9f, 0.25f, 0.2f};
  };
  std::vector<Ghost> ghosts;  ///< always framed
  std::string label;          ///< top-left caption
};

/// Pictures of plans (the iso view, framed on the tower, no axes) rendered
/// headless with the shared OpenGL renderer: a sweep's thumbnails, the
/// sheet of `cairn plan --variants`. The backend starts on the first
/// picture; when it cannot, that call and every later one throw the same
/// error at once, without trying again.
class PlanThumbnailer {
 public:
  PlanThumbnailer(int width, int height);
  ~PlanThumbnailer();
  /// @throws cairn::EnvironmentError when no OpenGL backend can start.
  Image Render(const planning::Plan& plan, const stones::StoneLibrary& library);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Renders final towers with the shared OpenGL renderer, headless. Starts
/// its backend on first use.
class TowerRenderer {
 public:
  TowerRenderer();
  ~TowerRenderer();
  /// Renders `picture` at 960 × 720 from the iso view into `path` (PNG).
  /// @throws as Render.
  void RenderCell(const CellPicture& picture, const std::string& path);
  /// The run's stones at their final true poses (table stones included),
  /// the planned target of a failed placement as a ghost, framed on the
  /// stacking site, written to `path` as PNG.
  /// @throws cairn::EnvironmentError when no OpenGL backend can start;
  ///   cairn::InputError when the file cannot be written.
  void Render(const execution::RunRecord& run, const std::vector<const stones::Stone*>& stones,
              const std::string& path);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cairn::render
