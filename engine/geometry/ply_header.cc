#include "engine/geometry/ply_header.h"

#include <algorithm>
#include <iterator>
#include <set>
#include <sstream>
#include <vector>

#include "engine/core/error.h"
#include "engine/core/text.h"

namespace cairn::geometry {
namespace {

bool IsPlyType(const std::string& type) {
  static const std::set<std::string> kTypes = {
      "char", "uchar", "short", "ushort", "int",   "uint",   "float",   "double",
      "int8", "uint8", "int16", "uint16", "int32", "uint32", "float32", "float64"};
  return kTypes.count(type) > 0;
}

// A header line as the user can read it back: at most 40 bytes, anything
// not printable as '?'.
std::string Shown(const std::string& line) {
  std::string shown = line.substr(0, 40);
  for (char& c : shown) {
    if (c < 0x20 || c > 0x7e) c = '?';
  }
  return shown;
}

}  // namespace

void CheckPlyHeader(const std::string& head, std::uintmax_t file_size, const std::string& name) {
  const auto bad = [&](int line, const std::string& why) {
    return InputError(name + ": not a readable PLY file (line " + std::to_string(line) + ": " +
                      why + ")");
  };
  const size_t header_end = head.find("end_header");
  if (header_end == std::string::npos || header_end > kPlyHeaderLimit) {
    throw InputError(name + ": not a readable PLY file (no end_header in its first 64 KiB)");
  }
  std::istringstream in(head.substr(0, header_end + std::string("end_header").size()));
  std::string line;
  int number = 0;
  bool element = false, vertex = false, format = false;
  while (std::getline(in, line)) {
    ++number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream fields(line);
    const std::vector<std::string> words{std::istream_iterator<std::string>(fields),
                                         std::istream_iterator<std::string>()};
    if (number == 1) {
      if (line != "ply" && line != "PLY") throw bad(1, "no 'ply' magic");
      continue;
    }
    const std::string first = words.empty() ? "" : words[0];
    if (first == "comment" || first == "obj_info") continue;
    if (!format) {
      if (words.size() != 3 || first != "format" ||
          (words[1] != "ascii" && words[1] != "binary_little_endian" &&
           words[1] != "binary_big_endian") ||
          (words[2] != "1.0" && words[2] != "1")) {
        throw bad(number,
                  "expected 'format ascii|binary_little_endian|binary_big_endian 1.0', "
                  "not '" +
                      Shown(line) + "'");
      }
      format = true;
      continue;
    }
    if (first == "element") {
      const std::optional<long long> count =
          words.size() == 3 ? ParseInteger(words[2]) : std::nullopt;
      if (!count || *count < 0) {
        throw bad(number, "'" + Shown(line) +
                              "': an element is 'element NAME COUNT', the count "
                              "a whole number >= 0");
      }
      if (static_cast<std::uintmax_t>(*count) > file_size) {
        throw InputError(name + ": truncated (" + words[1] + " declares " + words[2] +
                         " instances in a file of " + std::to_string(file_size) + " bytes)");
      }
      element = true;
      vertex = vertex || words[1] == "vertex";
      continue;
    }
    if (first == "property") {
      const bool scalar = words.size() == 3 && IsPlyType(words[1]);
      const bool list =
          words.size() == 5 && words[1] == "list" && IsPlyType(words[2]) && IsPlyType(words[3]);
      if (!scalar && !list) {
        throw bad(number, "'" + Shown(line) +
                              "': a property is 'property TYPE NAME' or "
                              "'property list COUNT_TYPE ITEM_TYPE NAME'");
      }
      if (!element) throw bad(number, "a property before any element");
      continue;
    }
    if (first == "end_header" && words.size() == 1) {
      if (!vertex) throw bad(number, "no vertex element");
      return;
    }
    throw bad(number, "unexpected header line '" + Shown(line) + "'");
  }
  throw InputError(name + ": not a readable PLY file (no end_header line)");
}

}  // namespace cairn::geometry
