// The surface mesh as glTF 2.0 binary tiles with a 3D Tiles 1.1 tileset.json, so that three.js
// (3d-tiles-renderer) or CesiumJS stream a 4 km network instead of loading one giant mesh.
//
// Layout: tiles/tileset.json; tiles/coarse.glb (the whole network, vertex-clustered) as the
// root's content, refined by REPLACE into one child per surface tile (tiles/<name>.glb).
// Coordinates: glTF is y-up, so the GLBs hold (x, z, -y) of the world's z-up metres; 3D Tiles'
// y-up to z-up convention turns them back. Bounding volumes are boxes in the world frame.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "run_scene.h"

namespace pipeslam {

struct TilesetSettings {
  double coarse_cell_m = 0.25;  // vertex clustering for the root's coarse mesh
};

struct TilesetSummary {
  std::size_t tiles = 0;
  std::size_t triangles = 0;         // in the fine tiles
  std::size_t coarse_triangles = 0;
  std::uint64_t bytes = 0;
};

// Writes every file atomically into dir (created); an empty mesh writes a tileset with no
// content so that a viewer shows "nothing mapped" rather than failing. Throws
// std::runtime_error("<path>: ...") when a file cannot be written.
TilesetSummary WriteTileset(const std::vector<SceneMesh>& tiles, const std::filesystem::path& dir,
                            const TilesetSettings& settings = {});

// A mesh as one glTF 2.0 binary (float positions, normals as signed bytes under
// KHR_mesh_quantization, the deviation's colours when the mesh has them; 16-bit indices when every
// vertex number fits, 32-bit otherwise), z-up world to y-up glTF.
std::string EncodeGlb(const SceneMesh& mesh);

// The fine tiles a tileset.json written by WriteTileset lists (the coarse level not included),
// read in its order (io/glb_reader.h), each named after its file. Throws
// std::runtime_error("<path>: ...") for a tileset that does not parse or names a file outside its
// folder.
std::vector<SceneMesh> ReadTilesetMeshes(const std::filesystem::path& tileset_json);

// Vertex clustering: one vertex per cell_m cube (the mean of its vertices), degenerate and
// repeated triangles dropped.
SceneMesh ClusterVertices(const std::vector<SceneMesh>& tiles, double cell_m);

}  // namespace pipeslam
