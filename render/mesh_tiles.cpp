#include "mesh_tiles.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <unordered_map>
#include <unordered_set>

#include "core/atomic_file.h"
#include "io/glb_reader.h"
#include "pipe_fit.h"

namespace pipeslam {

namespace {

struct Box {
  Eigen::Vector3f min = Eigen::Vector3f::Constant(std::numeric_limits<float>::infinity());
  Eigen::Vector3f max = -Eigen::Vector3f::Constant(std::numeric_limits<float>::infinity());
  void Add(const Eigen::Vector3f& p) {
    min = min.cwiseMin(p);
    max = max.cwiseMax(p);
  }
  void Add(const Box& b) {
    min = min.cwiseMin(b.min);
    max = max.cwiseMax(b.max);
  }
  bool Empty() const { return !(min.x() <= max.x()); }
};

Box BoxOf(const SceneMesh& mesh) {
  Box b;
  for (const auto& v : mesh.vertices) b.Add(v);
  return b;
}

// 3D Tiles box: centre, then the three half-axis vectors. A flat tile still gets a small
// thickness so that no viewer divides by zero.
nlohmann::json BoxJson(const Box& b) {
  const Eigen::Vector3f c = 0.5f * (b.min + b.max);
  const Eigen::Vector3f h = (0.5f * (b.max - b.min)).cwiseMax(Eigen::Vector3f::Constant(0.005f));
  return {{"box", {c.x(), c.y(), c.z(), h.x(), 0.0, 0.0, 0.0, h.y(), 0.0, 0.0, 0.0, h.z()}}};
}

void Pad(std::string& s, char with) {
  while (s.size() % 4 != 0) s.push_back(with);
}

template <typename T>
void Append(std::string& bin, const T* data, std::size_t count) {
  bin.append(reinterpret_cast<const char*>(data), count * sizeof(T));
}

void AppendU32(std::string& s, std::uint32_t v) { s.append(reinterpret_cast<const char*>(&v), 4); }

}  // namespace

std::string EncodeGlb(const SceneMesh& mesh) {
  const std::size_t n = mesh.vertices.size();
  std::vector<float> positions(3 * n), normals(3 * n, 0.0f);
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::infinity()), hi = -lo;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f& v = mesh.vertices[i];
    const Eigen::Vector3f g(v.x(), v.z(), -v.y());  // z-up world -> y-up glTF
    std::copy_n(g.data(), 3, &positions[3 * i]);
    lo = lo.cwiseMin(g);
    hi = hi.cwiseMax(g);
  }
  // Area-weighted vertex normals in glTF axes.
  for (const auto& t : mesh.triangles) {
    const Eigen::Map<const Eigen::Vector3f> a(&positions[3 * t[0]]), b(&positions[3 * t[1]]),
        c(&positions[3 * t[2]]);
    const Eigen::Vector3f face = (b - a).cross(c - a);
    for (std::uint32_t k : t) Eigen::Map<Eigen::Vector3f>(&normals[3 * k]) += face;
  }
  // The unit normals as normalized signed bytes (KHR_mesh_quantization), each padded to 4 bytes
  // as glTF aligns vertex attributes: 4 bytes a vertex instead of 12, and a 127th of a unit
  // (under half a degree) is far finer than shading shows.
  std::vector<std::int8_t> packed_normals(4 * n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    Eigen::Map<Eigen::Vector3f> nv(&normals[3 * i]);
    const float len = nv.norm();
    nv = len > 0.0f ? Eigen::Vector3f(nv / len) : Eigen::Vector3f::UnitY();
    for (int k = 0; k < 3; ++k) {
      packed_normals[4 * i + k] =
          static_cast<std::int8_t>(std::clamp(std::lround(127.0f * nv[k]), -127l, 127l));
    }
  }
  std::string bin;
  Append(bin, positions.data(), positions.size());
  const std::size_t normals_at = bin.size();
  Append(bin, packed_normals.data(), packed_normals.size());
  // Vertex colours by the deviation from the fitted pipe, when the mesh has them: glTF's
  // COLOR_0 is linear, so the sRGB scale of the pictures is linearised.
  const bool coloured = mesh.deviation_m.size() == n && n > 0;
  const std::size_t colours_at = bin.size();
  if (coloured) {
    std::vector<std::uint8_t> rgba(4 * n, 255);
    for (std::size_t i = 0; i < n; ++i) {
      const std::array<std::uint8_t, 3> c = DeviationColour(mesh.deviation_m[i]);
      for (int k = 0; k < 3; ++k) {
        const double srgb = c[k] / 255.0;
        const double linear = srgb <= 0.04045 ? srgb / 12.92 : std::pow((srgb + 0.055) / 1.055, 2.4);
        rgba[4 * i + k] = static_cast<std::uint8_t>(std::lround(255.0 * linear));
      }
    }
    Append(bin, rgba.data(), rgba.size());
  }
  // Indices as 16 bits when every vertex number fits (core glTF; the value 65535 is reserved).
  const bool short_indices = n < 65535;
  const std::size_t indices_at = bin.size();
  for (const auto& t : mesh.triangles) {
    if (short_indices) {
      const std::array<std::uint16_t, 3> s = {static_cast<std::uint16_t>(t[0]),
                                              static_cast<std::uint16_t>(t[1]),
                                              static_cast<std::uint16_t>(t[2])};
      Append(bin, s.data(), 3);
    } else {
      Append(bin, t.data(), 3);
    }
  }
  const std::size_t indices_bytes = bin.size() - indices_at;
  Pad(bin, '\0');

  nlohmann::json gltf;
  gltf["asset"] = {{"version", "2.0"}, {"generator", "pipeslam"}};
  gltf["extensionsUsed"] = {"KHR_mesh_quantization"};
  gltf["extensionsRequired"] = {"KHR_mesh_quantization"};
  gltf["scene"] = 0;
  gltf["scenes"] = {{{"nodes", {0}}}};
  gltf["nodes"] = {{{"mesh", 0}, {"name", mesh.name.empty() ? "surface" : mesh.name}}};
  gltf["materials"] = {{{"name", "pipe wall"},
                        {"doubleSided", true},
                        {"pbrMetallicRoughness",
                         {{"baseColorFactor", coloured ? nlohmann::json{1.0, 1.0, 1.0, 1.0}
                                                       : nlohmann::json{0.62, 0.60, 0.55, 1.0}},
                          {"metallicFactor", 0.0},
                          {"roughnessFactor", 0.9}}}}};
  gltf["buffers"] = {{{"byteLength", bin.size()}}};
  gltf["bufferViews"] = {
      {{"buffer", 0}, {"byteOffset", 0}, {"byteLength", normals_at}, {"target", 34962}},
      {{"buffer", 0},
       {"byteOffset", normals_at},
       {"byteLength", colours_at - normals_at},
       {"byteStride", 4},
       {"target", 34962}},
      {{"buffer", 0},
       {"byteOffset", indices_at},
       {"byteLength", indices_bytes},
       {"target", 34963}}};
  if (coloured) {
    gltf["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", colours_at},
                                   {"byteLength", indices_at - colours_at}, {"target", 34962}});
  }
  nlohmann::json position_accessor = {{"bufferView", 0}, {"componentType", 5126}, {"count", n}, {"type", "VEC3"}};
  if (n > 0) {
    position_accessor["min"] = {lo.x(), lo.y(), lo.z()};
    position_accessor["max"] = {hi.x(), hi.y(), hi.z()};
  }
  gltf["accessors"] = {position_accessor,
                       {{"bufferView", 1},
                        {"componentType", 5120},
                        {"normalized", true},
                        {"count", n},
                        {"type", "VEC3"}},
                       {{"bufferView", 2},
                        {"componentType", short_indices ? 5123 : 5125},
                        {"count", 3 * mesh.triangles.size()},
                        {"type", "SCALAR"}}};
  nlohmann::json primitive = {{"attributes", {{"POSITION", 0}, {"NORMAL", 1}}},
                               {"indices", 2}, {"material", 0}, {"mode", 4}};
  if (coloured) {
    gltf["accessors"].push_back({{"bufferView", 3}, {"componentType", 5121}, {"normalized", true},
                                 {"count", n}, {"type", "VEC4"}});
    primitive["attributes"]["COLOR_0"] = 3;
  }
  gltf["meshes"] = nlohmann::json::array({{{"primitives", nlohmann::json::array({primitive})}}});
  std::string json = gltf.dump();
  Pad(json, ' ');

  std::string glb;
  glb.reserve(12 + 8 + json.size() + 8 + bin.size());
  AppendU32(glb, 0x46546C67u);  // "glTF"
  AppendU32(glb, 2u);
  AppendU32(glb, static_cast<std::uint32_t>(12 + 8 + json.size() + 8 + bin.size()));
  AppendU32(glb, static_cast<std::uint32_t>(json.size()));
  AppendU32(glb, 0x4E4F534Au);  // "JSON"
  glb += json;
  AppendU32(glb, static_cast<std::uint32_t>(bin.size()));
  AppendU32(glb, 0x004E4942u);  // "BIN\0"
  glb += bin;
  return glb;
}

