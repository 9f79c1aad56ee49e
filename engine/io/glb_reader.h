// A triangle mesh back from a glTF 2.0 binary (GLB), as render/mesh_tiles.cpp writes the surface
// tiles: the run's only copy of its surface when it writes pictures, so `render` and the interior
// view read it from here.
#pragma once

#include <filesystem>

#include "core/triangle_mesh.h"

namespace pipeslam {

// The positions in the world's z-up frame (glTF's y-up turned back) and the triangles, exactly as
// they were encoded; other attributes (normals, colours) are not read. Reads any GLB with one
// triangle-list primitive, 32-bit float positions and 8-, 16- or 32-bit indices, and refuses the
// rest (node transforms, sparse or strided accessors, other modes, external buffers) with
// std::runtime_error("<path>: <problem>"), as it does a damaged or truncated file.
FloatMesh ReadGlbMesh(const std::filesystem::path& path);

}  // namespace pipeslam
