#include "core/lidar_geometry.h"

#include <algorithm>
#include <cmath>

namespace pipeslam {

Eigen::Vector3d LidarBeamDirection(const LidarIntrinsics& lidar, int channel, int column) {
  const double elevation_deg =
      lidar.fov_low_deg +
      (lidar.fov_high_deg - lidar.fov_low_deg) * channel / std::max(1, lidar.channels - 1);
  const double el = elevation_deg * M_PI / 180.0;
  const double az = 2.0 * M_PI * column / lidar.columns;
  return {std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el)};
}

}  // namespace pipeslam
