#include "engine/geometry/ply_header.h"

#include <algorithm>
#include <cmath>
#include <cstring>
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

// Bytes of one value of a PLY type.
int TypeSize(const std::string& type) {
  if (type == "char" || type == "uchar" || type == "int8" || type == "uint8") return 1;
  if (type == "short" || type == "ushort" || type == "int16" || type == "uint16") return 2;
  if (type == "double" || type == "float64") return 8;
  return 4;  // int, uint, float and their sized names
}

bool IsFloatType(const std::string& type) {
  return type == "float" || type == "double" || type == "float32" || type == "float64";
}

// A binary value of `type` at `at` as a number (integers exactly).
double BinaryValue(const std::string& bytes, size_t at, const std::string& type, bool big_endian) {
  const int size = TypeSize(type);
  unsigned char raw[8];
  for (int i = 0; i < size; ++i) {
    raw[i] =
        static_cast<unsigned char>(bytes[at + static_cast<size_t>(big_endian ? size - 1 - i : i)]);
  }
  std::uint64_t bits = 0;
  for (int i = size - 1; i >= 0; --i) bits = (bits << 8) | raw[i];
  if (type == "float" || type == "float32") {
    float f;
    const std::uint32_t b32 = static_cast<std::uint32_t>(bits);
    std::memcpy(&f, &b32, sizeof f);
    return f;
  }
  if (type == "double" || type == "float64") {
    double d;
    std::memcpy(&d, &bits, sizeof d);
    return d;
  }
  const bool is_signed = type == "char" || type == "short" || type == "int" || type == "int8" ||
                         type == "int16" || type == "int32";
  if (!is_signed) return static_cast<double>(bits);
  const int shift = 64 - 8 * size;
  return static_cast<double>(static_cast<std::int64_t>(bits << shift) >> shift);
}

bool IsFaceList(const PlyElement& element, const PlyProperty& property) {
  return element.name == "face" && property.list() &&
         (property.name == "vertex_indices" || property.name == "vertex_index");
}

}  // namespace

PlyHeader CheckPlyHeader(const std::string& head, std::uintmax_t file_size,
                         const std::string& name) {
  const auto bad = [&](int line, const std::string& why) {
    return InputError(name + ": not a readable PLY file (line " + std::to_string(line) + ": " +
                      why + ")");
  };
  const size_t header_end = head.find("end_header");
  if (header_end == std::string::npos || header_end > kPlyHeaderLimit) {
    throw InputError(name + ": not a readable PLY file (no end_header in its first 64 KiB)");
  }
  std::istringstream in(head.substr(0, header_end + std::string("end_header").size()));
  PlyHeader header;
  std::string line;
  int number = 0;
  bool element = false, vertex = false, format = false;
  while (std::getline(in, line)) {
    ++number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    // Words are separated by spaces and tabs: another control character
    // (a stray carriage return) made assimp's reader see other lines than
    // these and read the body from the wrong place (found by fuzzing).
    if (std::any_of(line.begin(), line.end(),
                    [](char c) { return static_cast<unsigned char>(c) < 0x20 && c != '\t'; }))
      throw bad(number, "a control character in a header line");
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
      header.format = words[1];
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
      header.elements.push_back(PlyElement{words[1], *count, {}});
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
      header.elements.back().properties.push_back(
          scalar ? PlyProperty{words[2], words[1], ""} : PlyProperty{words[4], words[3], words[2]});
      continue;
    }
    if (first == "end_header" && words.size() == 1) {
      if (!vertex) throw bad(number, "no vertex element");
      // The body starts after the end_header line's newline; anything else
      // on that line made assimp's reader miss the end of the header and
      // read on for ever (found by fuzzing).
      const size_t newline = head.find('\n', header_end);
      const std::string rest =
          head.substr(header_end + 10,
                      newline == std::string::npos ? std::string::npos : newline - header_end - 10);
      if (!rest.empty() && rest != "\r")
        throw bad(number, "'end_header' must be alone on its line");
      header.body_offset = newline == std::string::npos ? head.size() : newline + 1;
      return header;
    }
    throw bad(number, "unexpected header line '" + Shown(line) + "'");
  }
  throw InputError(name + ": not a readable PLY file (no end_header line)");
}

