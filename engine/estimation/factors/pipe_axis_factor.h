// Heading and lateral position from the pipe wall (the Leader's LiDAR, estimation/pipe_axis_fit.h).
// Every sweep of one straight pipe sees the same axis: a line landmark shared by the straight's
// sweeps, its first one included. The line is four numbers l = (u, v, alpha, beta) about the
// first sweep's view of it (a point x0 on it and its direction d0, with e1, e2 across d0):
//   x = x0 + u e1 + v e2,   d = normalise(d0 + alpha e1 + beta e2)
// (no position along the line, which nothing observes). A sweep j sees the axis a_j through
// the point c_j in its body frame; in the world they must lie on the line:
//   r = [ E^T R_j a_j / sigma_dir ;  E^T (p_j + R_j c_j - x) / sigma_off ]
// with E = [f1 f2] an orthonormal basis across d (f1 = d x z, normalised; f2 = d x f1). The
// residual has no component along d: the position along the axis and the roll about it, the
// directions in which matching a pipe is degenerate, are left free (dropped, not damped).
// Errors do not accumulate along the straight, and no one sweep's error is every later one's:
// the line is what all the sweeps agree on.
// The direction's second row (f2, the vertical across the pipe) may carry its own sigma, or
// nothing: half a sweep sees the axis's pitch biased by its range noise (pipe_axis_fit.h), its
// yaw not.
// Not modelled: a straight's own curvature (sagging, laying tolerance), sweeps taken in motion.
//
// PipeLineFactor ties a robot without a LiDAR (the Follower) to a straight the Leader saw:
// robots on the same pipe's invert run on one line parallel to its axis, so the Follower's
// body origin lies on the line through the Leader's body origin at one of the straight's
// sweeps (the anchor pose p_a) along the straight's direction d:
//   r = diag(1/sigma_across, 1/sigma_up) E^T (p_F - p_a)
// sigma_across allows for how far either robot wanders from the invert (they keep to it by
// their roll reflex), sigma_up for the height that wandering costs on a round floor.
#pragma once

#include <ceres/autodiff_cost_function.h>

#include <Eigen/Core>

#include "estimation/factors/pose_parameters.h"
#include "estimation/straight_line.h"

namespace pipeslam {

class PipeAxisFactor {
 public:
  // sigma_dir_up_rad <= 0: the direction's vertical row carries nothing.
  PipeAxisFactor(const StraightFrame& frame, const Eigen::Vector3d& axis,
                 const Eigen::Vector3d& point, double sigma_dir_rad, double sigma_dir_up_rad,
                 double sigma_off_m)
      : frame_(frame),
        axis_(axis),
        point_(point),
        sigma_dir_(sigma_dir_rad),
        sigma_dir_up_(sigma_dir_up_rad),
        sigma_off_(sigma_off_m) {}

  template <typename T>
  bool operator()(const T* line, const T* pose, T* residual) const {
    using Vec3 = Eigen::Matrix<T, 3, 1>;
    const Eigen::Map<const Vec3> p_j(pose);
    const Eigen::Map<const Eigen::Quaternion<T>> q_j(pose + 3);
    Vec3 x, d, e1, e2;
    frame_.Line(line, &x, &d);
    AcrossAxisBasis(d, &e1, &e2);
    const Vec3 dir_j = q_j * axis_.cast<T>();
    const Vec3 off = p_j + q_j * point_.cast<T>() - x;
    residual[0] = e1.dot(dir_j) / T(sigma_dir_);
    residual[1] = sigma_dir_up_ > 0.0 ? e2.dot(dir_j) / T(sigma_dir_up_) : T(0);
    // sigma_off <= 0: the direction only (the offset rows carry nothing).
    residual[2] = sigma_off_ > 0.0 ? e1.dot(off) / T(sigma_off_) : T(0);
    residual[3] = sigma_off_ > 0.0 ? e2.dot(off) / T(sigma_off_) : T(0);
    return true;
  }

  static ceres::CostFunction* Create(const StraightFrame& frame, const Eigen::Vector3d& axis,
                                     const Eigen::Vector3d& point, double sigma_dir_rad,
                                     double sigma_dir_up_rad, double sigma_off_m) {
    return new ceres::AutoDiffCostFunction<PipeAxisFactor, 4, kStraightSize, kPoseSize>(
        new PipeAxisFactor(frame, axis, point, sigma_dir_rad, sigma_dir_up_rad, sigma_off_m));
  }

 private:
  StraightFrame frame_;
  Eigen::Vector3d axis_, point_;
  double sigma_dir_, sigma_dir_up_, sigma_off_;
};

class PipeLineFactor {
 public:
  PipeLineFactor(const StraightFrame& frame, double sigma_across_m, double sigma_up_m)
      : frame_(frame), sigma_across_(sigma_across_m), sigma_up_(sigma_up_m) {}

  template <typename T>
  bool operator()(const T* line, const T* anchor_pose, const T* pose, T* residual) const {
    using Vec3 = Eigen::Matrix<T, 3, 1>;
    const Eigen::Map<const Vec3> p_a(anchor_pose), p_f(pose);
    Vec3 x, d, e1, e2;
    frame_.Line(line, &x, &d);
    AcrossAxisBasis(d, &e1, &e2);
    const Vec3 off = p_f - p_a;
    residual[0] = e1.dot(off) / T(sigma_across_);
    residual[1] = e2.dot(off) / T(sigma_up_);
    return true;
  }

  static ceres::CostFunction* Create(const StraightFrame& frame, double sigma_across_m,
                                     double sigma_up_m) {
    return new ceres::AutoDiffCostFunction<PipeLineFactor, 2, kStraightSize, kPoseSize, kPoseSize>(
        new PipeLineFactor(frame, sigma_across_m, sigma_up_m));
  }

 private:
  StraightFrame frame_;
  double sigma_across_, sigma_up_;
};

}  // namespace pipeslam
