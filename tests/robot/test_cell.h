#pragma once

// The robot tests' cell: the shipped UR10 table cell, read from the source tree.

#include <filesystem>

#include "engine/robot/cell.h"

namespace cairn::testing {

inline std::filesystem::path ShippedCellPath() {
  return std::filesystem::path(CAIRN_SOURCE_DIR) / "assets" / "cells" / "ur10_table.json";
}

inline robot::Cell ShippedCell() {
  return robot::ReadCell(ShippedCellPath());
}

}  // namespace cairn::testing
