// Prior on a keyframe's full state, each coordinate with its own sigma:
//   r = [ (p - p0) / sigma_p ;  Log(R0^T R) / sigma_R ;  (speed_bias - speed_bias0) / sigma ]
// The surveyed start (robot_graph.cpp's AddStartPrior) is one.
#pragma once

#include <ceres/autodiff_cost_function.h>
#include <ceres/rotation.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>

#include "estimation/factors/pose_parameters.h"

namespace pipeslam {

class StatePriorFactor {
 public:
  StatePriorFactor(const std::array<double, 7>& pose, const std::array<double, 9>& speed_bias,
                   const Eigen::Matrix<double, 15, 1>& inverse_sigmas)
      : pose_(pose), speed_bias_(speed_bias), inverse_sigmas_(inverse_sigmas) {}

  template <typename T>
  bool operator()(const T* pose, const T* speed_bias, T* residual) const {
    const Eigen::Quaternion<T> q(pose[6], pose[3], pose[4], pose[5]);
    const Eigen::Quaternion<T> q0{T(pose_[6]), T(pose_[3]), T(pose_[4]), T(pose_[5])};
    const Eigen::Quaternion<T> d = q0.conjugate() * q;
    const T d_wxyz[4] = {d.w(), d.x(), d.y(), d.z()};
    T angle_axis[3];
    ceres::QuaternionToAngleAxis(d_wxyz, angle_axis);
    for (int k = 0; k < 3; ++k) {
      residual[k] = (pose[k] - T(pose_[k])) * T(inverse_sigmas_[k]);
      residual[3 + k] = angle_axis[k] * T(inverse_sigmas_[3 + k]);
    }
    for (int k = 0; k < 9; ++k) {
      residual[6 + k] = (speed_bias[k] - T(speed_bias_[k])) * T(inverse_sigmas_[6 + k]);
    }
    return true;
  }

  static ceres::CostFunction* Create(const std::array<double, 7>& pose,
                                     const std::array<double, 9>& speed_bias,
                                     const Eigen::Matrix<double, 15, 1>& inverse_sigmas) {
    return new ceres::AutoDiffCostFunction<StatePriorFactor, 15, kPoseSize, kSpeedBiasSize>(
        new StatePriorFactor(pose, speed_bias, inverse_sigmas));
  }

 private:
  std::array<double, 7> pose_;
  std::array<double, 9> speed_bias_;
  Eigen::Matrix<double, 15, 1> inverse_sigmas_;
};

}  // namespace pipeslam
