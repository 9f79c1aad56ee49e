// A MEMS IMU: white noise on each axis, discretised at the sample rate (sigma_discrete =
// density / sqrt(dt)), a turn-on bias, and an in-run bias that moves as the settings' model
// says: first-order Gauss-Markov (b' = -b / tau + w, steady-state sigma = the instability;
// exact discretisation b_k+1 = b_k exp(-dt / tau) + N(0, sigma^2 (1 - exp(-2 dt / tau)))), a
// random walk (step = random_walk * sqrt(dt)), or none. Gravity is part of the specific force.
// With reports_orientation the sample also carries the body's true orientation (plus noise),
// as Gazebo's IMU plugin gives it. With a resolution set, each value is the 16-bit count nearest
// it (saturated), as the device's output registers hold it. Not modelled: scale factor, axis
// misalignment, temperature drift, g-sensitivity.
#pragma once

#include <Eigen/Core>

#include "core/types.h"
#include "sensors/random_stream.h"
#include "sensors/sensor_settings.h"

namespace pipeslam {

class ImuModel {
 public:
  ImuModel(const ImuSettings& settings, RandomStream rng);
  ImuSample Measure(double stamp_s, const Eigen::Vector3d& body_omega_rad_s,
                    const Eigen::Vector3d& body_specific_force_m_s2,
                    const Eigen::Quaterniond& world_q_body = Eigen::Quaterniond::Identity());
  // Turn-on plus in-run bias, as added to the last sample.
  Eigen::Vector3d GyroBias() const { return gyro_turn_on_ + gyro_in_run_; }
  Eigen::Vector3d AccelBias() const { return accel_turn_on_ + accel_in_run_; }

 private:
  void StepBias(double dt);

  ImuSettings settings_;
  RandomStream rng_;
  Eigen::Vector3d gyro_turn_on_, accel_turn_on_;
  Eigen::Vector3d gyro_in_run_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_in_run_ = Eigen::Vector3d::Zero();
};

}  // namespace pipeslam
