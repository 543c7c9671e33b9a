#include "app/cli/simulate_figures.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <map>

#include "engine/core/error.h"
#include "engine/core/text.h"
#include "engine/stones/stone.h"
#include "ui/render/backend.h"
#include "ui/render/camera.h"
#include "ui/render/renderer.h"
#include "ui/render/scene.h"

namespace cairn::cli {
namespace {

using Rgb = std::array<std::uint8_t, 3>;

// A 5×7 bitmap font (rows top to bottom, bit 4 leftmost) for the plot's
// labels: digits, capitals (lower case is drawn as upper case) and a few signs.
const std::map<char, std::array<std::uint8_t, 7>>& Glyphs() {
  static const std::map<char, std::array<std::uint8_t, 7>> glyphs = {
      {'0', {0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E}},
      {'1', {0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E}},
      {'2', {0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F}},
      {'3', {0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E}},
      {'4', {0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02}},
      {'5', {0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E}},
      {'6', {0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E}},
      {'7', {0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08}},
      {'8', {0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E}},
      {'9', {0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C}},
      {'.', {0, 0, 0, 0, 0, 0x0C, 0x0C}},
      {'-', {0, 0, 0, 0x1F, 0, 0, 0}},
      {':', {0, 0x0C, 0x0C, 0, 0x0C, 0x0C, 0}},
      {'(', {0x02, 0x04, 0x08, 0x08, 0x08, 0x04, 0x02}},
      {')', {0x08, 0x04, 0x02, 0x02, 0x02, 0x04, 0x08}},
      {'/', {0, 0x01, 0x02, 0x04, 0x08, 0x10, 0}},
      {',', {0, 0, 0, 0, 0x0C, 0x04, 0x08}},
      {'=', {0, 0, 0x1F, 0, 0x1F, 0, 0}},
      {'+', {0, 0x04, 0x04, 0x1F, 0x04, 0x04, 0}},
      {'%', {0x18, 0x19, 0x02, 0x04, 0x08, 0x13, 0x03}},
      {'A', {0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11}},
      {'B', {0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E}},
      {'C', {0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E}},
      {'D', {0x1C, 0x12, 0x11, 0x11, 0x11, 0x12, 0x1C}},
      {'E', {0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F}},
      {'F', {0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10}},
      {'G', {0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F}},
      {'H', {0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11}},
      {'I', {0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E}},
      {'J', {0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C}},
      {'K', {0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11}},
      {'L', {0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F}},
      {'M', {0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11}},
      {'N', {0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11}},
      {'O', {0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E}},
      {'P', {0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10}},
      {'Q', {0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D}},
      {'R', {0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11}},
      {'S', {0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E}},
      {'T', {0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04}},
      {'U', {0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E}},
      {'V', {0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04}},
      {'W', {0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A}},
      {'X', {0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11}},
      {'Y', {0x11, 0x11, 0x11, 0x0A, 0x04, 0x04, 0x04}},
      {'Z', {0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F}},
  };
  return glyphs;
}

// A small CPU canvas: pixels, discs, thick lines, text.
class Canvas {
 public:
  Canvas(int width, int height) {
    image_.width = width;
    image_.height = height;
    image_.rgba.assign(static_cast<size_t>(width) * static_cast<size_t>(height) * 4, 255);
  }
  void Set(int x, int y, const Rgb& c) {
    if (x < 0 || y < 0 || x >= image_.width || y >= image_.height) return;
    std::uint8_t* p = &image_.rgba[(static_cast<size_t>(y) * image_.width + x) * 4];
    p[0] = c[0], p[1] = c[1], p[2] = c[2], p[3] = 255;
  }
  void Disc(double cx, double cy, double r, const Rgb& c) {
    for (int y = static_cast<int>(std::floor(cy - r)); y <= static_cast<int>(std::ceil(cy + r));
         ++y) {
      for (int x = static_cast<int>(std::floor(cx - r)); x <= static_cast<int>(std::ceil(cx + r));
           ++x) {
        if ((x - cx) * (x - cx) + (y - cy) * (y - cy) <= r * r) Set(x, y, c);
      }
    }
  }
  void Line(double x0, double y0, double x1, double y1, double width, const Rgb& c,
            double dash = 0.0) {
    const double length = std::hypot(x1 - x0, y1 - y0);
    const int samples = std::max(1, static_cast<int>(length * 2.0));
    for (int i = 0; i <= samples; ++i) {
      const double t = static_cast<double>(i) / samples;
      if (dash > 0.0 && std::fmod(t * length, 2.0 * dash) > dash) continue;
      Disc(x0 + t * (x1 - x0), y0 + t * (y1 - y0), 0.5 * width, c);
    }
  }
  void Rect(int x0, int y0, int x1, int y1, const Rgb& c) {
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) Set(x, y, c);
  }
  // Text with its top left at (x, y), glyphs `scale` pixels per font pixel.
  void Text(int x, int y, const std::string& text, int scale, const Rgb& c) {
    for (char raw : text) {
      const char ch = static_cast<char>(std::toupper(static_cast<unsigned char>(raw)));
      const auto glyph = Glyphs().find(ch);
      if (glyph != Glyphs().end()) {
        for (int row = 0; row < 7; ++row) {
          for (int col = 0; col < 5; ++col) {
            if (glyph->second[static_cast<size_t>(row)] & (0x10 >> col)) {
              Rect(x + col * scale, y + row * scale, x + (col + 1) * scale - 1,
                   y + (row + 1) * scale - 1, c);
            }
          }
        }
      }
      x += 6 * scale;
    }
  }
  static int TextWidth(const std::string& text, int scale) {
    return static_cast<int>(text.size()) * 6 * scale - scale;
  }
  render::Image Take() { return std::move(image_); }

