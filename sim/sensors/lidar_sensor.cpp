#include "sensors/lidar_sensor.h"

#include <cmath>

#include "core/lidar_geometry.h"

namespace pipeslam {

namespace {

LidarIntrinsics IntrinsicsOf(const LidarSettings& settings) {
  LidarIntrinsics intrinsics;
  intrinsics.channels = settings.channels;
  intrinsics.columns = settings.columns;
  intrinsics.fov_low_deg = settings.fov_low_deg;
  intrinsics.fov_high_deg = settings.fov_high_deg;
  return intrinsics;
}

}  // namespace

LidarSensor::LidarSensor(const LidarSettings& settings, const RobotCalibration& robot,
                         RandomStream rng)
    : settings_(settings), robot_(robot), rng_(std::move(rng)), beams_(IntrinsicsOf(settings)) {}

Eigen::Vector3d LidarSensor::Direction(int channel, int column) const {
  return beams_.At(channel, column);
}

LidarScan LidarSensor::Sweep(double start_s, const std::function<Pose3(double)>& pose_at,
                             const RayCaster& caster) {
  LidarScan scan;
  scan.stamp_s = start_s;
  scan.channels = settings_.channels;
  scan.columns = settings_.columns;
  scan.column_period_s = settings_.sweep_period_s / settings_.columns;
  const std::size_t beams = static_cast<std::size_t>(settings_.channels) * settings_.columns;
  std::vector<Ray> rays;
  rays.reserve(beams);
  std::vector<std::size_t> slot;
  slot.reserve(beams);
  for (int c = 0; c < settings_.columns; ++c) {
    const Pose3 pose = pose_at(start_s + c * scan.column_period_s);
    const Eigen::Vector3d origin = pose.ToWorld(robot_.body_p_lidar);
    for (int ch = 0; ch < settings_.channels; ++ch) {
      rays.push_back({origin, pose.world_q_body * Direction(ch, c), settings_.max_range_m});
      slot.push_back(static_cast<std::size_t>(ch) * settings_.columns + c);
    }
  }
  std::vector<double> ranges;
  caster.CastMany(rays, ranges);
  rays_cast_ += static_cast<long>(rays.size());
  scan.range_2mm.assign(beams, 0);
  for (std::size_t i = 0; i < ranges.size(); ++i) {
    if (ranges[i] < 0.0) continue;
    const double noisy = ranges[i] + rng_.Normal(settings_.sigma_m);
    if (noisy < settings_.min_range_m || noisy > settings_.max_range_m) continue;
    scan.range_2mm[slot[i]] = static_cast<std::uint16_t>(std::lround(noisy / 0.002));
  }
  return scan;
}

}  // namespace pipeslam
