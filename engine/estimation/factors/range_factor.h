// Ultrasonic range factor, eq. (6) and (11) of the paper: the transducer-to-target distance
// against the measured range,
//   r = ( d(source, Follower body) - range ) / sigma,   source = p_L + R_L * pivot
// where d is the distance from the source to the Follower's body cylinder (radius r_b, half
// height h_b, axis along the Follower's body z through its centre c_F = p_F + R_F * centre),
// measured as the sensor does: at the source's own height on the body. pivot and centre are
// where the pan pivot and the Follower's body origin were at the reading, in the keyframe's
// body frame: for a reading between two keyframes the moving robot's wheels' displacement and
// its gyro's rotation since its keyframe (the reference stands; centre = 0 at a keyframe).
// With e = source - c_F, a = e . z_F (height along the axis) and c = |e - a z_F| (distance to
// the axis):
//   d = c - r_b                            if |a| <= h_b (the beam meets the side)
//   d = hypot(c - r_b, |a| - h_b)          otherwise (it meets the rim)
// One of the two robots is the mover (its pose a variable); the other is the stationary
// reference (held constant in the window, free in the joint smoothing). sigma combines the
// sensor's noise with the reference's position uncertainty along the line of sight. Use it
// with a robust loss: ultrasonic outliers and wall echoes are real. Not modelled: the beam's
// width (it measures to the nearest echo inside the cone), the speed of sound's temperature
// dependence.
#pragma once

#include <ceres/autodiff_cost_function.h>

#include <cmath>

#include "estimation/factors/pose_parameters.h"
#include "estimation/range_target.h"

namespace pipeslam {

// The distance the ultrasonic would measure, for the two poses as parameter blocks.
template <typename T>
T PredictedRange(const T* leader_pose, const T* follower_pose,
                 const Eigen::Vector3d& leader_p_pivot, const RangeTarget& target,
                 const Eigen::Vector3d& follower_p_centre = Eigen::Vector3d::Zero()) {
  using Vec3 = Eigen::Matrix<T, 3, 1>;
  const Eigen::Map<const Vec3> p_l(leader_pose), p_f(follower_pose);
  const Eigen::Map<const Eigen::Quaternion<T>> q_l(leader_pose + 3), q_f(follower_pose + 3);
  const Vec3 e = p_l + q_l * leader_p_pivot.cast<T>() - (p_f + q_f * follower_p_centre.cast<T>());
  const Vec3 axis = q_f * Vec3(T(0), T(0), T(1));
  const T a = e.dot(axis);
  // The norm's derivative is undefined on the axis; the source is never there (D_min > 0).
  const T c = (e - a * axis).norm();
  const T side = c - T(target.radius_m);
  const T over = ceres::abs(a) - T(target.half_height_m);
  if (over <= T(0)) return side;
  return ceres::sqrt(side * side + over * over);
}

class RangeFactor {
 public:
  RangeFactor(double range_m, const RangeTarget& target, const Eigen::Vector3d& leader_p_pivot,
              double sigma_m, const Eigen::Vector3d& follower_p_centre = Eigen::Vector3d::Zero())
      : range_(range_m),
        target_(target),
        pivot_(leader_p_pivot),
        centre_(follower_p_centre),
        sigma_(sigma_m) {}

  template <typename T>
  bool operator()(const T* leader_pose, const T* follower_pose, T* residual) const {
    residual[0] =
        (PredictedRange(leader_pose, follower_pose, pivot_, target_, centre_) - T(range_)) /
        T(sigma_);
    return true;
  }

  static ceres::CostFunction* Create(
      double range_m, const RangeTarget& target, const Eigen::Vector3d& leader_p_pivot,
      double sigma_m, const Eigen::Vector3d& follower_p_centre = Eigen::Vector3d::Zero()) {
    return new ceres::AutoDiffCostFunction<RangeFactor, 1, kPoseSize, kPoseSize>(
        new RangeFactor(range_m, target, leader_p_pivot, sigma_m, follower_p_centre));
  }

 private:
  double range_;
  RangeTarget target_;
  Eigen::Vector3d pivot_, centre_;
  double sigma_;
};

}  // namespace pipeslam
