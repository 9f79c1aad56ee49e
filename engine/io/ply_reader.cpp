#include "io/ply_reader.h"

#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>

namespace pipeslam {

namespace {

int TypeSize(const std::string& type) {
  static const std::map<std::string, int> sizes = {
      {"char", 1}, {"uchar", 1}, {"int8", 1}, {"uint8", 1}, {"short", 2}, {"ushort", 2},
      {"int16", 2}, {"uint16", 2}, {"int", 4}, {"uint", 4}, {"int32", 4}, {"uint32", 4},
      {"float", 4}, {"float32", 4}, {"double", 8}, {"float64", 8}};
  const auto it = sizes.find(type);
  return it == sizes.end() ? 0 : it->second;
}

std::uint64_t ReadUnsigned(const char* p, int size) {
  std::uint64_t v = 0;
  std::memcpy(&v, p, static_cast<std::size_t>(size));  // little-endian host (x86-64)
  return v;
}

struct Property {
  std::string name, type, count_type;  // count_type set for lists
};
struct Element {
  std::string name;
  std::uint64_t count = 0;
  std::vector<Property> properties;
};

}  // namespace

FloatMesh ReadPly(const std::filesystem::path& path) {
  const std::string where = path.string() + ": ";
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(where + "cannot open");
  std::string line;
  if (!std::getline(in, line) || line != "ply") throw std::runtime_error(where + "not a PLY file");
  std::vector<Element> elements;
  bool binary_le = false;
  while (std::getline(in, line)) {
    std::istringstream words(line);
    std::string word;
    words >> word;
    if (word == "format") {
      std::string format;
      words >> format;
      binary_le = format == "binary_little_endian";
      if (!binary_le) throw std::runtime_error(where + "format '" + format + "' is not supported (binary_little_endian only)");
    } else if (word == "element") {
      Element e;
      words >> e.name >> e.count;
      if (!words) throw std::runtime_error(where + "malformed element line '" + line + "'");
      elements.push_back(e);
    } else if (word == "property") {
      if (elements.empty()) throw std::runtime_error(where + "property before any element");
      Property p;
      words >> p.type;
      if (p.type == "list") words >> p.count_type >> p.type;
      words >> p.name;
      if (!words || TypeSize(p.type) == 0 || (!p.count_type.empty() && TypeSize(p.count_type) == 0)) {
        throw std::runtime_error(where + "malformed property line '" + line + "'");
      }
      elements.back().properties.push_back(p);
    } else if (word == "end_header") {
      break;
    }
  }
  if (!binary_le) throw std::runtime_error(where + "header has no format line or no end_header");
  FloatMesh mesh;
  std::vector<char> record;
  for (const Element& e : elements) {
    const bool vertex = e.name == "vertex";
    const bool face = e.name == "face";
    int x_at = -1, y_at = -1, z_at = -1, offset = 0;
    bool fixed = true;
    for (const Property& p : e.properties) {
      if (!p.count_type.empty()) {
        fixed = false;
        continue;
      }
      if (p.type == "float" || p.type == "float32") {
        if (p.name == "x") x_at = offset;
        if (p.name == "y") y_at = offset;
        if (p.name == "z") z_at = offset;
      }
      offset += TypeSize(p.type);
    }
    if (vertex && (x_at < 0 || y_at < 0 || z_at < 0 || !fixed)) {
      throw std::runtime_error(where + "vertices need float x, y, z and no list properties");
    }
    if (e.count > (1ull << 32)) throw std::runtime_error(where + "absurd element count");
    if (fixed) {
      record.resize(static_cast<std::size_t>(offset));
      if (vertex) mesh.vertices.reserve(e.count);
      for (std::uint64_t i = 0; i < e.count; ++i) {
        if (!in.read(record.data(), offset)) throw std::runtime_error(where + "truncated in element '" + e.name + "'");
        if (vertex) {
          Eigen::Vector3f v;
          std::memcpy(&v.x(), record.data() + x_at, 4);
          std::memcpy(&v.y(), record.data() + y_at, 4);
          std::memcpy(&v.z(), record.data() + z_at, 4);
          mesh.vertices.push_back(v);
        }
      }
      continue;
    }
    for (std::uint64_t i = 0; i < e.count; ++i) {
      for (const Property& p : e.properties) {
        const int size = TypeSize(p.type);
        if (p.count_type.empty()) {
          char skip[8];
          if (!in.read(skip, size)) throw std::runtime_error(where + "truncated in element '" + e.name + "'");
          continue;
        }
        char count_bytes[8];
        const int count_size = TypeSize(p.count_type);
        if (!in.read(count_bytes, count_size)) throw std::runtime_error(where + "truncated in element '" + e.name + "'");
        const std::uint64_t n = ReadUnsigned(count_bytes, count_size);
        record.resize(static_cast<std::size_t>(n * size));
        if (!in.read(record.data(), static_cast<std::streamsize>(record.size()))) {
          throw std::runtime_error(where + "truncated in element '" + e.name + "'");
        }
        if (!face || p.name != "vertex_indices" || n < 3) continue;
        std::vector<std::uint32_t> ids(n);
        for (std::uint64_t k = 0; k < n; ++k) {
          const std::uint64_t id = ReadUnsigned(record.data() + k * size, size);
          if (id >= mesh.vertices.size()) throw std::runtime_error(where + "face " + std::to_string(i) + " names vertex " + std::to_string(id) + " of " + std::to_string(mesh.vertices.size()));
          ids[k] = static_cast<std::uint32_t>(id);
        }
        for (std::uint64_t k = 1; k + 1 < n; ++k) mesh.triangles.push_back({ids[0], ids[k], ids[k + 1]});
      }
    }
  }
  return mesh;
}

}  // namespace pipeslam
