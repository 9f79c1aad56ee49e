// Reads the binary little-endian PLY files pipeslam writes (PCL's map/cloud.ply, the surface
// mesh tiles): vertex x, y, z as float (other vertex properties skipped), faces as a list of
// vertex indices. ASCII and big-endian PLY are refused with a message, not misread.
#pragma once

#include <filesystem>

#include "core/triangle_mesh.h"

namespace pipeslam {

// Polygons are fanned into triangles. Throws std::runtime_error("<path>: <what is wrong>").
FloatMesh ReadPly(const std::filesystem::path& path);

}  // namespace pipeslam
