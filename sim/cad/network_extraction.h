// The drivable network of a pipe mesh from its geometry alone (CAD files ship no centreline).
// The stages, each a function in network_extraction.cpp:
//  1. MeasureBore: the bore's size from rays cast across the wall along the triangles' normals
//     (the open ends capped first, faces written twice marked two-sided: PrepareSurfaces);
//  2. BoreVoxels: the bore as voxels whose rays (26 directions) nearly all meet the wall from
//     the inside: the material between a modelled wall's two surfaces sees back faces, the
//     outside sees the sky;
//  3. Thin: distance-ordered homotopic thinning of those voxels to a one-voxel skeleton
//     (simple-point test, 26/6 connectivity), ends kept;
//  4. SkeletonGraph, PruneSkeleton: the skeleton as a graph (ends, junctions by degree), spurs,
//     twin ends and junction knots taken out;
//  5. RecentreBranches: each branch re-centred on its cross-sections (in-plane rays: centroid
//     of the wall hits, width, height);
//  6. StraightsAndBends: the ends walked out to where the bore opens, each branch simplified to
//     straights with bends (radius from the arc's offset to the corner of the fitted straights,
//     refined by a circle fit), junctions where their straights meet.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/triangle_mesh.h"

namespace pipeslam {

struct ExtractionSettings {
  double cells_across_bore = 10.0;   // voxel size = bore diameter / this
  std::size_t max_cells = 60000000;  // larger grids are refused with the reason
  double spur_factor = 1.0;          // branches from an end shorter than this x bore are noise
  double simplify_factor = 0.08;     // Douglas-Peucker tolerance x bore diameter
  double round_tolerance = 0.1;      // profile spread (farthest - nearest) / radius below this: round
};

struct ExtractedNode {
  std::string type;  // opening, bend, tee, four-way (or "junction-N" for other degrees)
  Eigen::Vector3d world_p = Eigen::Vector3d::Zero();
  double bend_radius_m = 0.0;
};

struct ExtractedPipe {
  int from = -1, to = -1;
  double inner_diameter_m = 0.0;   // 2 x median distance from the centreline to the wall
  double min_inner_m = 0.0;        // smallest clear width along it
  double width_m = 0.0, height_m = 0.0;  // median profile extents (horizontal, vertical)
  double floor_below_axis_m = 0.0;       // centreline down to the lowest wall point
  bool circular = true;                  // false: a vault, an egg, a box culvert
};

struct ExtractedNetwork {
  std::vector<ExtractedNode> nodes;
  std::vector<ExtractedPipe> pipes;
  double bore_diameter_m = 0.0;    // estimate used for the voxel size
  double cell_m = 0.0;
  double centreline_length_m = 0.0;
  std::size_t bore_cells = 0, skeleton_cells = 0;
  std::size_t two_sided_triangles = 0;  // faces written twice, once per side
  std::size_t capped_ends_triangles = 0; // caps over open ends, for the bore test only
};

// Throws std::runtime_error with the reason when no network can be found (no bore, grid too
// large).
ExtractedNetwork ExtractPipeNetwork(const TriangleMesh& mesh, const ExtractionSettings& settings = {});

}  // namespace pipeslam
