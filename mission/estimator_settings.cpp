#include "estimator_settings.h"

#include <algorithm>
#include <cmath>

namespace pipeslam {

EstimatorSettings EstimatorSettingsFor(const World& world) {
  EstimatorSettings e;
  const ImuSettings& imu = world.sensors.imu;
  // The output's rounding to its resolution is white noise of variance lsb^2 / 12 per sample,
  // a density of lsb / sqrt(12 * rate) beside the sensor's own (for the ADIS16448 0.7 % of its
  // white noise's variance, gyro and accelerometer alike).
  const auto with_rounding = [&](double density, double lsb) {
    return std::sqrt(density * density + lsb * lsb / (12.0 * imu.rate_hz));
  };
  e.imu.gyro_noise_density = with_rounding(imu.gyro_noise_density, imu.gyro_lsb_rad_s);
  e.imu.accel_noise_density = with_rounding(imu.accel_noise_density, imu.accel_lsb_m_s2);
  // A floor keeps the bias states from being frozen by a bias the model says never moves: a
  // numerically exact constant would let rounding in the pre-integration pull on it.
  constexpr double kGyroFloor = 1e-8, kAccelFloor = 1e-6;
  switch (imu.bias_model) {
    case BiasModel::kGaussMarkov:
      e.imu.gyro_random_walk =
          imu.gyro_bias_instability * std::sqrt(2.0 / imu.gyro_bias_correlation_time_s);
      e.imu.accel_random_walk =
          imu.accel_bias_instability * std::sqrt(2.0 / imu.accel_bias_correlation_time_s);
      break;
    case BiasModel::kRandomWalk:
      e.imu.gyro_random_walk = imu.gyro_random_walk;
      e.imu.accel_random_walk = imu.accel_random_walk;
      break;
    case BiasModel::kConstant:
      e.imu.gyro_random_walk = 0.0;
      e.imu.accel_random_walk = 0.0;
      break;
  }
  e.imu.gyro_random_walk = std::max(e.imu.gyro_random_walk, kGyroFloor);
  e.imu.accel_random_walk = std::max(e.imu.accel_random_walk, kAccelFloor);
  // The start prior on the pose: the survey's figures (the simulator draws the start from them).
  e.graph.prior_position_sigma_m = world.sensors.survey.position_sigma_m;
  e.graph.prior_rotation_sigma_rad = world.sensors.survey.rotation_sigma_rad;
  // The start prior on the biases: the turn-on bias and, for a Gauss-Markov bias, its
  // steady-state part.
  const bool gm = imu.bias_model == BiasModel::kGaussMarkov;
  e.graph.prior_gyro_bias_sigma =
      std::max(std::hypot(imu.gyro_turn_on_bias_sigma, gm ? imu.gyro_bias_instability : 0.0), 1e-6);
  e.graph.prior_accel_bias_sigma = std::max(
      std::hypot(imu.accel_turn_on_bias_sigma, gm ? imu.accel_bias_instability : 0.0), 1e-4);
  // The full smoothing carries a Gauss-Markov bias by its own process about the turn-on
  // constant (estimation/factors/bias_process_factor.h); floored as the walks and priors are.
  if (gm) {
    BiasProcess& p = e.graph.bias_process;
    p.gyro_sigma = std::max(imu.gyro_bias_instability, 1e-8);
    p.gyro_tau_s = imu.gyro_bias_correlation_time_s;
    p.accel_sigma = std::max(imu.accel_bias_instability, 1e-6);
    p.accel_tau_s = imu.accel_bias_correlation_time_s;
    p.gyro_turn_on_sigma = std::max(imu.gyro_turn_on_bias_sigma, 1e-6);
    p.accel_turn_on_sigma = std::max(imu.accel_turn_on_bias_sigma, 1e-4);
  }
  e.use_imu_orientation = imu.reports_orientation;
  // Never trust a reported orientation beyond 0.1 mrad (float storage, the pose's own rounding).
  e.imu.orientation_sigma_rad = std::max(imu.orientation_sigma_rad, 1e-4);
  e.graph.range_sigma_m = std::max(world.sensors.ultrasonic.sigma_m, 1e-3);
  // The wheels' travel noise along the body axis, from the encoder and slip models of the same
  // settings (sim/sensors/wheel_encoder.cpp, slip_model.cpp), as a density per metre:
  // - tyre compliance: each encoder sample's travel (v / rate) is off by N(0, ratio), each wheel
  //   independently; the travel is the two wheels' mean: ratio^2 * (v / rate) / 2 per metre;
  // - slip events on straights, Poisson at events_per_km, each over-reporting the mean travel by
  //   a * v * duration, where one wheel (2/3 of the events) or both slip by a ratio r uniform in
  //   [0.05, max]: E[a^2] = E[r^2] / 2. Their mean (a scale bias of a few 1e-4) is left to the
  //   wheels' scale state.
  // On a bend the outer wheel slips by bend_slip_mean +- sigma and the inner by half of it: the
  // mean travel is over-reported by 0.75 of that, taken as a sigma per metre of the link.
  const WheelEncoderSettings& encoder = world.sensors.encoder;
  const SlipSettings& slip = world.slip;
  const double v = world.mission.mover_speed_m_s;
  const double compliance = encoder.travel_noise_ratio * encoder.travel_noise_ratio * (v / encoder.rate_hz) / 2.0;
  const double lo = 0.05, hi = std::max(lo, slip.straight_event_max_ratio);
  const double mean_r2 = (lo * lo + lo * hi + hi * hi) / 3.0;
  const double event_m = v * slip.straight_event_duration_s;
  const double events = slip.straight_events_per_km / 1000.0 * (mean_r2 / 2.0) * event_m * event_m;
  e.graph.odometry_sigma_per_sqrt_m = std::max(std::sqrt(compliance + events), 1e-5);
  e.graph.odometry_turn_sigma_ratio = 0.75 * (slip.bend_slip_mean + slip.bend_slip_sigma);
  // Sideways and vertically a rolling differential drive does not move. What the displacement
  // misses there over a 0.25 m link is the heading's noise within it (travel * ARW *
  // sqrt(dt / 3): 0.02 mm for these gyros) and the body's roll on a round floor as it wanders
  // off the invert. 0.2 mm is taken, five times what the simulator's truth shows on straight
  // links. On a turning link the encoders' over-report (above) is turned by half the link's
  // turn (1.5 % of travel * turn), and the simulator's bend kinematics add their own: 5 % of
  // travel * turn is taken, above what the truth shows on turning links (the README gives both
  // measurements with the estimator's wheel model).
  e.graph.odometry_sideways_sigma_m = 2e-4;
  e.graph.odometry_sideways_turn_ratio = 0.05;
  // Each tyre's radius is nominal * (1 + N(0, tol)); the travel is their mean.
  e.graph.odometry_scale_sigma = std::max(world.sensors.encoder.wheel_radius_tolerance / std::sqrt(2.0), 1e-5);
  return e;
}

}  // namespace pipeslam
