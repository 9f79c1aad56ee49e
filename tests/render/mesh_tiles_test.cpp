// GLB tiles and the 3D Tiles tileset: read back with assimp (an independent reader), every tile
// inside its bounding volume, the tiles together covering the map.
#include "mesh_tiles.h"

#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <gtest/gtest.h>

#include <assimp/Importer.hpp>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "golden_scene.h"
#include "io/glb_reader.h"
#include "pipe_fit.h"

namespace pipeslam {
namespace {

// The golden pipe's wall cut into 5 m tiles along x and y, as the surface mesher would.
std::vector<SceneMesh> CutIntoTiles(const SceneMesh& mesh, double tile_m) {
  std::map<std::array<int, 3>, SceneMesh> tiles;
  std::map<std::array<int, 3>, std::map<std::uint32_t, std::uint32_t>> remap;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3f c = (mesh.vertices[t[0]] + mesh.vertices[t[1]] + mesh.vertices[t[2]]) / 3.0f;
    const std::array<int, 3> key = {static_cast<int>(std::floor(c.x() / tile_m)),
                                    static_cast<int>(std::floor(c.y() / tile_m)),
                                    static_cast<int>(std::floor(c.z() / tile_m))};
    SceneMesh& tile = tiles[key];
    tile.name = "tile_" + std::to_string(key[0]) + "_" + std::to_string(key[1]) + "_" + std::to_string(key[2]);
    std::array<std::uint32_t, 3> local{};
    for (int k = 0; k < 3; ++k) {
      auto [it, added] = remap[key].emplace(t[k], static_cast<std::uint32_t>(tile.vertices.size()));
      if (added) tile.vertices.push_back(mesh.vertices[t[k]]);
      local[k] = it->second;
    }
    tile.triangles.push_back(local);
  }
  std::vector<SceneMesh> out;
  for (auto& [key, tile] : tiles) out.push_back(std::move(tile));
  return out;
}

struct Box {
  Eigen::Vector3d center, half;
  bool Contains(const Eigen::Vector3d& p, double margin) const {
    return ((p - center).cwiseAbs() - half).maxCoeff() <= margin;
  }
};

Box ReadBox(const nlohmann::json& volume) {
  const auto& b = volume.at("box");
  EXPECT_EQ(b.size(), 12u);
  // Axis-aligned boxes: the half-axes are diagonal.
  EXPECT_EQ(b[4].get<double>(), 0.0);
  EXPECT_EQ(b[5].get<double>(), 0.0);
  return {Eigen::Vector3d(b[0].get<double>(), b[1].get<double>(), b[2].get<double>()),
          Eigen::Vector3d(b[3].get<double>(), b[7].get<double>(), b[11].get<double>())};
}

// assimp's view of a GLB, back in the world's z-up frame.
std::vector<Eigen::Vector3d> ReadGlbVertices(const std::filesystem::path& path, std::size_t* faces) {
  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFile(path.string(), 0);
  EXPECT_NE(scene, nullptr) << path << ": " << importer.GetErrorString();
  std::vector<Eigen::Vector3d> vertices;
  *faces = 0;
  if (!scene) return vertices;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* mesh = scene->mMeshes[m];
    EXPECT_TRUE(mesh->HasNormals());
    *faces += mesh->mNumFaces;
    for (unsigned i = 0; i < mesh->mNumVertices; ++i) {
      const aiVector3D& v = mesh->mVertices[i];
      vertices.emplace_back(v.x, -v.z, v.y);  // glTF y-up -> z-up
    }
  }
  return vertices;
}

TEST(MeshTiles, GlbReadsBackWithAssimp) {
  const auto dir = std::filesystem::temp_directory_path() / "pipeslam_glb_test";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const SceneMesh mesh = testing::MakeGoldenScene(true).mesh_tiles[0];
  const std::string glb = EncodeGlb(mesh);
  EXPECT_EQ(glb.size() % 4, 0u);
  EXPECT_EQ(glb.substr(0, 4), "glTF");
  std::ofstream(dir / "wall.glb", std::ios::binary) << glb;
  std::size_t faces = 0;
  const auto vertices = ReadGlbVertices(dir / "wall.glb", &faces);
  ASSERT_EQ(vertices.size(), mesh.vertices.size());
  EXPECT_EQ(faces, mesh.triangles.size());
  for (std::size_t i = 0; i < vertices.size(); i += 97) {
    EXPECT_LT((vertices[i] - mesh.vertices[i].cast<double>()).norm(), 1e-5) << i;
  }
  std::filesystem::remove_all(dir);
}

