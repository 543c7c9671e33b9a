#include "ui/render/figures.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "engine/core/error.h"
#include "engine/core/text.h"
#include "engine/stones/stone.h"
#include "ui/render/backend.h"
#include "ui/render/camera.h"
#include "ui/render/canvas.h"
#include "ui/render/plan_scene.h"
#include "ui/render/renderer.h"
#include "ui/render/scene.h"

namespace cairn::render {
namespace {
// Label and title sizes, px: the figure is read at its own size, 960 px wide.
constexpr float kLabelPx = 17.0f;
constexpr float kTitlePx = 20.0f;
}  // namespace

render::Image DrawCostPlot(const std::vector<execution::RunRecord>& runs, int requested,
                           const std::string& title, int width, int height) {
  width = std::max(width, 400);
  height = std::max(height, 300);
  Canvas canvas(width, height);
  const Rgb ink{40, 40, 45}, grid{222, 224, 228}, link{170, 172, 180};
  const Rgb green{30, 150, 70}, red{205, 40, 40};
  const int left = 90, right = width - 30, top = 70, bottom = height - 80;

  double max_cost = 1.0;
  for (const auto& run : runs)
    for (const auto& step : run.steps)
      if (step.planned) max_cost = std::max(max_cost, step.cost.total);
  const double tick = max_cost > 4.0 ? 1.0 : 0.5;
  const double y_max = std::ceil(max_cost * 1.08 / tick) * tick;
  const int levels = std::max(requested, 1);
  auto px = [&](double level) {  // level in [0.5, levels + 0.5]
    return left + (level - 0.5) / levels * (right - left);
  };
  auto py = [&](double cost) { return bottom - cost / y_max * (bottom - top); };

  // Grid and axes.
  for (double c = 0.0; c <= y_max + 1e-9; c += tick) {
    canvas.Line(left, py(c), right, py(c), 1.0, grid);
    const std::string label = Fixed(c, 1);
    canvas.Text(left - 12 - Canvas::TextWidth(label, kLabelPx), static_cast<int>(py(c)) - 9, label,
                kLabelPx, ink);
  }
  canvas.Line(left, top, left, bottom, 2.0, ink);
  canvas.Line(left, bottom, right, bottom, 2.0, ink);
  for (int level = 1; level <= levels; ++level) {
    const std::string label = std::to_string(level);
    canvas.Line(px(level), bottom, px(level), bottom + 6, 2.0, ink);
    canvas.Text(static_cast<int>(px(level)) - Canvas::TextWidth(label, kLabelPx) / 2, bottom + 14,
                label, kLabelPx, ink);
    if (level < levels) canvas.Line(px(level + 0.5), top, px(level + 0.5), bottom, 1.0, grid);
  }
  canvas.Text((left + right) / 2 - Canvas::TextWidth("Stack level", kLabelPx) / 2, bottom + 44,
              "Stack level", kLabelPx, ink);
  canvas.Text(14, top - 30, "Cost", kLabelPx, ink);
  canvas.Text(left, 16, title, kTitlePx, ink, true);

  // Mean costs of successes and failures, dashed.
  double success_sum = 0.0, failure_sum = 0.0;
  int successes = 0, failures = 0;
  for (const auto& run : runs)
    for (const auto& step : run.steps) {
      if (!step.planned) continue;
      (step.success ? success_sum : failure_sum) += step.cost.total;
      ++(step.success ? successes : failures);
    }
  if (successes > 0)
    canvas.Line(left, py(success_sum / successes), right, py(success_sum / successes), 1.5, green,
                6.0);
  if (failures > 0)
    canvas.Line(left, py(failure_sum / failures), right, py(failure_sum / failures), 1.5, red, 6.0);

  // Each run's placements, a little apart within a level.
  const int count = std::max<int>(1, static_cast<int>(runs.size()));
  for (size_t r = 0; r < runs.size(); ++r) {
    const double spread = count > 1 ? 0.6 * (static_cast<double>(r) / (count - 1) - 0.5) : 0.0;
    double last_x = -1.0, last_y = -1.0;
    for (const auto& step : runs[r].steps) {
      if (!step.planned) continue;
      const double x = px(step.step + 1 + spread), y = py(step.cost.total);
      if (last_x >= 0.0) canvas.Line(last_x, last_y, x, y, 1.0, link);
      last_x = x, last_y = y;
    }
  }
  for (size_t r = 0; r < runs.size(); ++r) {
    const double spread = count > 1 ? 0.6 * (static_cast<double>(r) / (count - 1) - 0.5) : 0.0;
    for (const auto& step : runs[r].steps) {
      if (!step.planned) continue;
      const double x = px(step.step + 1 + spread), y = py(step.cost.total);
      if (step.success) {
        canvas.Disc(x, y, 6.0, ink);
        canvas.Disc(x, y, 4.5, green);
      } else {
        canvas.Line(x - 6, y - 6, x + 6, y + 6, 3.0, red);
        canvas.Line(x - 6, y + 6, x + 6, y - 6, 3.0, red);
      }
    }
  }

  // Steps where the planner found no feasible pose: grey rings at the bottom
  // of the level it could not fill.
  const Rgb grey{150, 152, 160};
  for (size_t r = 0; r < runs.size(); ++r) {
    const double spread = count > 1 ? 0.6 * (static_cast<double>(r) / (count - 1) - 0.5) : 0.0;
    for (const auto& step : runs[r].steps) {
      if (step.planned) continue;
      const double x = px(step.step + 1 + spread), y = py(0.0) - 9.0;
      canvas.Disc(x, y, 6.0, grey);
      canvas.Disc(x, y, 3.5, Rgb{255, 255, 255});
    }
  }

  // Legend.
  const int lx = right - 480, ly = 44;
  canvas.Disc(lx + 340, ly + 7, 6.0, grey);
  canvas.Disc(lx + 340, ly + 7, 3.5, Rgb{255, 255, 255});
  canvas.Text(lx + 352, ly, "No pose", kLabelPx, ink);
  canvas.Disc(lx, ly + 7, 6.0, ink);
  canvas.Disc(lx, ly + 7, 4.5, green);
  canvas.Text(lx + 12, ly, "Success", kLabelPx, ink);
  canvas.Line(lx + 120, ly + 1, lx + 132, ly + 13, 3.0, red);
  canvas.Line(lx + 120, ly + 13, lx + 132, ly + 1, 3.0, red);
  canvas.Text(lx + 140, ly, "Failure", kLabelPx, ink);
  canvas.Line(lx + 240, ly + 7, lx + 262, ly + 7, 1.5, ink, 4.0);
  canvas.Text(lx + 268, ly, "Mean", kLabelPx, ink);
  return canvas.Take();
}

// ---------------------------------------------------------- tile sheets ----

namespace {
// `text` cut to `width` px with "..." when it is wider (a caption stays in its tile).
std::string Fitted(std::string text, float size_px, bool bold, int width) {
  if (Canvas::TextWidth(text, size_px, bold) <= width) return text;
  while (!text.empty() && Canvas::TextWidth(text + "...", size_px, bold) > width) text.pop_back();
  return text + "...";
}
}  // namespace

Image DrawTileSheet(const std::vector<SheetTile>& tiles, const std::string& title, int tile_width,
                    int tile_height) {
  tile_width = std::max(tile_width, 64);
  tile_height = std::max(tile_height, 48);
  const int count = std::max<int>(1, static_cast<int>(tiles.size()));
  const int columns = std::clamp(
      static_cast<int>(std::ceil(std::sqrt(1.5 * count * tile_height / tile_width))), 1, 8);
  const int rows = (count + columns - 1) / columns;
  constexpr int kMargin = 12, kHeader = 44, kLines = 44;
  const int cell_w = tile_width + kMargin, cell_h = tile_height + kLines + kMargin;
  Canvas canvas(kMargin + columns * cell_w, kHeader + rows * cell_h + kMargin, Rgb{246, 246, 244});
  const Rgb ink{40, 40, 45}, muted{105, 108, 115}, green{30, 150, 70}, red{205, 40, 40};
  canvas.Text(kMargin, 12, title, 20.0f, ink, true);
  for (size_t i = 0; i < tiles.size(); ++i) {
    const SheetTile& tile = tiles[i];
    const int x = kMargin + static_cast<int>(i % columns) * cell_w;
    const int y = kHeader + static_cast<int>(i / columns) * cell_h;
    canvas.Rect(x, y, x + tile_width - 1, y + tile_height - 1, Rgb{255, 255, 255});
    if (tile.picture.width > 0) {
      canvas.Blit(tile.picture, x, y, tile_width, tile_height);
    } else {
      const std::string none = "no picture";
      canvas.Text(x + (tile_width - Canvas::TextWidth(none, 14.0f)) / 2, y + tile_height / 2 - 7,
                  none, 14.0f, muted);
    }
    canvas.Rect(x, y + tile_height, x + tile_width - 1, y + tile_height + 3,
                tile.good ? green : red);
    canvas.Text(x, y + tile_height + 7, Fitted(tile.title, 15.0f, true, tile_width), 15.0f, ink,
                true);
    canvas.Text(x, y + tile_height + 25, Fitted(tile.caption, 14.0f, false, tile_width), 14.0f,
                muted);
  }
  return canvas.Take();
}

// ---------------------------------------------------------------- towers ----

struct PlanThumbnailer::Impl {
  int width = 0, height = 0;
  std::unique_ptr<render::RenderBackend> backend;
  std::unique_ptr<render::Renderer> renderer;
  std::string failure;  // why the backend did not start
};

PlanThumbnailer::PlanThumbnailer(int width, int height) : impl_(std::make_unique<Impl>()) {
  impl_->width = width;
  impl_->height = height;
}
PlanThumbnailer::~PlanThumbnailer() = default;

Image PlanThumbnailer::Render(const planning::Plan& plan, const stones::StoneLibrary& library) {
  Impl& m = *impl_;
  if (!m.failure.empty()) throw EnvironmentError(m.failure);
  if (!m.backend) {
    try {
      render::BackendOptions options;
      options.window_visible = false;
      m.backend = render::CreateBackend(options);
      m.renderer = std::make_unique<render::Renderer>();
    } catch (const EnvironmentError& error) {
      m.failure = error.what();
      throw;
    }
  }
  const render::Scene scene = render::MakePlanScene(plan, library, render::PlanOverlays{});
  render::Camera camera;
  camera.SetPreset(render::ViewPreset::kIso);
  camera.FitToPoints(scene.FramingPoints(), static_cast<double>(m.width) / m.height);
  render::RenderOptions options;
  options.axes = false;  // a thumbnail shows the tower, not the frame
  return render::RenderImage(*m.backend, *m.renderer, scene, camera, m.width, m.height, options);
}

struct TowerRenderer::Impl {
  std::unique_ptr<render::RenderBackend> backend;
  std::unique_ptr<render::Renderer> renderer;
  std::map<std::string, std::shared_ptr<const geometry::TriangleMesh>> meshes;
};

TowerRenderer::TowerRenderer() : impl_(std::make_unique<Impl>()) {}
TowerRenderer::~TowerRenderer() = default;

void TowerRenderer::Render(const execution::RunRecord& run,
                           const std::vector<const stones::Stone*>& stones,
                           const std::string& path) {
  CellPicture picture;
  picture.stones = stones;
  picture.poses = run.final_true_poses;
  picture.poses.resize(stones.size(), Eigen::Isometry3d::Identity());
  picture.framed = run.stack;
  for (const auto& step : run.steps) {
    if (!step.planned || step.success) continue;
    for (size_t i = 0; i < stones.size(); ++i) {
      if (stones[i]->id == step.stone_id) {
        picture.ghosts.push_back({static_cast<int>(i), step.target});
      }
    }
  }
  picture.label = "run " + std::to_string(run.run + 1) + ": " + std::to_string(run.stacked) +
                  " of " + std::to_string(run.requested) + " stacked - " + run.outcome;
  RenderCell(picture, path);
}

void TowerRenderer::RenderCell(const CellPicture& picture, const std::string& path) {
  Impl& m = *impl_;
  if (!m.backend) {
    render::BackendOptions options;
    options.window_visible = false;
    m.backend = render::CreateBackend(options);
    m.renderer = std::make_unique<render::Renderer>();
  }
  render::Scene scene;
  std::vector<Eigen::Vector3d> framing;
  auto mesh_of = [&m](const stones::Stone& stone) {
    auto& mesh = m.meshes[stone.id];
    if (!mesh) mesh = std::make_shared<const geometry::TriangleMesh>(stone.mesh);
    return mesh;
  };
  const auto& stones = picture.stones;
  for (size_t i = 0; i < stones.size() && i < picture.poses.size(); ++i) {
    render::SceneMesh item;
    item.mesh = mesh_of(*stones[i]);
    item.pose = picture.poses[i];
    item.color = cairn::stones::DisplayColor(*stones[i]);
    item.selected = false;
    scene.meshes.push_back(item);
    const bool framed = std::find(picture.framed.begin(), picture.framed.end(),
                                  static_cast<int>(i)) != picture.framed.end();
    if (framed) {
      for (const auto& v : stones[i]->mesh.vertices) framing.push_back(item.pose * v);
    }
  }
  for (const CellPicture::Ghost& g : picture.ghosts) {
    const stones::Stone& stone = *stones.at(static_cast<size_t>(g.stone));
    render::SceneMesh ghost;
    ghost.mesh = mesh_of(stone);
    ghost.pose = g.pose;
    ghost.ghost = true;
    ghost.color = g.color;
    scene.meshes.push_back(ghost);
    for (const auto& v : stone.mesh.vertices) framing.push_back(ghost.pose * v);
  }
  if (framing.empty()) framing = scene.FramingPoints();
  render::OverlayLabel label;
  label.anchored_in_world = false;
  label.screen_px = Eigen::Vector2f(16.0f, 14.0f);
  label.centered = false;
  label.size_px = 18.0f;
  label.text = picture.label;
  if (label.text.size() > 90) label.text = label.text.substr(0, 87) + "...";
  scene.labels.push_back(label);

  const int width = 960, height = 720;
  render::Camera camera;
  camera.SetPreset(render::ViewPreset::kIso);
  camera.FitToPoints(framing, static_cast<double>(width) / height, 1.35);
  render::WritePng(render::RenderImage(*m.backend, *m.renderer, scene, camera, width, height),
                   path);
}

}  // namespace cairn::render
