// The inner wall of a pipe network as one closed triangle mesh, normals facing the pipe's
// inside: straights as tubes, bends as swept arcs, junctions as the exact union of their
// branches (mitred cuts, see junction_cut.h) so the branches open into each other, and each
// opening closed by a flat disc (where the robots are lowered in). Vertices are shared along
// every seam, so the mesh is watertight by construction; tests check it edge by edge.
#pragma once

#include "core/triangle_mesh.h"
#include "world/world.h"

namespace pipeslam {

struct PipeMeshSettings {
  int segments_around = 48;       // chord error r (1 - cos(pi / n)): 1.1 mm at r = 0.5 m
  double max_section_m = 2.0;     // ring spacing along straights
  double bend_step_deg = 3.0;     // ring spacing along bends
};

TriangleMesh BuildPipeMesh(const PipeNetwork& network, const PipeMeshSettings& settings = {});

}  // namespace pipeslam
