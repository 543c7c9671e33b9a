#pragma once

// Numbers as every face prints them (CLI tables, studio tooltips, web
// messages): one home, so that the same value reads the same everywhere.

#include <charconv>
#include <cmath>
#include <cstdio>
#include <optional>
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

/// The whole of `text` as a decimal integer ("12", "-3"), or nullopt when it
/// is empty, has anything else in it, or does not fit.
inline std::optional<long long> ParseInteger(const std::string& text) {
  long long value = 0;
  const char* end = text.data() + text.size();
  const auto [at, error] = std::from_chars(text.data(), end, value);
  if (text.empty() || error != std::errc() || at != end) return std::nullopt;
  return value;
}

/// The whole of `text` as a decimal number ("-1.5e-3", "+2", "7"), or
/// nullopt when it is empty or has anything else in it.
inline std::optional<double> ParseNumber(const std::string& text) {
  const char* begin = text.data();
  const char* end = text.data() + text.size();
  if (begin != end && *begin == '+') ++begin;  // from_chars takes no '+'
  double value = 0.0;
  const auto [at, error] = std::from_chars(begin, end, value);
  if (begin == end || error != std::errc() || at != end) return std::nullopt;
  return value;
}

}  // namespace cairn
