// Beam layout of a spinning multi-channel LiDAR (Velodyne VLP-16: 16 channels from -15 to +15
// deg elevation in 2 deg steps, 1800 columns per turn at 10 Hz). The simulator casts its rays
// along these directions and the mapper projects the ranges back along the same ones, so the
// two can never disagree about where a beam points.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <vector>

namespace pipeslam {

struct LidarIntrinsics {
  int channels = 16;
  int columns = 1800;
  double fov_low_deg = -15.0;
  double fov_high_deg = 15.0;
  double sigma_m = 0.03;  // VLP-16 datasheet: range accuracy up to +-3 cm, taken as 1 sigma
};

// Unit direction of (channel, column) in the sensor frame (axes as the body's: x forward,
// z up; column 0 looks along x, columns turn counter-clockwise seen from above).
Eigen::Vector3d LidarBeamDirection(const LidarIntrinsics& lidar, int channel, int column);

// Every beam's direction at once, for projecting whole sweeps: LidarBeamDirection(lidar, ch, c)
// is At(ch, c) (the trigonometry done per channel and per column, not per beam).
class LidarBeamTable {
 public:
  explicit LidarBeamTable(const LidarIntrinsics& lidar);
  int Channels() const { return static_cast<int>(cos_el_.size()); }
  int Columns() const { return static_cast<int>(cos_az_.size()); }
  Eigen::Vector3d At(int channel, int column) const {
    return {cos_el_[channel] * cos_az_[column], cos_el_[channel] * sin_az_[column], sin_el_[channel]};
  }

 private:
  std::vector<double> cos_el_, sin_el_, cos_az_, sin_az_;
};

// The beam table of a sweep's layout (a world may change the channels or columns), kept in
// `cache` and rebuilt only when the layout changes; the rest of the intrinsics from `lidar`.
const LidarBeamTable& BeamTableFor(std::optional<LidarBeamTable>& cache, const LidarIntrinsics& lidar,
                                   int channels, int columns);

}  // namespace pipeslam
