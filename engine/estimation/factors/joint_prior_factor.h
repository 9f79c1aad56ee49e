// The joint window's marginalisation prior (estimation/joint_window.h) over several states at
// once: keyframes of either robot (pose and speed/bias), the robots' wheel-scale errors and the
// straights' lines (factors/pipe_axis_factor.h).
// Marginalising a keyframe leaves a Gaussian on everything its factors touched: the next
// keyframe, the other robot's keyframe it ranged against, the states already in the prior.
// With H and g the Schur complement's information and gradient at the linearisation point
// x0, S^T S = H and S^T b = g, the cost is 1/2 |S e + b|^2 with e stacked per state:
//   keyframe  [ p - p0 ;  Log(R R0^T) ;  speed_bias - speed_bias0 ]   (15 rows)
//   scale     [ k - k0 ]                                              (1 row)
//   line      [ l_i - l0_i ] over its free coordinates                (2 or 4 rows)
// (the rotation a full-angle vector perturbed on the left, R = Exp(e_R) R0, as in
// marginal_prior_factor.h). S may have fewer rows than e: directions the marginalised factors
// said nothing about carry no rows.
#pragma once

#include <ceres/dynamic_autodiff_cost_function.h>
#include <ceres/rotation.h>

#include <Eigen/Core>
#include <array>
#include <vector>

#include "estimation/factors/pose_parameters.h"

namespace pipeslam {

struct PriorState {
  enum Kind { kKeyframe, kScale, kLine } kind = kKeyframe;
  std::array<double, 7> pose{};        // keyframe: its linearisation point
  std::array<double, 9> speed_bias{};
  double scale = 0.0;                  // scale: its linearisation point
  std::array<double, 4> line{};        // line: its linearisation point
  int line_first_free = 2;             // line: free coordinates from here (0: offset too)
  int TangentSize() const {
    return kind == kKeyframe ? 15 : kind == kScale ? 1 : 4 - line_first_free;
  }
};

class JointPriorFactor {
 public:
  JointPriorFactor(std::vector<PriorState> states, Eigen::MatrixXd sqrt_information,
                   Eigen::VectorXd offset)
      : states_(std::move(states)), sqrt_information_(std::move(sqrt_information)),
        offset_(std::move(offset)) {}

  // Parameters: for each state in order, a keyframe's pose and speed/bias, or a scale.
  template <typename T>
  bool operator()(T const* const* parameters, T* residual) const {
    Eigen::Matrix<T, Eigen::Dynamic, 1> e(sqrt_information_.cols());
    int block = 0;
    Eigen::Index row = 0;
    for (const PriorState& s : states_) {
      if (s.kind == PriorState::kScale) {
        e[row++] = parameters[block++][0] - T(s.scale);
        continue;
      }
      if (s.kind == PriorState::kLine) {
        const T* line = parameters[block++];
        for (int i = s.line_first_free; i < 4; ++i) e[row++] = line[i] - T(s.line[i]);
        continue;
      }
      const T* pose = parameters[block++];
      const T* speed_bias = parameters[block++];
      const Eigen::Quaternion<T> q(pose[6], pose[3], pose[4], pose[5]);
      const Eigen::Quaternion<T> q0{T(s.pose[6]), T(s.pose[3]), T(s.pose[4]), T(s.pose[5])};
      const Eigen::Quaternion<T> d = q * q0.conjugate();
      const T d_wxyz[4] = {d.w(), d.x(), d.y(), d.z()};
      T angle_axis[3];
      ceres::QuaternionToAngleAxis(d_wxyz, angle_axis);
      for (int k = 0; k < 3; ++k) {
        e[row + k] = pose[k] - T(s.pose[k]);
        e[row + 3 + k] = angle_axis[k];
      }
      for (int k = 0; k < 9; ++k) e[row + 6 + k] = speed_bias[k] - T(s.speed_bias[k]);
      row += 15;
    }
    Eigen::Map<Eigen::Matrix<T, Eigen::Dynamic, 1>> out(residual, offset_.size());
    out = sqrt_information_.cast<T>() * e + offset_.cast<T>();
    return true;
  }

  static ceres::CostFunction* Create(const std::vector<PriorState>& states,
                                     const Eigen::MatrixXd& sqrt_information,
                                     const Eigen::VectorXd& offset) {
    auto* f = new ceres::DynamicAutoDiffCostFunction<JointPriorFactor, 16>(
        new JointPriorFactor(states, sqrt_information, offset));
    for (const PriorState& s : states) {
      if (s.kind == PriorState::kScale) {
        f->AddParameterBlock(1);
      } else if (s.kind == PriorState::kLine) {
        f->AddParameterBlock(4);
      } else {
        f->AddParameterBlock(kPoseSize);
        f->AddParameterBlock(kSpeedBiasSize);
      }
    }
    f->SetNumResiduals(static_cast<int>(sqrt_information.rows()));
    return f;
  }

 private:
  std::vector<PriorState> states_;
  Eigen::MatrixXd sqrt_information_;
  Eigen::VectorXd offset_;
};

}  // namespace pipeslam
