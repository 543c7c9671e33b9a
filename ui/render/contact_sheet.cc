#include "ui/render/contact_sheet.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace cairn::render {

namespace {

double NiceGridStep(double target) {
  const double power = std::pow(10.0, std::floor(std::log10(target)));
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    if (m * power >= target * 0.75) return m * power;
  }
  return 10.0 * power;
}

std::string FormatLength(double metres) {
  char buffer[32];
  if (metres < 0.01) {
    std::snprintf(buffer, sizeof buffer, "%.0f mm", metres * 1000.0);
  } else if (metres < 1.0) {
    std::snprintf(buffer, sizeof buffer, "%.0f cm", metres * 100.0);
  } else {
    std::snprintf(buffer, sizeof buffer, "%.1f m", metres);
  }
  return buffer;
}

}  // namespace

SheetEntry SheetEntryFromStone(const stones::Stone& stone) {
  SheetEntry entry;
  entry.id = stone.id;
  entry.color = stones::DisplayColor(stone);
  entry.mass_kg = stone.mass.mass;
  if (stone.status == stones::StoneStatus::kRefused || stone.mesh.empty()) {
    entry.note = "refused: " + stone.refusal;
    return entry;
  }
  if (stone.status == stones::StoneStatus::kRepaired) entry.note = "repaired";
  if (stone.estimate) entry.note = "estimated";
  entry.mesh = std::make_shared<geometry::TriangleMesh>(stone.mesh);
  // Principal axes ascending in moment: the first is the longest direction,
  // the last the thinnest, so the stone lies flat with its length along x.
  Eigen::Matrix3d axes = stone.mass.principal_axes;
  if (axes.determinant() < 0) axes.col(2) *= -1.0;
  entry.display_rotation = axes.transpose();
  Eigen::AlignedBox3d box;
  for (const Eigen::Vector3d& v : stone.mesh.vertices) box.extend(entry.display_rotation * v);
  Eigen::Vector3d size = box.sizes();
  std::sort(size.data(), size.data() + 3, std::greater<double>());
  entry.size_m = size;
  return entry;
}

std::string SheetCaption(const SheetEntry& entry) {
  char buffer[96];
  const Eigen::Vector3d cm = entry.size_m * 100.0;
  if (entry.mass_kg > 0) {
    std::snprintf(buffer, sizeof buffer, "%.1f x %.1f x %.1f cm, %.2f kg", cm.x(), cm.y(), cm.z(),
                  entry.mass_kg);
  } else {
    std::snprintf(buffer, sizeof buffer, "%.1f x %.1f x %.1f cm", cm.x(), cm.y(), cm.z());
  }
  return buffer;
}

ContactSheetLayout LayOutContactSheet(int count, const ContactSheetOptions& options) {
  if (options.cell_width < 120 || options.cell_height < 120) {
    throw std::invalid_argument("contact sheet cells must be at least 120 px");
  }
  ContactSheetLayout layout;
  count = std::max(count, 1);
  layout.columns = options.columns > 0
                       ? options.columns
                       : std::clamp(static_cast<int>(std::ceil(std::sqrt(count * 1.5))), 1, 8);
  layout.columns = std::min(layout.columns, count);
  layout.rows = (count + layout.columns - 1) / layout.columns;
  layout.width = layout.columns * options.cell_width;
  layout.height = layout.rows * options.cell_height + std::max(options.header_height, 0);
  return layout;
}

