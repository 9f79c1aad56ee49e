#include "mapping/online_map_feed.h"

#include <vector>

#include "mapping/pose_interpolation.h"

namespace pipeslam {

void OnlineMapFeed::OnWheelTicks(RobotId robot, const WheelTicks& ticks) {
  if (robot != robot_) return;
  const auto estimate = poses_.Estimate(robot_);
  if (!estimate) return;
  StampedPose p = *estimate;
  p.stamp_s = ticks.stamp_s;
  if (!history_.empty() && history_.back().stamp_s >= p.stamp_s) return;
  history_.push_back(p);
  while (history_.size() > 2 && history_.back().stamp_s - history_.front().stamp_s > 5.0) {
    history_.pop_front();
  }
}

void OnlineMapFeed::OnImu(RobotId robot, const ImuSample& sample) {
  if (robot != robot_) return;
  if (last_imu_) {
    const double dt = sample.stamp_s - last_imu_->stamp_s;
    const Eigen::Vector3d w = last_imu_->gyro_rad_s.cast<double>() * dt;
    const double angle = w.norm();
    if (angle > 0.0) {
      gyro_attitude_ = (gyro_attitude_ * Eigen::Quaterniond(Eigen::AngleAxisd(angle, w / angle))).normalized();
    }
  }
  last_imu_ = sample;
  attitudes_.emplace_back(sample.stamp_s, gyro_attitude_);
  while (attitudes_.size() > 2 && attitudes_.back().first - attitudes_.front().first > 1.0) {
    attitudes_.pop_front();
  }
}

void OnlineMapFeed::OnLidar(const LidarScan& scan) {
  if (history_.empty()) return;  // no estimate yet: nothing to place the sweep with
  const std::vector<StampedPose> window(history_.begin(), history_.end());
  Eigen::Quaterniond at_start = gyro_attitude_;
  for (const auto& [t, q] : attitudes_) {
    if (t > scan.stamp_s) break;
    at_start = q;
  }
  map_.AddScan(scan, [&](double t) { return InterpolatePose(window, t); }, &at_start);
}

}  // namespace pipeslam
