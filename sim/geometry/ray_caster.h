// Ray casting against a world mesh with Embree 3. Coordinates are shifted to a local origin
// (the mesh's centre) before they reach Embree's float arithmetic, so a 4 km network keeps
// sub-millimetre precision. Thread-safe for queries once built.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <vector>

#include "core/triangle_mesh.h"

namespace pipeslam {

struct Ray {
  Eigen::Vector3d origin;
  Eigen::Vector3d direction;  // unit
  double max_range_m;
};

class RayCaster {
 public:
  explicit RayCaster(const TriangleMesh& mesh);
  ~RayCaster();
  RayCaster(const RayCaster&) = delete;
  RayCaster& operator=(const RayCaster&) = delete;

  // Distance to the first hit, if any, within max_range_m.
  std::optional<double> Cast(const Ray& ray) const;
  // The first hit with the triangle it is on (to tell front faces from back faces).
  struct Hit {
    double distance_m;
    int triangle;
  };
  std::optional<Hit> CastHit(const Ray& ray) const;
  // Distances for many rays at once (Embree's stream path); negative = no hit.
  void CastMany(const std::vector<Ray>& rays, std::vector<double>& ranges) const;
  // Batch form for hot loops: origin shared, directions given as floats in world axes.
  void CastFan(const Eigen::Vector3d& origin, const std::vector<Eigen::Vector3f>& directions,
               float max_range_m, std::vector<float>& ranges) const;
  // True when the open segment from a to b crosses the mesh.
  bool Blocked(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pipeslam
