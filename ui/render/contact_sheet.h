#pragma once

#include <Eigen/Geometry>
#include <memory>
#include <string>
#include <vector>

#include "engine/geometry/triangle_mesh.h"
#include "engine/stones/stone.h"
#include "ui/render/renderer.h"

namespace cairn::render {

/// One cell of a contact sheet.
struct SheetEntry {
  std::string id;
  std::shared_ptr<const geometry::TriangleMesh> mesh;  ///< null for a refused stone
  /// Rotation applied to the mesh for display (e.g. principal axes to x, y, z
  /// so the stone lies on its broad face). The sheet then sets it on the ground.
  Eigen::Matrix3d display_rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3f color{0.62f, 0.58f, 0.52f};
  bool use_vertex_colors = true;
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();  ///< extents, largest first, m
  double mass_kg = 0.0;
  std::string note;  ///< e.g. "repaired" or the refusal; shown under the numbers
};

/// Makes a sheet entry of a library stone: lying on its broad face
/// (principal axes), extents along those axes, mass, and its status.
SheetEntry SheetEntryFromStone(const stones::Stone& stone);

struct ContactSheetOptions {
  std::string title = "Stone library";
  int cell_width = 300, cell_height = 270;  ///< pixels, each >= 120
  int columns = 0;                          ///< 0 picks about a 3:2 sheet, at most 8
  int header_height = 64;
};

struct ContactSheetLayout {
  int columns = 1, rows = 1;
  int width = 0, height = 0;  ///< of the whole sheet, pixels
};

/// The sheet's size for `count` entries. @throws std::invalid_argument for
/// cells smaller than 120 px.
ContactSheetLayout LayOutContactSheet(int count, const ContactSheetOptions& options);

/// Draws a labelled contact sheet (each stone in an iso view on a common
/// grid, with id, size and mass) into the bound draw framebuffer, which must
/// be at least `LayOutContactSheet(entries.size(), options)` in size, its
/// origin at the bottom left. Needs `renderer`'s context current.
/// @throws what Renderer::Render throws.
void DrawContactSheet(Renderer& renderer, const std::vector<SheetEntry>& entries,
                      const ContactSheetOptions& options);

/// "12.3 x 8.1 x 5.0 cm, 1.24 kg": the caption line under a stone.
std::string SheetCaption(const SheetEntry& entry);

}  // namespace cairn::render