void CheckPlyMeshBody(const std::string& bytes, const PlyHeader& header, const std::string& name) {
  // A stone's faces are triangles or small polygons; 1024 corners bounds
  // what the fan split below assimp is asked to do.
  constexpr double kMaxCorners = 1024;
  long long vertices = 0;
  for (const PlyElement& e : header.elements) {
    if (e.name == "vertex") vertices = e.count;
  }
  const auto bad_face = [&](long long face, const std::string& why) {
    return InputError(name + ": not a readable PLY mesh (face " + std::to_string(face + 1) + ": " +
                      why + ")");
  };
  // One face list, whatever the encoding.
  const auto check_face = [&](long long face, double corners, const std::vector<double>& indices) {
    if (corners < 3 || corners > kMaxCorners) {
      throw bad_face(face, Fixed(corners, 0) + " corners; a face has 3 to 1024");
    }
    for (double index : indices) {
      if (!(index >= 0 && index < static_cast<double>(vertices)) || index != std::floor(index)) {
        throw bad_face(face, "vertex " + Fixed(index, 0) + " of " + std::to_string(vertices));
      }
    }
  };
  // The face element's lists are its corners (and, by name, texture
  // coordinates): assimp takes a list it does not know by name as the
  // corners unchecked and reads out of bounds (found by fuzzing).
  for (const PlyElement& e : header.elements) {
    if (e.name != "face" || e.count == 0) continue;
    bool corners = false;
    for (const PlyProperty& p : e.properties) {
      if (!p.list()) continue;
      if (IsFaceList(e, p)) {
        corners = true;
      } else if (p.name != "texcoord") {
        throw InputError(name + ": not a readable PLY mesh (the face element's list '" +
                         Shown(p.name) + "' is not vertex_indices or texcoord)");
      }
    }
    if (!corners)
      throw InputError(name +
                       ": not a readable PLY mesh (the face element has no vertex_indices list)");
  }
  const auto truncated = [&](const PlyElement& e, long long instance) {
    return InputError(name + ": truncated (the data ends in " + e.name + " " +
                      std::to_string(instance + 1) + " of " + std::to_string(e.count) + ")");
  };
  if (header.format == "ascii") {
    std::istringstream in(bytes.substr(std::min(header.body_offset, bytes.size())));
    std::string line;
    for (const PlyElement& e : header.elements) {
      for (long long i = 0; i < e.count; ++i) {
        do {
          if (!std::getline(in, line)) throw truncated(e, i);
        } while (line.find_first_not_of(" \t\r") == std::string::npos);
        std::istringstream fields(line);
        std::vector<double> values;
        std::string word;
        while (fields >> word) {
          const std::optional<double> value = ParseNumber(word);
          if (!value) {
            throw InputError(name + ": not a readable PLY mesh (" + e.name + " " +
                             std::to_string(i + 1) + ": '" + Shown(word) + "' is not a number)");
          }
          values.push_back(*value);
        }
        const auto wrong_count = [&](const char* than) {
          return InputError(name + ": not a readable PLY mesh (" + e.name + " " +
                            std::to_string(i + 1) + ": " + std::to_string(values.size()) +
                            " numbers on its line, " + than + " its properties need)");
        };
        size_t at = 0;
        for (const PlyProperty& p : e.properties) {
          if (at >= values.size()) throw wrong_count("fewer than");
          if (!p.list()) {
            ++at;
            continue;
          }
          const double count = values[at++];
          if (IsFaceList(e, p) && (count < 3 || count > kMaxCorners)) check_face(i, count, {});
          if (!(count >= 0) || count != std::floor(count) ||
              count > static_cast<double>(values.size() - at)) {
            throw wrong_count("fewer than");
          }
          const size_t items = static_cast<size_t>(count);
          if (IsFaceList(e, p)) {
            check_face(i, count,
                       std::vector<double>(values.begin() + static_cast<long>(at),
                                           values.begin() + static_cast<long>(at + items)));
          }
          at += items;
        }
        if (at != values.size()) throw wrong_count("more than");
      }
    }
    return;
  }
  const bool big_endian = header.format == "binary_big_endian";
  size_t at = header.body_offset;
  for (const PlyElement& e : header.elements) {
    for (long long i = 0; i < e.count; ++i) {
      for (const PlyProperty& p : e.properties) {
        if (!p.list()) {
          if (at + static_cast<size_t>(TypeSize(p.type)) > bytes.size()) throw truncated(e, i);
          at += static_cast<size_t>(TypeSize(p.type));
          continue;
        }
        if (at + static_cast<size_t>(TypeSize(p.count_type)) > bytes.size()) throw truncated(e, i);
        const double count = BinaryValue(bytes, at, p.count_type, big_endian);
        at += static_cast<size_t>(TypeSize(p.count_type));
        if (IsFaceList(e, p) && (count < 3 || count > kMaxCorners)) check_face(i, count, {});
        if (!(count >= 0) || IsFloatType(p.count_type)) {
          throw InputError(name + ": not a readable PLY mesh (" + e.name + " " +
                           std::to_string(i + 1) + ": a list of " + Fixed(count, 1) + " items)");
        }
        const size_t item = static_cast<size_t>(TypeSize(p.type));
        if (count > static_cast<double>((bytes.size() - at) / item)) throw truncated(e, i);
        std::vector<double> indices;
        for (long long k = 0; k < static_cast<long long>(count); ++k) {
          if (IsFaceList(e, p)) indices.push_back(BinaryValue(bytes, at, p.type, big_endian));
          at += item;
        }
        if (IsFaceList(e, p)) check_face(i, count, indices);
      }
    }
  }
}

}  // namespace cairn::geometry
