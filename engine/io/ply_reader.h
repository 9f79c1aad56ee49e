// Reads the binary little-endian PLY files pipeslam writes (PCL's map/cloud.ply, the surface
// mesh tiles): vertex x, y, z as float (other vertex properties skipped), faces as a list of
// vertex indices. ASCII and big-endian PLY are refused with a message, not misread.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <filesystem>
#include <vector>

namespace pipeslam {

struct PlyMesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<std::array<std::uint32_t, 3>> triangles;  // polygons fanned into triangles
};

// Throws std::runtime_error("<path>: <what is wrong>").
PlyMesh ReadPly(const std::filesystem::path& path);

}  // namespace pipeslam