 private:
  render::Image image_;
};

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
    canvas.Text(left - 12 - Canvas::TextWidth(label, 2), static_cast<int>(py(c)) - 7, label, 2,
                ink);
  }
  canvas.Line(left, top, left, bottom, 2.0, ink);
  canvas.Line(left, bottom, right, bottom, 2.0, ink);
  for (int level = 1; level <= levels; ++level) {
    const std::string label = std::to_string(level);
    canvas.Line(px(level), bottom, px(level), bottom + 6, 2.0, ink);
    canvas.Text(static_cast<int>(px(level)) - Canvas::TextWidth(label, 2) / 2, bottom + 14, label,
                2, ink);
    if (level < levels) canvas.Line(px(level + 0.5), top, px(level + 0.5), bottom, 1.0, grid);
  }
  canvas.Text((left + right) / 2 - Canvas::TextWidth("STACK LEVEL", 2) / 2, bottom + 44,
              "STACK LEVEL", 2, ink);
  canvas.Text(14, top - 30, "COST", 2, ink);
  canvas.Text(left, 18, title, 2, ink);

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
  canvas.Text(lx + 352, ly, "NO POSE", 2, ink);
  canvas.Disc(lx, ly + 7, 6.0, ink);
  canvas.Disc(lx, ly + 7, 4.5, green);
  canvas.Text(lx + 12, ly, "SUCCESS", 2, ink);
  canvas.Line(lx + 120, ly + 1, lx + 132, ly + 13, 3.0, red);
  canvas.Line(lx + 120, ly + 13, lx + 132, ly + 1, 3.0, red);
  canvas.Text(lx + 140, ly, "FAILURE", 2, ink);
  canvas.Line(lx + 240, ly + 7, lx + 262, ly + 7, 1.5, ink, 4.0);
  canvas.Text(lx + 268, ly, "MEAN", 2, ink);
  return canvas.Take();
}

// ---------------------------------------------------------------- towers ----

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

}  // namespace cairn::cli
