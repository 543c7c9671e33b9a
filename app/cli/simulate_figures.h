#pragma once

// Pictures of `cairn simulate`: the Fig. 7-like cost plot (drawn on the CPU
// into an image, no OpenGL needed) and the render of each final tower.

#include <Eigen/Geometry>
#include <memory>
#include <string>
#include <vector>

#include "engine/execution/twin_loop.h"
#include "ui/render/image.h"

namespace cairn::stones {
struct Stone;
}

namespace cairn::cli {

/// The cost of each selected pose per level (x: stack level 1..requested,
/// each run a little apart; y: cost), successes as green discs, failures as
/// red crosses, steps with no feasible pose as grey rings at the bottom of
/// their level, each run's placements joined, the mean success and failure
/// costs as dashed lines. `width` × `height` ≥ 400 × 300.
render::Image DrawCostPlot(const std::vector<execution::RunRecord>& runs, int requested,
                           const std::string& title, int width = 960, int height = 600);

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

}  // namespace cairn::cli