std::vector<SceneMesh> ReadTilesetMeshes(const std::filesystem::path& tileset_json) {
  const std::string where = tileset_json.string() + ": ";
  std::ifstream in(tileset_json);
  if (!in) throw std::runtime_error(where + "cannot open for reading");
  std::vector<SceneMesh> tiles;
  try {
    const nlohmann::json tileset = nlohmann::json::parse(in);
    for (const auto& child : tileset.at("root").value("children", nlohmann::json::array())) {
      const std::filesystem::path file = child.at("content").at("uri").get<std::string>();
      if (file.is_absolute() || file.has_parent_path() || file.extension() != ".glb") {
        throw std::runtime_error(where + "tile '" + file.string() +
                                 "' is not a GLB file beside it");
      }
      SceneMesh tile;
      static_cast<FloatMesh&>(tile) = ReadGlbMesh(tileset_json.parent_path() / file);
      tile.name = file.stem().string();
      tiles.push_back(std::move(tile));
    }
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(where + "not a tileset this reader knows: " + e.what());
  }
  return tiles;
}

SceneMesh ClusterVertices(const std::vector<SceneMesh>& tiles, double cell_m) {
  struct KeyHash {
    std::size_t operator()(const std::array<std::int64_t, 3>& k) const {
      return static_cast<std::size_t>(k[0] * 73856093ll ^ k[1] * 19349663ll ^ k[2] * 83492791ll);
    }
  };
  std::unordered_map<std::array<std::int64_t, 3>, std::uint32_t, KeyHash> cell_of;
  std::vector<Eigen::Vector3d> sums;
  std::vector<int> counts;
  std::vector<double> deviation_sums;  // over the cell's vertices that have one
  std::vector<int> deviation_counts;
  bool coloured = !tiles.empty();
  for (const SceneMesh& tile : tiles) coloured = coloured && tile.deviation_m.size() == tile.vertices.size();
  SceneMesh out;
  out.name = "coarse";
  std::unordered_set<std::uint64_t> seen;
  for (const SceneMesh& tile : tiles) {
    std::vector<std::uint32_t> remap(tile.vertices.size());
    for (std::size_t i = 0; i < tile.vertices.size(); ++i) {
      const Eigen::Vector3f& v = tile.vertices[i];
      const std::array<std::int64_t, 3> key = {static_cast<std::int64_t>(std::floor(v.x() / cell_m)),
                                               static_cast<std::int64_t>(std::floor(v.y() / cell_m)),
                                               static_cast<std::int64_t>(std::floor(v.z() / cell_m))};
      const auto [it, added] = cell_of.emplace(key, static_cast<std::uint32_t>(sums.size()));
      if (added) {
        sums.emplace_back(Eigen::Vector3d::Zero());
        counts.push_back(0);
        deviation_sums.push_back(0.0);
        deviation_counts.push_back(0);
      }
      sums[it->second] += v.cast<double>();
      ++counts[it->second];
      if (coloured && std::isfinite(tile.deviation_m[i])) {
        deviation_sums[it->second] += tile.deviation_m[i];
        ++deviation_counts[it->second];
      }
      remap[i] = it->second;
    }
    for (const auto& t : tile.triangles) {
      std::array<std::uint32_t, 3> c = {remap[t[0]], remap[t[1]], remap[t[2]]};
      if (c[0] == c[1] || c[1] == c[2] || c[0] == c[2]) continue;
      // The same triangle from two tiles (or folded onto itself) is kept once, in either winding.
      std::array<std::uint32_t, 3> sorted = c;
      std::sort(sorted.begin(), sorted.end());
      const std::uint64_t h = (static_cast<std::uint64_t>(sorted[0]) * 2654435761ull) ^
                              (static_cast<std::uint64_t>(sorted[1]) << 21) ^
                              (static_cast<std::uint64_t>(sorted[2]) << 42);
      if (!seen.insert(h).second) continue;
      out.triangles.push_back(c);
    }
  }
  out.vertices.resize(sums.size());
  for (std::size_t i = 0; i < sums.size(); ++i) out.vertices[i] = (sums[i] / counts[i]).cast<float>();
  if (coloured) {
    out.deviation_m.resize(sums.size());
    for (std::size_t i = 0; i < sums.size(); ++i) {
      out.deviation_m[i] = deviation_counts[i] > 0 ? static_cast<float>(deviation_sums[i] / deviation_counts[i])
                                                   : std::numeric_limits<float>::quiet_NaN();
    }
  }
  return out;
}

