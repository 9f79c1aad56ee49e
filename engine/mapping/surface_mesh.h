// The pipe's inner surface reconstructed from the point map, tile by tile, so a 4 km network
// never needs one giant mesh.
//
// Method: every map point gets a normal (PCA of its neighbours, turned towards the nearest
// sensor position, i.e. into the free space). On a grid of `cell_m` the signed distance to the
// local tangent planes of the nearest points is evaluated near the data, and its zero set is
// extracted with marching tetrahedra (six per cube, split along the main diagonal, so there are
// no ambiguous cases). Triangles face the free space. Vertices on a shared grid edge are shared,
// so the mesh is watertight wherever the data is. An optional vertex-clustering pass decimates.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <filesystem>
#include <vector>

#include "core/triangle_mesh.h"

namespace pipeslam {

struct SurfaceMeshSettings {
  double cell_m = 0.125;        // grid spacing of the distance field (tile_m a multiple)
  double tile_m = 10.0;         // tiles are cubes of this size, aligned to the world axes
  int normal_neighbours = 12;
  double max_gap_m = 0.2;       // no surface where the nearest point is farther than this
  double decimate_cell_m = 0.0; // vertex clustering cell; 0 keeps the full mesh
  unsigned threads = 2;         // normals and tiles are shared out (the result does not depend on it)
};

struct SurfaceTile : FloatMesh {
  std::array<int, 3> index{};   // tile coordinates (floor(x / tile_m), ...)
  Eigen::Vector3f min = Eigen::Vector3f::Zero(), max = Eigen::Vector3f::Zero();  // of its vertices
  double Area() const;
};

// viewpoints: sensor positions along the trajectory (to orient the normals).
std::vector<SurfaceTile> ReconstructSurface(const std::vector<Eigen::Vector3f>& points,
                                            const std::vector<Eigen::Vector3f>& viewpoints,
                                            const SurfaceMeshSettings& settings);

// Binary little-endian PLY, written atomically.
void WriteTilePly(const SurfaceTile& tile, const std::filesystem::path& path);

}  // namespace pipeslam