TEST(MeshTiles, TilesetBoundsEveryTileAndCoversTheMap) {
  const auto dir = std::filesystem::temp_directory_path() / "pipeslam_tileset_test";
  std::filesystem::remove_all(dir);
  const RunScene scene = testing::MakeGoldenScene(true);
  const std::vector<SceneMesh> tiles = CutIntoTiles(scene.mesh_tiles[0], 5.0);
  ASSERT_GE(tiles.size(), 5u);
  const TilesetSummary summary = WriteTileset(tiles, dir);
  EXPECT_EQ(summary.tiles, tiles.size());
  EXPECT_EQ(summary.triangles, scene.mesh_tiles[0].triangles.size());
  EXPECT_GT(summary.coarse_triangles, 0u);
  EXPECT_LT(summary.coarse_triangles, summary.triangles);

  std::ifstream in(dir / "tileset.json");
  const auto tileset = nlohmann::json::parse(in);
  EXPECT_EQ(tileset["asset"]["version"], "1.1");
  const auto& root = tileset["root"];
  EXPECT_EQ(root["content"]["uri"], "coarse.glb");
  EXPECT_EQ(root["refine"], "REPLACE");
  EXPECT_GT(tileset["geometricError"].get<double>(), root["geometricError"].get<double>());
  const Box root_box = ReadBox(root["boundingVolume"]);
  std::size_t faces = 0;
  for (const auto& v : ReadGlbVertices(dir / "coarse.glb", &faces)) EXPECT_TRUE(root_box.Contains(v, 1e-4));
  EXPECT_EQ(faces, summary.coarse_triangles);

  ASSERT_EQ(root["children"].size(), tiles.size());
  std::vector<Box> boxes;
  std::size_t all_faces = 0;
  for (const auto& child : root["children"]) {
    EXPECT_EQ(child["geometricError"].get<double>(), 0.0);
    const Box box = ReadBox(child["boundingVolume"]);
    for (int k = 0; k < 3; ++k) EXPECT_LE(std::abs(box.center[k] - root_box.center[k]) + box.half[k], root_box.half[k] + 1e-4);
    const auto vertices = ReadGlbVertices(dir / child["content"]["uri"].get<std::string>(), &faces);
    all_faces += faces;
    ASSERT_FALSE(vertices.empty());
    for (const auto& v : vertices) ASSERT_TRUE(box.Contains(v, 1e-4)) << child["content"]["uri"];
    boxes.push_back(box);
  }
  EXPECT_EQ(all_faces, summary.triangles);
  // Every map point (the wall with 2 cm noise) is inside some tile's box, within the noise.
  std::size_t covered = 0;
  for (const auto& p : scene.map_points) {
    for (const Box& b : boxes) {
      if (b.Contains(p.cast<double>(), 0.08)) {
        ++covered;
        break;
      }
    }
  }
  EXPECT_EQ(covered, scene.map_points.size());
  std::filesystem::remove_all(dir);
}

