#include "geometry/route_wall.h"

#include <cmath>

#include "geometry/ray_caster.h"

namespace pipeslam {
namespace {

std::vector<Eigen::Vector3d> SampleMeshByArea(const TriangleMesh& mesh, double spacing_m) {
  // Each triangle gets a barycentric grid fine enough for the spacing along its longest edge.
  std::vector<Eigen::Vector3d> out;
  for (const Eigen::Vector3i& t : mesh.triangles) {
    const Eigen::Vector3d& a = mesh.vertices[t[0]];
    const Eigen::Vector3d& b = mesh.vertices[t[1]];
    const Eigen::Vector3d& c = mesh.vertices[t[2]];
    const double edge = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
    const int n = std::max(1, static_cast<int>(std::ceil(edge / spacing_m)));
    for (int i = 0; i < n; ++i) {
      for (int j = 0; i + j < n; ++j) {
        const double u = (i + 1.0 / 3.0) / n, v = (j + 1.0 / 3.0) / n;
        out.push_back(a + u * (b - a) + v * (c - a));
      }
    }
  }
  return out;
}

}  // namespace

std::vector<Eigen::Vector3d> SampleRouteWall(const WorldGeometry& geometry, double spacing_m) {
  const RoutePath& path = geometry.path;
  if (path.Flat()) return SampleMeshByArea(geometry.mesh, spacing_m);
  std::vector<Eigen::Vector3d> out;
  for (double s = 0.5 * spacing_m; s < path.Length(); s += spacing_m) {
    const PathPoint p = path.At(s);
    const int around = std::max(8, static_cast<int>(std::ceil(2.0 * M_PI * p.radius_m / spacing_m)));
    for (int k = 0; k < around; ++k) {
      const double phi = 2.0 * M_PI * k / around;
      const Eigen::Vector3d dir = std::cos(phi) * p.up + std::sin(phi) * p.left;
      // Beyond 1.2 radii the ray has left through a branch's opening: no wall of this route.
      const auto hit = geometry.caster->Cast({p.center, dir, 1.2 * p.radius_m});
      if (hit) out.push_back(p.center + *hit * dir);
    }
  }
  return out;
}

}  // namespace pipeslam
