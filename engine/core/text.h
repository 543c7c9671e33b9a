#pragma once

// Numbers as every face prints them (CLI tables, studio tooltips, web
// messages): one home, so that the same value reads the same everywhere.

#include <cmath>
#include <cstdio>
#include <string>

namespace cairn {

/// `value` with `decimals` digits after the point ("%.*f"); "-" for NaN (a
/// value that was not measured).
inline std::string Fixed(double value, int decimals) {
  if (std::isnan(value)) return "-";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", decimals, value);
  return buffer;
}

}  // namespace cairn