void DrawContactSheet(Renderer& renderer, const std::vector<SheetEntry>& entries,
                      const ContactSheetOptions& options) {
  const ContactSheetLayout layout = LayOutContactSheet(static_cast<int>(entries.size()), options);
  const int cw = options.cell_width, ch = options.cell_height;
  const int header = std::max(options.header_height, 0);

  // One grid step for every cell, so the grid is a common scale.
  double largest = 0.0;
  for (const SheetEntry& e : entries) largest = std::max(largest, e.size_m.maxCoeff());
  const double grid = NiceGridStep(std::max(largest, 0.02) / 6.0);

  RenderOptions cell_options;
  cell_options.grid_spacing = grid;
  cell_options.axes = false;

  if (header > 0) {
    Scene title;
    OverlayLabel heading;
    heading.text = options.title;
    heading.anchored_in_world = false;
    heading.centered = false;
    heading.bold = true;
    heading.size_px = 22;
    heading.background = false;
    heading.screen_px = {16, 10};
    title.labels.push_back(heading);
    OverlayLabel detail = heading;
    detail.bold = false;
    detail.size_px = 13;
    detail.color = {0.25f, 0.26f, 0.28f};
    detail.screen_px = {16, 40};
    detail.text = std::to_string(entries.size()) + (entries.size() == 1 ? " stone" : " stones") +
                  ", each lying on its broad face; grid " + FormatLength(grid) + ", major lines " +
                  FormatLength(grid * 10);
    title.labels.push_back(detail);
    RenderOptions header_options;
    header_options.ground = false;
    header_options.axes = false;
    header_options.shadows = false;
    header_options.background_top = {0.93f, 0.93f, 0.94f};
    header_options.background_horizon = {0.93f, 0.93f, 0.94f};
    Camera camera;
    renderer.Render(title, camera, Viewport{0, layout.height - header, layout.width, header},
                    header_options);
  }

  RenderOptions blank_options;
  blank_options.ground = blank_options.axes = blank_options.shadows = false;
  blank_options.background_top = blank_options.background_horizon = {0.93f, 0.93f, 0.94f};
  for (int i = static_cast<int>(entries.size()); i < layout.columns * layout.rows; ++i) {
    const int column = i % layout.columns, row = i / layout.columns;
    renderer.Render(Scene{}, Camera{},
                    Viewport{column * cw, layout.height - header - (row + 1) * ch, cw, ch},
                    blank_options);
  }

  const int caption = 46;
  for (size_t i = 0; i < entries.size(); ++i) {
    const SheetEntry& entry = entries[i];
    const int column = static_cast<int>(i) % layout.columns;
    const int row = static_cast<int>(i) / layout.columns;
    const Viewport cell{column * cw, layout.height - header - (row + 1) * ch, cw, ch};
    Scene scene;
    Camera camera;
    camera.SetPreset(ViewPreset::kIso);
    if (entry.mesh) {
      SceneMesh item;
      item.mesh = entry.mesh;
      item.color = entry.color;
      item.use_vertex_colors = entry.use_vertex_colors;
      Eigen::AlignedBox3d rotated;
      for (const Eigen::Vector3d& v : entry.mesh->vertices)
        rotated.extend(entry.display_rotation * v);
      Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
      pose.linear() = entry.display_rotation;
      pose.translation() =
          Eigen::Vector3d(-rotated.center().x(), -rotated.center().y(), -rotated.min().z());
      item.pose = pose;
      scene.meshes.push_back(item);
      const double picture = ch - caption;
      camera.FitToPoints(scene.FramingPoints(), static_cast<double>(cw) / picture, 1.22);
      camera.Zoom(static_cast<double>(ch) / picture);
      camera.Pan(0, -caption / 2.0, ch);
    }
    OverlayLabel name;
    name.anchored_in_world = false;
    name.centered = true;
    name.bold = true;
    name.size_px = 14;
    name.background = false;
    name.text = entry.id;
    name.screen_px = {cw / 2.0f, static_cast<float>(ch - caption + 2)};
    scene.labels.push_back(name);
    OverlayLabel numbers = name;
    numbers.bold = false;
    numbers.size_px = 12;
    numbers.color = {0.20f, 0.21f, 0.23f};
    numbers.text = entry.mesh ? SheetCaption(entry) : "";
    numbers.screen_px.y() += 19;
    if (!numbers.text.empty()) scene.labels.push_back(numbers);
    if (!entry.note.empty()) {
      OverlayLabel note = numbers;
      note.text = entry.note.size() > 44 ? entry.note.substr(0, 41) + "..." : entry.note;
      note.color =
          entry.mesh ? Eigen::Vector3f(0.45f, 0.30f, 0.05f) : Eigen::Vector3f(0.65f, 0.08f, 0.05f);
      note.screen_px.y() = entry.mesh ? 8.0f : ch / 2.0f - 8.0f;
      scene.labels.push_back(note);
    }
    RenderOptions options_for_cell = cell_options;
    options_for_cell.ground = entry.mesh != nullptr;
    renderer.Render(scene, camera, cell, options_for_cell);
  }
}

}  // namespace cairn::render
