// Samples of the true inner wall along a route, for the map's coverage figure. In pipes: rings
// around the centreline, each sample where a ray from the centre meets the true mesh (so the
// openings of a junction's side branches are not counted as wall). In a room: the whole mesh,
// sampled evenly by area.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "geometry/world_geometry.h"

namespace pipeslam {

std::vector<Eigen::Vector3d> SampleRouteWall(const WorldGeometry& geometry, double spacing_m);

}  // namespace pipeslam
