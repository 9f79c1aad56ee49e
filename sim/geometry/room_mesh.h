// The room world as triangles: the room box with normals facing inwards, and each object as a
// closed surface with normals facing out. Every piece is closed on its own.
#pragma once

#include "core/triangle_mesh.h"
#include "world/world.h"

namespace pipeslam {

TriangleMesh BuildRoomMesh(const Room& room, int segments_around = 48);

}  // namespace pipeslam
