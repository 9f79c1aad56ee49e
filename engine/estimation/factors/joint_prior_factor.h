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
// Jacobians are analytic: d e_R / d theta = Jl^-1(e_R) = Jr^-1(e_R)^T for the left perturbation
// Exp(theta) R, the identity for every other coordinate.
#pragma once

#include <ceres/cost_function.h>

#include <Eigen/Core>
#include <array>
#include <vector>

#include "estimation/factors/pose_parameters.h"
#include "estimation/factors/rotation_jacobians.h"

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

// Parameters: for each state in order, a keyframe's pose and speed/bias, a scale, or a line.
class JointPriorFactor final : public ceres::CostFunction {
 public:
  JointPriorFactor(std::vector<PriorState> states, Eigen::MatrixXd sqrt_information,
                   Eigen::VectorXd offset)
      : states_(std::move(states)), sqrt_information_(std::move(sqrt_information)),
        offset_(std::move(offset)) {
    for (const PriorState& s : states_) {
      if (s.kind == PriorState::kScale) {
        mutable_parameter_block_sizes()->push_back(1);
      } else if (s.kind == PriorState::kLine) {
        mutable_parameter_block_sizes()->push_back(4);
      } else {
        mutable_parameter_block_sizes()->push_back(kPoseSize);
        mutable_parameter_block_sizes()->push_back(kSpeedBiasSize);
      }
    }
    set_num_residuals(static_cast<int>(sqrt_information_.rows()));
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    const Eigen::Index m = sqrt_information_.rows();
    Eigen::VectorXd e(sqrt_information_.cols());
    int block = 0;
    Eigen::Index row = 0;
    for (const PriorState& s : states_) {
      if (s.kind == PriorState::kScale) {
        e[row] = parameters[block][0] - s.scale;
        if (jacobians != nullptr && jacobians[block] != nullptr) {
          Eigen::Map<Eigen::VectorXd>(jacobians[block], m) = sqrt_information_.col(row);
        }
        ++row;
        ++block;
        continue;
      }
      if (s.kind == PriorState::kLine) {
        const double* line = parameters[block];
        const int free = 4 - s.line_first_free;
        for (int i = s.line_first_free; i < 4; ++i) e[row + i - s.line_first_free] = line[i] - s.line[i];
        if (jacobians != nullptr && jacobians[block] != nullptr) {
          Eigen::Map<RowMajor> J(jacobians[block], m, 4);
          J.leftCols(s.line_first_free).setZero();
          J.rightCols(free) = sqrt_information_.middleCols(row, free);
        }
        row += free;
        ++block;
        continue;
      }
      const Eigen::Map<const Eigen::Vector3d> p(parameters[block]);
      const Eigen::Map<const Eigen::Quaterniond> q(parameters[block] + 3);
      const Eigen::Quaterniond q0(s.pose[6], s.pose[3], s.pose[4], s.pose[5]);
      const Eigen::Vector3d e_r = QuaternionLog(q * q0.conjugate());
      for (int k = 0; k < 3; ++k) e[row + k] = p[k] - s.pose[k];
      e.segment<3>(row + 3) = e_r;
      for (int k = 0; k < 9; ++k) e[row + 6 + k] = parameters[block + 1][k] - s.speed_bias[k];
      if (jacobians != nullptr && jacobians[block] != nullptr) {
        Eigen::Map<RowMajor> J(jacobians[block], m, kPoseSize);
        J.leftCols<3>() = sqrt_information_.middleCols<3>(row);
        J.rightCols<4>() = sqrt_information_.middleCols<3>(row + 3) *
                           InverseRightJacobianSO3(e_r).transpose() * WorldRotationOfQuaternion(q);
      }
      if (jacobians != nullptr && jacobians[block + 1] != nullptr) {
        Eigen::Map<RowMajor> J(jacobians[block + 1], m, kSpeedBiasSize);
        J = sqrt_information_.middleCols<9>(row + 6);
      }
      row += 15;
      block += 2;
    }
    Eigen::Map<Eigen::VectorXd>(residuals, m) = sqrt_information_ * e + offset_;
    return true;
  }

  static ceres::CostFunction* Create(const std::vector<PriorState>& states,
                                     const Eigen::MatrixXd& sqrt_information,
                                     const Eigen::VectorXd& offset) {
    return new JointPriorFactor(states, sqrt_information, offset);
  }

 private:
  std::vector<PriorState> states_;
  Eigen::MatrixXd sqrt_information_;
  Eigen::VectorXd offset_;
};

}  // namespace pipeslam
