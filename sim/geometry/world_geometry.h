// Everything the simulator derives from a world once: the wall mesh, the mission route's
// drivable path, the openings (GPS is heard only there) and a ray caster over the mesh.
#pragma once

#include <memory>
#include <vector>

#include "core/triangle_mesh.h"
#include "geometry/ray_caster.h"
#include "geometry/route_path.h"
#include "world/world.h"

namespace pipeslam {

struct WorldGeometry {
  TriangleMesh mesh;
  RoutePath path;
  std::vector<Eigen::Vector3d> openings;
  std::unique_ptr<RayCaster> caster;

  static WorldGeometry Build(const World& world);
};

}  // namespace pipeslam
