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
  rays_.clear();
  rays_.reserve(beams);
  slot_.clear();
  slot_.reserve(beams);
  for (int c = 0; c < settings_.columns; ++c) {
    const Pose3 pose = pose_at(start_s + c * scan.column_period_s);
    const Eigen::Vector3d origin = pose.ToWorld(robot_.body_p_lidar);
    for (int ch = 0; ch < settings_.channels; ++ch) {
      rays_.push_back({origin, pose.world_q_body * Direction(ch, c), settings_.max_range_m});
      slot_.push_back(static_cast<std::size_t>(ch) * settings_.columns + c);
    }
  }
  caster.CastMany(rays_, ranges_);
  rays_cast_ += static_cast<long>(rays_.size());
  scan.range_2mm.assign(beams, 0);
  for (std::size_t i = 0; i < ranges_.size(); ++i) {
    if (ranges_[i] < 0.0) continue;
    const double noisy = ranges_[i] + rng_.Normal(settings_.sigma_m);
    if (noisy < settings_.min_range_m || noisy > settings_.max_range_m) continue;
    scan.range_2mm[slot_[i]] = static_cast<std::uint16_t>(std::lround(noisy / 0.002));
  }
  return scan;
}

}  // namespace pipeslam
