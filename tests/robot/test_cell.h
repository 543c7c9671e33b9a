#pragma once

// The robot tests' cell: the shipped UR10 table cell, read from the source
// tree; and camera views in it.

#include <Eigen/Geometry>
#include <filesystem>

#include "engine/robot/cell.h"

namespace cairn::testing {

inline std::filesystem::path ShippedCellPath() {
  return std::filesystem::path(CAIRN_SOURCE_DIR) / "assets" / "cells" / "ur10_table.json";
}

inline robot::Cell ShippedCell() {
  return robot::ReadCell(ShippedCellPath());
}

// The optical frame at `eye` looking straight down (z forward, x right, y down).
inline Eigen::Isometry3d LookingDown(const Eigen::Vector3d& eye) {
  Eigen::Isometry3d view = Eigen::Isometry3d::Identity();
  view.linear().col(0) = Eigen::Vector3d::UnitX();
  view.linear().col(1) = -Eigen::Vector3d::UnitY();
  view.linear().col(2) = -Eigen::Vector3d::UnitZ();
  view.translation() = eye;
  return view;
}

}  // namespace cairn::testing
