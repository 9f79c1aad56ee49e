// A PLY file's header: its format, its elements with their counts and properties, and where the
// body starts. One parser for the map reader (io/ply_reader.h) and the CAD importer's checks
// before assimp (sim/cad/cad_mesh.cpp), so that both read a header the same way.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace pipeslam {

struct PlyProperty {
  std::string name, type, count_type;  // count_type non-empty: a list
};

struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::vector<PlyProperty> properties;
};

struct PlyHeader {
  std::string format;  // ascii, binary_little_endian or binary_big_endian (not checked here)
  std::vector<PlyElement> elements;
  std::size_t body_offset = 0;  // the body's first byte in the file
};

// The bytes of a scalar type ("float", "uchar", ...); 0 for a type PLY does not have.
int PlyTypeSize(const std::string& type);

// The header at the start of `head` (the file's first bytes; kPlyHeaderLimit of them are
// enough). Throws std::runtime_error(where + "PLY ...") for no 'ply' magic, no end_header in
// `head`, an element line without a count, a property before any element, a property of an
// unknown type, or no format line.
constexpr std::size_t kPlyHeaderLimit = 65536;
PlyHeader ParsePlyHeader(const std::string& head, const std::string& where);

}  // namespace pipeslam
