// What the map builder publishes while a mission runs: after each scan, the region that changed
// and the points that are new to the map (one per newly occupied voxel). The renderer and the
// web stream subscribe; nothing here knows about either.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <vector>

namespace pipeslam {

struct MapIncrement {
  double stamp_s = 0.0;
  long scan_index = 0;
  Eigen::Vector3f region_min = Eigen::Vector3f::Zero();  // bounding box of the new points
  Eigen::Vector3f region_max = Eigen::Vector3f::Zero();
  std::vector<Eigen::Vector3f> new_points;
  std::size_t total_points = 0;  // map size after this increment
};

class MapListener {
 public:
  virtual ~MapListener() = default;
  virtual void OnMapIncrement(const MapIncrement& increment) = 0;
};

}  // namespace pipeslam
