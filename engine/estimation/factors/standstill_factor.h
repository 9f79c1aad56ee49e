// Standstill between keyframes i and j: the wheels did not turn, so the robot did not move.
//   r = [ (p_j - p_i) / sigma_p ;  Log(R_i^T R_j) / sigma_R ;  v_j / sigma_v ]
// This is what keeps a reference robot from drifting while it stands: only the IMU factor
// across the stop (which also observes the gyro bias) and this factor connect the two.
#pragma once

#include <ceres/autodiff_cost_function.h>
#include <ceres/rotation.h>

#include <Eigen/Core>

#include "estimation/factors/pose_parameters.h"

namespace pipeslam {

class StandstillFactor {
 public:
  StandstillFactor(double sigma_p, double sigma_r, double sigma_v)
      : sigma_p_(sigma_p), sigma_r_(sigma_r), sigma_v_(sigma_v) {}

  template <typename T>
  bool operator()(const T* pose_i, const T* pose_j, const T* speed_bias_j, T* residual) const {
    using Vec3 = Eigen::Matrix<T, 3, 1>;
    const Eigen::Map<const Vec3> p_i(pose_i), p_j(pose_j), v_j(speed_bias_j);
    const Eigen::Map<const Eigen::Quaternion<T>> q_i(pose_i + 3), q_j(pose_j + 3);
    const Eigen::Quaternion<T> d = q_i.conjugate() * q_j;
    const T d_wxyz[4] = {d.w(), d.x(), d.y(), d.z()};
    T angle_axis[3];
    ceres::QuaternionToAngleAxis(d_wxyz, angle_axis);
    for (int k = 0; k < 3; ++k) {
      residual[k] = (p_j[k] - p_i[k]) / T(sigma_p_);
      residual[3 + k] = angle_axis[k] / T(sigma_r_);
      residual[6 + k] = v_j[k] / T(sigma_v_);
    }
    return true;
  }

  static ceres::CostFunction* Create(double sigma_p, double sigma_r, double sigma_v) {
    return new ceres::AutoDiffCostFunction<StandstillFactor, 9, kPoseSize, kPoseSize,
                                           kSpeedBiasSize>(
        new StandstillFactor(sigma_p, sigma_r, sigma_v));
  }

 private:
  double sigma_p_, sigma_r_, sigma_v_;
};

}  // namespace pipeslam
