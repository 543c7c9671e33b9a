#pragma once

// Pictures of `cairn simulate`: the Fig. 7-like cost plot (drawn on the CPU
// into an image, no OpenGL needed) and the render of each final tower.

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

/// Renders final towers with the shared OpenGL renderer, headless. Starts
/// its backend on first use.
class TowerRenderer {
 public:
  TowerRenderer();
  ~TowerRenderer();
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