TilesetSummary WriteTileset(const std::vector<SceneMesh>& tiles, const std::filesystem::path& dir,
                            const TilesetSettings& settings) {
  std::filesystem::create_directories(dir);
  TilesetSummary summary;
  Box all;
  nlohmann::json children = nlohmann::json::array();
  for (std::size_t i = 0; i < tiles.size(); ++i) {
    const SceneMesh& tile = tiles[i];
    if (tile.triangles.empty()) continue;
    const std::string name = (tile.name.empty() ? "tile_" + std::to_string(i) : tile.name) + ".glb";
    const std::string glb = EncodeGlb(tile);
    WriteFileAtomically(dir / name, glb);
    const Box box = BoxOf(tile);
    all.Add(box);
    children.push_back({{"boundingVolume", BoxJson(box)}, {"geometricError", 0.0},
                        {"content", {{"uri", name}}}});
    ++summary.tiles;
    summary.triangles += tile.triangles.size();
    summary.bytes += glb.size();
  }
  nlohmann::json root;
  if (all.Empty()) {
    root = {{"boundingVolume", BoxJson(Box{Eigen::Vector3f::Zero(), Eigen::Vector3f::Zero()})},
            {"geometricError", 0.0}, {"refine", "REPLACE"}};
  } else {
    const SceneMesh coarse = ClusterVertices(tiles, settings.coarse_cell_m);
    const std::string glb = EncodeGlb(coarse);
    WriteFileAtomically(dir / "coarse.glb", glb);
    summary.coarse_triangles = coarse.triangles.size();
    summary.bytes += glb.size();
    // The coarse mesh is off the fine one by up to a cell's diagonal.
    root = {{"boundingVolume", BoxJson(all)},
            {"geometricError", settings.coarse_cell_m * std::sqrt(3.0)},
            {"refine", "REPLACE"},
            {"content", {{"uri", "coarse.glb"}}},
            {"children", children}};
  }
  const double extent = all.Empty() ? 1.0 : static_cast<double>((all.max - all.min).norm());
  const nlohmann::json tileset = {
      {"asset", {{"version", "1.1"}, {"generator", "pipeslam"}}},
      {"geometricError", std::max(1.0, extent)},
      {"root", root}};
  const std::string text = tileset.dump(1) + "\n";
  WriteFileAtomically(dir / "tileset.json", text);
  summary.bytes += text.size();
  return summary;
}

}  // namespace pipeslam
