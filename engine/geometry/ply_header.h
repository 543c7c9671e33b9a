#pragma once

// The header of a PLY file, checked before a library parses it. PCL's and
// assimp's PLY readers trust the header: a negative element count, a
// property with no type, a header that never ends made them loop for ever
// or read past their buffers (found by the fuzz targets, tests/fuzz). Both
// the mesh importer and the point-cloud reader call this first.

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace cairn::geometry {

/// A PLY header as CheckPlyHeader read it.
struct PlyProperty {
  std::string name;
  std::string type;        ///< the item type of a list
  std::string count_type;  ///< a list's count type; empty for a scalar
  bool list() const { return !count_type.empty(); }
};
struct PlyElement {
  std::string name;
  long long count = 0;
  std::vector<PlyProperty> properties;
};
struct PlyHeader {
  std::string format;  ///< "ascii", "binary_little_endian", "binary_big_endian"
  std::vector<PlyElement> elements;
  std::size_t body_offset = 0;  ///< the first byte after the end_header line
};

/// Checks `head`, the start of the PLY file `name` (its first 64 KiB or
/// all of it), of `file_size` bytes in all: the "ply" magic; a
/// "format ascii|binary_little_endian|binary_big_endian 1.0" line; then only
/// comment, obj_info, element, property and end_header lines; each element
/// "element NAME COUNT" with a whole COUNT >= 0 and no more instances than
/// file has bytes; each property "property TYPE NAME" or "property list
/// COUNT_TYPE ITEM_TYPE NAME" with PLY's types, after an element; a vertex
/// element; end_header within the first 64 KiB.
/// @throws InputError "<name>: not a readable PLY file (line N: <what>)"
///   or "<name>: truncated (…)".
PlyHeader CheckPlyHeader(const std::string& head, std::uintmax_t file_size,
                         const std::string& name);

/// Checks the body of the PLY mesh `bytes` (the whole file) against its
/// header, before assimp reads it: assimp 5.2.4 trusts a face list, and a
/// face of 0 corners or a list cut short crashed its post-processing
/// (found by fuzzing). Every instance must be whole — in ASCII one line
/// holding exactly its properties' numbers, in binary its bytes inside the
/// file — and every face (the element "face", its list "vertex_indices" or
/// "vertex_index") must have 3 to 1024 corners, each an existing vertex; a
/// face element must have that list, and no other list but "texcoord".
/// @throws InputError "<name>: truncated (…)" or "<name>: not a readable PLY
///   mesh (face N: …)", naming the instance.
void CheckPlyMeshBody(const std::string& bytes, const PlyHeader& header, const std::string& name);

/// How much of a file CheckPlyHeader needs: a header longer is refused.
inline constexpr std::size_t kPlyHeaderLimit = 64 * 1024;

}  // namespace cairn::geometry
