#include "sensors/imu_model.h"

#include <cmath>

namespace pipeslam {
namespace {

// One exact step of a first-order Gauss-Markov process with steady-state sigma and time tau.
double GaussMarkovStep(double b, double sigma, double tau_s, double dt, RandomStream& rng) {
  if (tau_s <= 0.0 || sigma <= 0.0) return 0.0;
  const double phi = std::exp(-dt / tau_s);
  return phi * b + rng.Normal(sigma * std::sqrt(1.0 - phi * phi));
}

}  // namespace

ImuModel::ImuModel(const ImuSettings& settings, RandomStream rng)
    : settings_(settings), rng_(std::move(rng)) {
  for (int i = 0; i < 3; ++i) gyro_turn_on_[i] = rng_.Normal(settings.gyro_turn_on_bias_sigma);
  for (int i = 0; i < 3; ++i) accel_turn_on_[i] = rng_.Normal(settings.accel_turn_on_bias_sigma);
  if (settings.bias_model == BiasModel::kGaussMarkov) {
    // The in-run part starts in its steady state: the IMU has been powered for a while.
    for (int i = 0; i < 3; ++i) gyro_in_run_[i] = rng_.Normal(settings.gyro_bias_instability);
    for (int i = 0; i < 3; ++i) accel_in_run_[i] = rng_.Normal(settings.accel_bias_instability);
  }
}

void ImuModel::StepBias(double dt) {
  const ImuSettings& s = settings_;
  switch (s.bias_model) {
    case BiasModel::kGaussMarkov:
      for (int i = 0; i < 3; ++i) {
        gyro_in_run_[i] = GaussMarkovStep(gyro_in_run_[i], s.gyro_bias_instability,
                                          s.gyro_bias_correlation_time_s, dt, rng_);
        accel_in_run_[i] = GaussMarkovStep(accel_in_run_[i], s.accel_bias_instability,
                                           s.accel_bias_correlation_time_s, dt, rng_);
      }
      break;
    case BiasModel::kRandomWalk:
      for (int i = 0; i < 3; ++i) {
        gyro_in_run_[i] += rng_.Normal(s.gyro_random_walk * std::sqrt(dt));
        accel_in_run_[i] += rng_.Normal(s.accel_random_walk * std::sqrt(dt));
      }
      break;
    case BiasModel::kConstant:
      break;
  }
}

ImuSample ImuModel::Measure(double stamp_s, const Eigen::Vector3d& body_omega_rad_s,
                            const Eigen::Vector3d& body_specific_force_m_s2,
                            const Eigen::Quaterniond& world_q_body) {
  const double dt = 1.0 / settings_.rate_hz;
  const double sqrt_dt = std::sqrt(dt);
  const double gyro_sigma = settings_.gyro_noise_density / sqrt_dt;
  const double accel_sigma = settings_.accel_noise_density / sqrt_dt;
  const Eigen::Vector3d gyro_bias = GyroBias(), accel_bias = AccelBias();
  ImuSample s;
  s.stamp_s = stamp_s;
  const float gyro_lsb = static_cast<float>(settings_.gyro_lsb_rad_s);
  const float accel_lsb = static_cast<float>(settings_.accel_lsb_m_s2);
  for (int i = 0; i < 3; ++i) {
    const double gyro = body_omega_rad_s[i] + gyro_bias[i] + rng_.Normal(gyro_sigma);
    const double accel = body_specific_force_m_s2[i] + accel_bias[i] + rng_.Normal(accel_sigma);
    s.gyro_rad_s[i] = gyro_lsb > 0.0f ? ImuCountValue(ImuCount(gyro, gyro_lsb), gyro_lsb)
                                      : static_cast<float>(gyro);
    s.accel_m_s2[i] = accel_lsb > 0.0f ? ImuCountValue(ImuCount(accel, accel_lsb), accel_lsb)
                                       : static_cast<float>(accel);
  }
  if (gyro_lsb > 0.0f && accel_lsb > 0.0f) {
    s.gyro_lsb_rad_s = gyro_lsb;
    s.accel_lsb_m_s2 = accel_lsb;
  }
  if (settings_.reports_orientation) {
    Eigen::Vector3d noise;
    for (int i = 0; i < 3; ++i) noise[i] = rng_.Normal(settings_.orientation_sigma_rad);
    const double angle = noise.norm();
    const Eigen::Quaterniond perturb =
        angle > 0.0 ? Eigen::Quaterniond(Eigen::AngleAxisd(angle, noise / angle))
                    : Eigen::Quaterniond::Identity();
    s.world_q_body = (perturb * world_q_body).normalized().cast<float>();
    s.has_orientation = true;
  }
  StepBias(dt);
  return s;
}

}  // namespace pipeslam
