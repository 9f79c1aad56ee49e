// The IMU's biases as a bounded in-run instability (the `datasheet` preset, sim/sensors/
// imu_model.cpp): a turn-on constant c, drawn once per power-up, plus a first-order
// Gauss-Markov process about it, per axis
//   b(t + dt) - c = phi (b(t) - c) + w,   phi = exp(-dt / tau),   w ~ N(0, sigma^2 (1 - phi^2))
// with sigma the datasheet's in-run stability (the process's steady-state sigma) and tau its
// correlation time. The pre-integration factor's random walk (imu_factor.h) has the same
// spectrum over a link; over hours it lets the bias wander without bound (14.5 deg/h becomes
// hundreds), so a mission-long smoothing could explain a closure at the far opening by a bias
// that drifted anywhere along the route. With c shared by every link, the one constant the
// biases return to is estimated from the whole mission: what a bend shows of it (a tilt and an
// accelerometer bias look alike until the robot turns) holds on every straight.
//
// GaussMarkovBiasFactor: between keyframes i and j, on (speed_bias_i, speed_bias_j, c):
//   r = [ ((bg_j - cg) - phi_g (bg_i - cg)) / (sigma_g sqrt(1 - phi_g^2)) ;  the same for ba ]
// BiasStartFactor: the first keyframe's biases in the process's steady state about c:
//   r = (b_0 - c) / sigma
// TurnOnBiasPrior: r = c / sigma_turn_on.
// c is stored [cg (3), ca (3)]. All three are linear: the Jacobians are constant.
#pragma once

#include <ceres/sized_cost_function.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>

#include "estimation/factors/pose_parameters.h"
#include "estimation/imu_preintegration.h"

namespace pipeslam {

constexpr int kTurnOnBiasSize = 6;

class GaussMarkovBiasFactor final
    : public ceres::SizedCostFunction<6, kSpeedBiasSize, kSpeedBiasSize, kTurnOnBiasSize> {
 public:
  GaussMarkovBiasFactor(const BiasProcess& p, double dt_s) {
    const auto set = [&](int first, double sigma, double tau) {
      const double phi = std::exp(-std::max(dt_s, 0.0) / tau);
      // A zero-length link (two keyframes at one stamp) still keeps its bias continuous.
      const double step_sigma = sigma * std::sqrt(std::max(1.0 - phi * phi, 1e-12));
      for (int k = first; k < first + 3; ++k) {
        phi_[k] = phi;
        weight_[k] = 1.0 / step_sigma;
      }
    };
    set(0, p.gyro_sigma, p.gyro_tau_s);
    set(3, p.accel_sigma, p.accel_tau_s);
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const double* bi = parameters[0] + 3;  // bg, ba after the velocity
    const double* bj = parameters[1] + 3;
    const double* c = parameters[2];
    for (int k = 0; k < 6; ++k) {
      residuals[k] = weight_[k] * ((bj[k] - c[k]) - phi_[k] * (bi[k] - c[k]));
    }
    if (jacobians == nullptr) return true;
    for (int b = 0; b < 2; ++b) {
      if (jacobians[b] == nullptr) continue;
      Eigen::Map<Eigen::Matrix<double, 6, kSpeedBiasSize, Eigen::RowMajor>> J(jacobians[b]);
      J.setZero();
      for (int k = 0; k < 6; ++k) J(k, 3 + k) = b == 0 ? -weight_[k] * phi_[k] : weight_[k];
    }
    if (jacobians[2] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, 6, kTurnOnBiasSize, Eigen::RowMajor>> J(jacobians[2]);
      J.setZero();
      for (int k = 0; k < 6; ++k) J(k, k) = -weight_[k] * (1.0 - phi_[k]);
    }
    return true;
  }

 private:
  double phi_[6] = {}, weight_[6] = {};
};

class BiasStartFactor final : public ceres::SizedCostFunction<6, kSpeedBiasSize, kTurnOnBiasSize> {
 public:
  explicit BiasStartFactor(const BiasProcess& p) {
    for (int k = 0; k < 3; ++k) {
      weight_[k] = 1.0 / p.gyro_sigma;
      weight_[3 + k] = 1.0 / p.accel_sigma;
    }
  }
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const double* b = parameters[0] + 3;
    const double* c = parameters[1];
    for (int k = 0; k < 6; ++k) residuals[k] = weight_[k] * (b[k] - c[k]);
    if (jacobians == nullptr) return true;
    if (jacobians[0] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, 6, kSpeedBiasSize, Eigen::RowMajor>> J(jacobians[0]);
      J.setZero();
      for (int k = 0; k < 6; ++k) J(k, 3 + k) = weight_[k];
    }
    if (jacobians[1] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, 6, kTurnOnBiasSize, Eigen::RowMajor>> J(jacobians[1]);
      J.setZero();
      for (int k = 0; k < 6; ++k) J(k, k) = -weight_[k];
    }
    return true;
  }

 private:
  double weight_[6] = {};
};

class TurnOnBiasPrior final : public ceres::SizedCostFunction<6, kTurnOnBiasSize> {
 public:
  explicit TurnOnBiasPrior(const BiasProcess& p) {
    for (int k = 0; k < 3; ++k) {
      weight_[k] = 1.0 / p.gyro_turn_on_sigma;
      weight_[3 + k] = 1.0 / p.accel_turn_on_sigma;
    }
  }
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    for (int k = 0; k < 6; ++k) residuals[k] = weight_[k] * parameters[0][k];
    if (jacobians != nullptr && jacobians[0] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, 6, kTurnOnBiasSize, Eigen::RowMajor>> J(jacobians[0]);
      J.setZero();
      for (int k = 0; k < 6; ++k) J(k, k) = weight_[k];
    }
    return true;
  }

 private:
  double weight_[6] = {};
};

}  // namespace pipeslam
