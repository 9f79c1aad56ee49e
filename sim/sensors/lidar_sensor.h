// A VLP-16-like spinning LiDAR on the Leader: 16 channels, 1800 columns per 0.1 s sweep, each
// column fired at its own time from the pose the robot has then (so a moving robot's sweep is
// skewed, as on the real sensor). Rays are cast against the world mesh in one batch per sweep.
// Not modelled: intensity, beam divergence, dual returns, the Follower as an obstacle.
#pragma once

#include <functional>
#include <vector>

#include "core/lidar_geometry.h"
#include "core/robot_calibration.h"
#include "core/types.h"
#include "geometry/ray_caster.h"
#include "sensors/random_stream.h"
#include "sensors/sensor_settings.h"

namespace pipeslam {

class LidarSensor {
 public:
  LidarSensor(const LidarSettings& settings, const RobotCalibration& robot, RandomStream rng);
  // pose_at(t) gives the true body pose at any time within the sweep.
  LidarScan Sweep(double start_s, const std::function<Pose3(double)>& pose_at,
                  const RayCaster& caster);
  // Unit direction of (channel, column) in the sensor frame (axes as the body's).
  Eigen::Vector3d Direction(int channel, int column) const;
  long RaysCast() const { return rays_cast_; }

 private:
  LidarSettings settings_;
  RobotCalibration robot_;
  RandomStream rng_;
  LidarBeamTable beams_;
  long rays_cast_ = 0;
  // A sweep's rays, their slots in the scan and their ranges, kept between sweeps (fresh
  // buffers for each sweep cost their page faults every time).
  std::vector<Ray> rays_;
  std::vector<std::size_t> slot_;
  std::vector<double> ranges_;
};

}  // namespace pipeslam
