// IMU pre-integration between two keyframes (Forster, Carlone, Dellaert, Scaramuzza, "On-Manifold
// Preintegration for Real-Time Visual-Inertial Odometry", T-RO 2017; the same discrete model as
// VINS-Mono). Integrates gyro and accelerometer samples, each held over its interval, into the
// relative motion increments dR, dv, dp at the bias linearisation point, their 9x9 covariance
// (order: rotation, velocity, position) and the Jacobians of the increments with respect to the
// biases, for the first-order bias correction.
//
// Not modelled: the Earth's rotation, IMU scale factors and axis misalignment.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace pipeslam {

// The estimator's IMU noise model. The bias between keyframes moves as a random walk of these
// densities: for a Gauss-Markov bias (sigma, tau) that is its short-term density
// sigma * sqrt(2 / tau) (mission/estimator_settings.cpp derives it from the preset).
struct ImuNoise {
  double gyro_noise_density = 1.6968e-4;   // rad/s/sqrt(Hz)
  double accel_noise_density = 2.0e-3;     // m/s^2/sqrt(Hz)
  // The ADIS16448's Gauss-Markov bias (the `datasheet` preset): 14.5 deg/h over 1000 s, 0.25 mg
  // over 300 s.
  double gyro_random_walk = 3.1438e-6;     // rad/s^2/sqrt(Hz)
  double accel_random_walk = 2.0019e-4;    // m/s^3/sqrt(Hz)
  // The IMU's reported orientation (when it gives one): per-axis sigma of the attitude prior.
  double orientation_sigma_rad = 1e-3;
};

// A bias that is a turn-on constant plus a first-order Gauss-Markov process about it
// (factors/bias_process_factor.h): the in-run stability as the process's steady-state sigma,
// its correlation time, the turn-on constant's sigma. All zero: not known to be one.
struct BiasProcess {
  double gyro_sigma = 0.0, gyro_tau_s = 0.0;    // rad/s, s
  double accel_sigma = 0.0, accel_tau_s = 0.0;  // m/s^2, s
  double gyro_turn_on_sigma = 0.0, accel_turn_on_sigma = 0.0;
  bool Valid() const {
    return gyro_sigma > 0.0 && gyro_tau_s > 0.0 && accel_sigma > 0.0 && accel_tau_s > 0.0 &&
           gyro_turn_on_sigma > 0.0 && accel_turn_on_sigma > 0.0;
  }
};

Eigen::Matrix3d Skew(const Eigen::Vector3d& v);
Eigen::Matrix3d ExpSO3(const Eigen::Vector3d& phi);
Eigen::Vector3d LogSO3(const Eigen::Matrix3d& R);
Eigen::Matrix3d RightJacobianSO3(const Eigen::Vector3d& phi);

class ImuPreintegration {
 public:
  ImuPreintegration(const Eigen::Vector3d& gyro_bias, const Eigen::Vector3d& accel_bias,
                    const ImuNoise& noise);

  // One sample held for dt seconds (the interval from its stamp to the next sample's).
  void Integrate(const Eigen::Vector3d& gyro, const Eigen::Vector3d& accel, double dt);

  double DeltaTime() const { return dt_; }
  const Eigen::Matrix3d& DeltaR() const { return dR_; }
  const Eigen::Vector3d& DeltaV() const { return dv_; }
  const Eigen::Vector3d& DeltaP() const { return dp_; }
  const Eigen::Matrix<double, 9, 9>& Covariance() const { return cov_; }
  const Eigen::Vector3d& GyroBias() const { return bg_; }
  const Eigen::Vector3d& AccelBias() const { return ba_; }
  const Eigen::Matrix3d& dR_dbg() const { return dR_dbg_; }
  const Eigen::Matrix3d& dv_dbg() const { return dv_dbg_; }
  const Eigen::Matrix3d& dv_dba() const { return dv_dba_; }
  const Eigen::Matrix3d& dp_dbg() const { return dp_dbg_; }
  const Eigen::Matrix3d& dp_dba() const { return dp_dba_; }
  const ImuNoise& Noise() const { return noise_; }

  // Increments corrected to first order for other biases.
  Eigen::Matrix3d CorrectedDeltaR(const Eigen::Vector3d& gyro_bias) const;
  Eigen::Vector3d CorrectedDeltaV(const Eigen::Vector3d& gyro_bias, const Eigen::Vector3d& accel_bias) const;
  Eigen::Vector3d CorrectedDeltaP(const Eigen::Vector3d& gyro_bias, const Eigen::Vector3d& accel_bias) const;

 private:
  Eigen::Vector3d bg_, ba_;
  ImuNoise noise_;
  double dt_ = 0.0;
  Eigen::Matrix3d dR_ = Eigen::Matrix3d::Identity();
  Eigen::Vector3d dv_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d dp_ = Eigen::Vector3d::Zero();
  Eigen::Matrix<double, 9, 9> cov_ = Eigen::Matrix<double, 9, 9>::Zero();
  Eigen::Matrix3d dR_dbg_ = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d dv_dbg_ = Eigen::Matrix3d::Zero(), dv_dba_ = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d dp_dbg_ = Eigen::Matrix3d::Zero(), dp_dba_ = Eigen::Matrix3d::Zero();
};

}  // namespace pipeslam
