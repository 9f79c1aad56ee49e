#include "core/lidar_geometry.h"

#include <algorithm>
#include <cmath>

namespace pipeslam {

namespace {

double Elevation(const LidarIntrinsics& lidar, int channel) {
  const double elevation_deg =
      lidar.fov_low_deg +
      (lidar.fov_high_deg - lidar.fov_low_deg) * channel / std::max(1, lidar.channels - 1);
  return elevation_deg * M_PI / 180.0;
}

double Azimuth(const LidarIntrinsics& lidar, int column) { return 2.0 * M_PI * column / lidar.columns; }

}  // namespace

Eigen::Vector3d LidarBeamDirection(const LidarIntrinsics& lidar, int channel, int column) {
  const double el = Elevation(lidar, channel);
  const double az = Azimuth(lidar, column);
  return {std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el)};
}

LidarBeamTable::LidarBeamTable(const LidarIntrinsics& lidar) {
  for (int ch = 0; ch < lidar.channels; ++ch) {
    cos_el_.push_back(std::cos(Elevation(lidar, ch)));
    sin_el_.push_back(std::sin(Elevation(lidar, ch)));
  }
  for (int c = 0; c < lidar.columns; ++c) {
    cos_az_.push_back(std::cos(Azimuth(lidar, c)));
    sin_az_.push_back(std::sin(Azimuth(lidar, c)));
  }
}

const LidarBeamTable& BeamTableFor(std::optional<LidarBeamTable>& cache, const LidarIntrinsics& lidar,
                                   int channels, int columns) {
  if (!cache || cache->Channels() != channels || cache->Columns() != columns) {
    LidarIntrinsics layout = lidar;
    layout.channels = channels;
    layout.columns = columns;
    cache.emplace(layout);
  }
  return *cache;
}

}  // namespace pipeslam
