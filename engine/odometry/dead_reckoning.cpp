#include "odometry/dead_reckoning.h"

#include <cmath>

namespace pipeslam {
namespace {

Eigen::Quaterniond ExpSO3(const Eigen::Vector3d& omega_dt) {
  const double angle = omega_dt.norm();
  if (angle < 1e-12) return Eigen::Quaterniond(1.0, 0.5 * omega_dt.x(), 0.5 * omega_dt.y(),
                                               0.5 * omega_dt.z()).normalized();
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, omega_dt / angle));
}

}  // namespace

DeadReckoning::DeadReckoning(const RobotCalibration& calibration, const StampedPose& initial,
                             DeadReckoningSettings settings)
    : calibration_(calibration), settings_(settings), current_(initial),
      last_motion_s_(initial.stamp_s) {}

void DeadReckoning::AddImu(const ImuSample& sample) {
  const Eigen::Vector3d gyro = sample.gyro_rad_s.cast<double>();
  if (last_imu_) {
    const double dt = sample.stamp_s - last_imu_->stamp_s;
    const bool still = sample.stamp_s - last_motion_s_ >= settings_.still_after_s;
    if (still) {
      // Standing still, the gyro reads its bias: a running mean that forgets slowly.
      bias_weight_s_ = std::min(bias_weight_s_ + dt, settings_.bias_time_constant_s);
      gyro_bias_ += (dt / bias_weight_s_) * (gyro - gyro_bias_);
    } else {
      const Eigen::Vector3d omega =
          0.5 * (gyro + last_imu_->gyro_rad_s.cast<double>()) - gyro_bias_;
      current_.pose.world_q_body =
          (current_.pose.world_q_body * ExpSO3(omega * dt)).normalized();
    }
    const Eigen::Vector3d f = sample.accel_m_s2.cast<double>();
    if (std::abs(f.norm() - 9.80665) < settings_.tilt_gate_m_s2) {
      const Eigen::Vector3d up_body = current_.pose.world_q_body.conjugate() * Eigen::Vector3d::UnitZ();
      const Eigen::Vector3d correction =
          -settings_.tilt_gain * dt * up_body.cross(f.normalized());
      current_.pose.world_q_body =
          (current_.pose.world_q_body * ExpSO3(correction)).normalized();
    }
  }
  last_imu_ = sample;
  current_.stamp_s = std::max(current_.stamp_s, sample.stamp_s);
}

void DeadReckoning::AddWheelTicks(const WheelTicks& ticks) {
  if (last_ticks_) {
    const double metres_per_tick = calibration_.MetresPerTick();
    const double left = (ticks.left_ticks - last_ticks_->left_ticks) * metres_per_tick;
    const double right = (ticks.right_ticks - last_ticks_->right_ticks) * metres_per_tick;
    const double forward = 0.5 * (left + right);
    if (ticks.left_ticks != last_ticks_->left_ticks || ticks.right_ticks != last_ticks_->right_ticks) {
      last_motion_s_ = ticks.stamp_s;
    }
    current_.pose.world_p_body += current_.pose.world_q_body * Eigen::Vector3d(forward, 0, 0);
  }
  last_ticks_ = ticks;
  current_.stamp_s = std::max(current_.stamp_s, ticks.stamp_s);
}

}  // namespace pipeslam
