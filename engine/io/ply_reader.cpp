#include "io/ply_reader.h"

#include <cstring>
#include <fstream>
#include <stdexcept>
#include <string>

#include "io/ply_header.h"

namespace pipeslam {

namespace {

std::uint64_t ReadUnsigned(const char* p, int size) {
  std::uint64_t v = 0;
  std::memcpy(&v, p, static_cast<std::size_t>(size));  // little-endian host (x86-64)
  return v;
}

}  // namespace

FloatMesh ReadPly(const std::filesystem::path& path) {
  const std::string where = path.string() + ": ";
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(where + "cannot open");
  std::string head(kPlyHeaderLimit, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(in.gcount()));
  const PlyHeader header = ParsePlyHeader(head, where);
  if (header.format != "binary_little_endian") {
    throw std::runtime_error(where + "format '" + header.format +
                             "' is not supported (binary_little_endian only)");
  }
  in.clear();
  in.seekg(static_cast<std::streamoff>(header.body_offset));
  FloatMesh mesh;
  std::vector<char> record;
  for (const PlyElement& e : header.elements) {
    const bool vertex = e.name == "vertex";
    const bool face = e.name == "face";
    int x_at = -1, y_at = -1, z_at = -1, offset = 0;
    bool fixed = true;
    for (const PlyProperty& p : e.properties) {
      if (!p.count_type.empty()) {
        fixed = false;
        continue;
      }
      if (p.type == "float" || p.type == "float32") {
        if (p.name == "x") x_at = offset;
        if (p.name == "y") y_at = offset;
        if (p.name == "z") z_at = offset;
      }
      offset += PlyTypeSize(p.type);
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
      for (const PlyProperty& p : e.properties) {
        const int size = PlyTypeSize(p.type);
        if (p.count_type.empty()) {
          char skip[8];
          if (!in.read(skip, size)) throw std::runtime_error(where + "truncated in element '" + e.name + "'");
          continue;
        }
        char count_bytes[8];
        const int count_size = PlyTypeSize(p.count_type);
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