// A run with pictures keeps its surface as the GLB tiles alone, so the tiles must give back the
// mesh they were made from: every position and triangle exactly, with 16- and 32-bit indices.
TEST(MeshTiles, TilesReadBackAsTheMeshTheyWereMadeFrom) {
  const auto dir = std::filesystem::temp_directory_path() / "pipeslam_glb_readback_test";
  std::filesystem::remove_all(dir);
  const RunScene scene = testing::MakeGoldenScene(true);
  std::vector<SceneMesh> tiles = CutIntoTiles(scene.mesh_tiles[0], 5.0);
  ASSERT_GE(tiles.size(), 5u);
  // One tile past 65 534 vertices, so that its indices are 32-bit.
  SceneMesh big;
  big.name = "tile_big";
  for (std::uint32_t i = 0; i < 70000; ++i) {
    big.vertices.emplace_back(0.001f * static_cast<float>(i),
                              -3.25f + 1e-6f * static_cast<float>(i), 7.5f);
    if (i >= 2) big.triangles.push_back({i - 2, i - 1, i});
  }
  tiles.push_back(big);
  WriteTileset(tiles, dir);
  const std::vector<SceneMesh> back = ReadTilesetMeshes(dir / "tileset.json");
  ASSERT_EQ(back.size(), tiles.size());
  for (std::size_t t = 0; t < tiles.size(); ++t) {
    EXPECT_EQ(back[t].name, tiles[t].name);
    ASSERT_EQ(back[t].vertices.size(), tiles[t].vertices.size()) << tiles[t].name;
    for (std::size_t i = 0; i < tiles[t].vertices.size(); ++i) {
      ASSERT_EQ(back[t].vertices[i], tiles[t].vertices[i]) << tiles[t].name << " vertex " << i;
    }
    EXPECT_EQ(back[t].triangles, tiles[t].triangles) << tiles[t].name;
  }

  // A damaged tile is refused with its name and the problem.
  const auto expect_refused = [&](const std::string& bytes, const std::string& problem) {
    const auto path = dir / "damaged.glb";
    std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
    try {
      ReadGlbMesh(path);
      ADD_FAILURE() << "accepted: " << problem;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(path.string() + ": "), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(problem), std::string::npos) << e.what();
    }
  };
  const std::string good = EncodeGlb(tiles[0]);
  expect_refused(good.substr(0, good.size() - 100), "truncated");
  expect_refused("not a glb file at all, just text", "not a glTF binary");
  std::string bad_index = good;
  // The first index (16-bit: the tile is small) made to point past the vertices.
  std::uint32_t json_bytes = 0;
  std::memcpy(&json_bytes, good.data() + 12, 4);
  const auto gltf = nlohmann::json::parse(good.substr(20, json_bytes));
  const auto& indices = gltf["accessors"][gltf["meshes"][0]["primitives"][0]["indices"].get<int>()];
  const auto& view = gltf["bufferViews"][indices["bufferView"].get<int>()];
  const std::size_t at = 20 + json_bytes + 8 + view["byteOffset"].get<std::size_t>();
  const std::uint16_t past = 65000;
  std::memcpy(bad_index.data() + at, &past, 2);
  expect_refused(bad_index, "names no vertex");
  std::string bad_json = good;
  bad_json[20] = '[';
  expect_refused(bad_json, "its JSON does not parse");
  std::string no_mesh = good;  // JSON that parses, with no mesh in it
  no_mesh.replace(20, json_bytes, "{}" + std::string(json_bytes - 2, ' '));
  expect_refused(no_mesh, "not a glTF document this reader knows");
  // A tileset that names a file outside its folder.
  std::ofstream(dir / "outside.json")
      << R"({"root": {"children": [{"content": {"uri": "../x.glb"}}]}})";
  EXPECT_THROW(ReadTilesetMeshes(dir / "outside.json"), std::runtime_error);
  std::filesystem::remove_all(dir);
}

TEST(MeshTiles, EmptyMeshWritesAnEmptyTileset) {
  const auto dir = std::filesystem::temp_directory_path() / "pipeslam_tileset_empty";
  std::filesystem::remove_all(dir);
  const TilesetSummary summary = WriteTileset({}, dir);
  EXPECT_EQ(summary.tiles, 0u);
  std::ifstream in(dir / "tileset.json");
  const auto tileset = nlohmann::json::parse(in);
  EXPECT_FALSE(tileset["root"].contains("content"));
  EXPECT_FALSE(std::filesystem::exists(dir / "coarse.glb"));
  std::filesystem::remove_all(dir);
}

TEST(MeshTiles, VertexClusteringDropsDegenerateTriangles) {
  const SceneMesh mesh = testing::MakeGoldenScene(true).mesh_tiles[0];
  const SceneMesh coarse = ClusterVertices({mesh}, 0.3);
  EXPECT_LT(coarse.vertices.size(), mesh.vertices.size());
  EXPECT_GT(coarse.triangles.size(), 0u);
  for (const auto& t : coarse.triangles) {
    EXPECT_TRUE(t[0] != t[1] && t[1] != t[2] && t[0] != t[2]);
    for (auto k : t) EXPECT_LT(k, coarse.vertices.size());
  }
  // The clustered wall stays on the pipe: every vertex within a cell of the 0.5 m radius.
  for (const auto& v : coarse.vertices) {
    if (v.x() > 0.5 && v.x() < 11.5) {
      EXPECT_NEAR(std::hypot(v.y(), v.z()), 0.5, 0.3);
    }
  }
}

