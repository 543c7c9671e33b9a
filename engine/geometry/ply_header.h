#pragma once

// The header of a PLY file, checked before a library parses it. PCL's and
// assimp's PLY readers trust the header: a negative element count, a
// property with no type, a header that never ends made them loop for ever
// or read past their buffers (found by the fuzz targets, tests/fuzz). Both
// the mesh importer and the point-cloud reader call this first.

#include <cstddef>
#include <cstdint>
#include <string>

namespace cairn::geometry {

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
void CheckPlyHeader(const std::string& head, std::uintmax_t file_size, const std::string& name);

/// How much of a file CheckPlyHeader needs: a header longer is refused.
inline constexpr std::size_t kPlyHeaderLimit = 64 * 1024;

}  // namespace cairn::geometry
