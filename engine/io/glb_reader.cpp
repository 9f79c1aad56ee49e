#include "io/glb_reader.h"

#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

namespace pipeslam {

namespace {

std::uint32_t U32At(const std::string& s, std::size_t at) {
  std::uint32_t v;
  std::memcpy(&v, s.data() + at, 4);
  return v;
}

// The bytes of one accessor of a GLB's BIN chunk, checked against it.
struct AccessorBytes {
  const char* data = nullptr;
  std::size_t count = 0;
  int component_type = 0;
};

AccessorBytes Accessor(const nlohmann::json& gltf, const std::string& bin, std::size_t index,
                       const std::string& type, const std::string& where) {
  const auto& accessors = gltf.at("accessors");
  if (index >= accessors.size())
    throw std::runtime_error(where + "accessor " + std::to_string(index) + " does not exist");
  const auto& a = accessors.at(index);
  if (a.contains("sparse")) throw std::runtime_error(where + "sparse accessors are not read");
  if (a.value("type", std::string()) != type) {
    throw std::runtime_error(where + "accessor " + std::to_string(index) + " is not " + type);
  }
  AccessorBytes out;
  out.count = a.at("count").get<std::size_t>();
  out.component_type = a.at("componentType").get<int>();
  const std::size_t view_index = a.at("bufferView").get<std::size_t>();
  const auto& views = gltf.at("bufferViews");
  if (view_index >= views.size())
    throw std::runtime_error(where + "buffer view " + std::to_string(view_index) +
                             " does not exist");
  const auto& view = views.at(view_index);
  if (view.value("buffer", 0) != 0)
    throw std::runtime_error(where + "a buffer other than the GLB's own is named");
  const std::size_t component = out.component_type == 5126 || out.component_type == 5125 ? 4
                                : out.component_type == 5123                             ? 2
                                : out.component_type == 5121                             ? 1
                                                                                         : 0;
  if (component == 0)
    throw std::runtime_error(where + "component type " + std::to_string(out.component_type) +
                             " is not read");
  const std::size_t element = component * (type == "VEC3" ? 3 : 1);
  if (view.contains("byteStride") && view.at("byteStride").get<std::size_t>() != element) {
    throw std::runtime_error(where + "interleaved (strided) buffer views are not read");
  }
  const std::size_t view_offset = view.value("byteOffset", std::size_t{0});
  const std::size_t view_length = view.at("byteLength").get<std::size_t>();
  const std::size_t offset = a.value("byteOffset", std::size_t{0});
  if (view_offset > bin.size() || view_length > bin.size() - view_offset || offset > view_length ||
      out.count > (view_length - offset) / element) {
    throw std::runtime_error(where + "accessor " + std::to_string(index) + " runs past its buffer");
  }
  out.data = bin.data() + view_offset + offset;
  return out;
}

}  // namespace

FloatMesh ReadGlbMesh(const std::filesystem::path& path) {
  const std::string where = path.string() + ": ";
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(where + "cannot open for reading");
  const std::string glb((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (glb.size() < 20 || U32At(glb, 0) != 0x46546C67u)
    throw std::runtime_error(where + "not a glTF binary (GLB)");
  if (U32At(glb, 4) != 2u)
    throw std::runtime_error(where + "glTF binary version " + std::to_string(U32At(glb, 4)) +
                             " (2 is read)");
  if (U32At(glb, 8) != glb.size()) {
    throw std::runtime_error(where + "truncated or padded: the header says " +
                             std::to_string(U32At(glb, 8)) + " bytes, the file holds " +
                             std::to_string(glb.size()));
  }
  const std::size_t json_bytes = U32At(glb, 12);
  if (U32At(glb, 16) != 0x4E4F534Au || json_bytes > glb.size() - 20) {
    throw std::runtime_error(where + "the first chunk is not a whole JSON chunk");
  }
  nlohmann::json gltf;
  try {
    gltf = nlohmann::json::parse(glb.substr(20, json_bytes));
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(where + "its JSON does not parse: " + e.what());
  }
  std::string bin;
  const std::size_t bin_at = 20 + json_bytes;
  if (glb.size() - bin_at >= 8 && U32At(glb, bin_at + 4) == 0x004E4942u) {
    const std::size_t bin_bytes = U32At(glb, bin_at);
    if (bin_bytes > glb.size() - bin_at - 8)
      throw std::runtime_error(where + "its BIN chunk runs past the file");
    bin = glb.substr(bin_at + 8, bin_bytes);
  }
  FloatMesh mesh;
  try {
    for (const auto& node : gltf.value("nodes", nlohmann::json::array())) {
      for (const char* transform : {"matrix", "translation", "rotation", "scale"}) {
        if (node.contains(transform))
          throw std::runtime_error(where + "node transforms are not read");
      }
    }
    const auto& meshes = gltf.at("meshes");
    if (meshes.size() != 1 || meshes.at(0).at("primitives").size() != 1) {
      throw std::runtime_error(where + "not one mesh of one primitive");
    }
    const auto& primitive = meshes.at(0).at("primitives").at(0);
    if (primitive.value("mode", 4) != 4)
      throw std::runtime_error(where + "the primitive is not a triangle list");
    const AccessorBytes positions = Accessor(
        gltf, bin, primitive.at("attributes").at("POSITION").get<std::size_t>(), "VEC3", where);
    if (positions.component_type != 5126)
      throw std::runtime_error(where + "positions are not 32-bit floats");
    if (!primitive.contains("indices"))
      throw std::runtime_error(where + "the primitive has no indices");
    const AccessorBytes indices =
        Accessor(gltf, bin, primitive.at("indices").get<std::size_t>(), "SCALAR", where);
    if (indices.component_type == 5126) throw std::runtime_error(where + "indices are floats");
    if (indices.count % 3 != 0)
      throw std::runtime_error(where + "the index count is not a multiple of 3");
    mesh.vertices.resize(positions.count);
    for (std::size_t i = 0; i < positions.count; ++i) {
      float g[3];
      std::memcpy(g, positions.data + 12 * i, 12);
      mesh.vertices[i] = Eigen::Vector3f(g[0], -g[2], g[1]);  // y-up glTF -> z-up world
    }
    mesh.triangles.resize(indices.count / 3);
    for (std::size_t i = 0; i < indices.count; ++i) {
      std::uint32_t v = 0;
      if (indices.component_type == 5125)
        std::memcpy(&v, indices.data + 4 * i, 4);
      else if (indices.component_type == 5123) {
        std::uint16_t s;
        std::memcpy(&s, indices.data + 2 * i, 2);
        v = s;
      } else {
        v = static_cast<unsigned char>(indices.data[i]);
      }
      if (v >= positions.count) {
        throw std::runtime_error(where + "index " + std::to_string(v) + " names no vertex (" +
                                 std::to_string(positions.count) + " vertices)");
      }
      mesh.triangles[i / 3][i % 3] = v;
    }
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(where + "not a glTF document this reader knows: " + e.what());
  }
  return mesh;
}

}  // namespace pipeslam