// The tiles carry each vertex's deviation from the pipe fitted to the map (not to the truth), so
// that the browser's 3D view shows a deposit: the golden wall's mesh is pushed 5 cm inwards at
// the invert between 4 and 6 m while its map points stay where they were.
TEST(MeshTiles, VerticesAreColouredByTheirDeviationFromThePipeFittedToTheMap) {
  const RunScene scene = testing::MakeGoldenScene(true);
  std::vector<SceneMesh> tiles = CutIntoTiles(scene.mesh_tiles[0], 5.0);
  auto in_deposit = [](const Eigen::Vector3f& v) { return v.x() > 4.0f && v.x() < 6.0f && v.y() > -1.0f && v.y() < 1.0f && v.z() < -0.4f; };
  for (SceneMesh& tile : tiles) {
    for (Eigen::Vector3f& v : tile.vertices) {
      if (in_deposit(v)) v = Eigen::Vector3f(v.x(), 0.9f * v.y(), 0.9f * v.z());
    }
  }
  MeasureTilesAgainstThePipe(scene, tiles);
  std::size_t deposit = 0, wall = 0, unknown = 0;
  double worst_wall = 0.0;
  for (const SceneMesh& tile : tiles) {
    ASSERT_EQ(tile.deviation_m.size(), tile.vertices.size());
    for (std::size_t i = 0; i < tile.vertices.size(); ++i) {
      const float d = tile.deviation_m[i];
      if (!std::isfinite(d)) {
        ++unknown;
        continue;
      }
      if (in_deposit(Eigen::Vector3f(tile.vertices[i].x(), tile.vertices[i].y() / 0.9f, tile.vertices[i].z() / 0.9f)) &&
          std::hypot(tile.vertices[i].y(), tile.vertices[i].z()) < 0.47f) {
        EXPECT_NEAR(d, -0.05, 0.01) << tile.vertices[i].transpose();
        ++deposit;
      } else {
        worst_wall = std::max(worst_wall, std::abs(static_cast<double>(d)));
        ++wall;
      }
    }
  }
  EXPECT_GE(deposit, 10u);
  EXPECT_LT(worst_wall, 0.015);  // the map's noise is 2 cm a point; the fit's radius is unbiased
  EXPECT_LT(unknown, (deposit + wall) / 20);  // the pipe's ends only

  // In the GLB: COLOR_0, blue over the deposit, green on the wall.
  const auto dir = std::filesystem::temp_directory_path() / "pipeslam_glb_colour_test";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  for (const SceneMesh& tile : tiles) {
    std::ofstream(dir / "tile.glb", std::ios::binary) << EncodeGlb(tile);
    Assimp::Importer importer;
    const aiScene* read = importer.ReadFile((dir / "tile.glb").string(), 0);
    ASSERT_NE(read, nullptr) << importer.GetErrorString();
    const aiMesh* mesh = read->mMeshes[0];
    ASSERT_TRUE(mesh->HasVertexColors(0));
    ASSERT_EQ(mesh->mNumVertices, tile.vertices.size());
    for (unsigned i = 0; i < mesh->mNumVertices; ++i) {
      const aiColor4D c = mesh->mColors[0][i];
      const float d = tile.deviation_m[i];
      if (!std::isfinite(d)) continue;
      if (d < -0.04f) {
        EXPECT_GT(c.b, 2.0f * c.r) << d;
      }
      if (std::abs(d) < 0.01f) {
        EXPECT_GT(c.g, c.r) << d;
      }
    }
  }
  std::filesystem::remove_all(dir);
  EXPECT_EQ(DeviationColour(std::nan("")), (std::array<std::uint8_t, 3>{140, 140, 140}));
  EXPECT_EQ(DeviationColour(-1.0), (std::array<std::uint8_t, 3>{0, 0, 255}));
  EXPECT_EQ(DeviationColour(1.0), (std::array<std::uint8_t, 3>{255, 0, 0}));
}

}  // namespace
}  // namespace pipeslam
