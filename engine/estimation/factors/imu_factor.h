// IMU pre-integration factor between keyframes i and j (Forster et al. 2017; VINS-Mono).
//   r_R  = Log( dR(bg_i)^T  R_i^T R_j )
//   r_v  = R_i^T (v_j - v_i - g dt) - dv(bg_i, ba_i)
//   r_p  = R_i^T (p_j - p_i - v_i dt - 1/2 g dt^2) - dp(bg_i, ba_i)
//   r_bg = bg_j - bg_i,   r_ba = ba_j - ba_i        (bias random walk)
// with the increments corrected to first order in the bias change since pre-integration,
// weighted by the square root of the inverse of the propagated 15x15 covariance (computed
// once). g = (0, 0, -9.80665) in the world frame. Not modelled: Earth rotation; the bias
// correction is first order, so a large bias change calls for re-integration.
// Without its bias walk (bias_walk false) the last six rows are zero: another factor carries
// the biases from keyframe to keyframe (bias_process_factor.h). The walk's covariance is a
// block of its own, so dropping its rows leaves the others' weights as they were.
//
// Jacobians are analytic (Forster et al., appendix), for a body-frame perturbation
// R <- R Exp(phi); with E = dR(bg_i)^T R_i^T R_j and Jr^-1 the inverse right Jacobian of SO(3):
//   d r_R / d phi_i = -Jr^-1(r_R) R_j^T R_i      d r_R / d phi_j = Jr^-1(r_R)
//   d r_R / d bg_i  = -Jr^-1(r_R) E^T Jr(dR_dbg dbg) dR_dbg
//   d r_v / d phi_i = [R_i^T (v_j - v_i - g dt)]x
//   d r_p / d phi_i = [R_i^T (p_j - p_i - v_i dt - 1/2 g dt^2)]x
// and the linear terms read off the residual. They reach the quaternion's four stored
// coordinates through phi = 2 R^T vec(dq q^-1), which Ceres' manifold then maps to its tangent.
#pragma once

#include <ceres/sized_cost_function.h>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <memory>

#include "estimation/factors/pose_parameters.h"
#include "estimation/factors/rotation_jacobians.h"
#include "estimation/imu_preintegration.h"

namespace pipeslam {

class ImuFactor final
    : public ceres::SizedCostFunction<15, kPoseSize, kSpeedBiasSize, kPoseSize, kSpeedBiasSize> {
 public:
  explicit ImuFactor(std::shared_ptr<const ImuPreintegration> pre, bool bias_walk = true)
      : pre_(std::move(pre)) {
    Eigen::Matrix<double, 15, 15> cov = Eigen::Matrix<double, 15, 15>::Zero();
    cov.topLeftCorner<9, 9>() = pre_->Covariance();
    const ImuNoise& n = pre_->Noise();
    const double dt = pre_->DeltaTime();
    cov.block<3, 3>(9, 9) = Eigen::Matrix3d::Identity() * n.gyro_random_walk * n.gyro_random_walk * dt;
    cov.block<3, 3>(12, 12) = Eigen::Matrix3d::Identity() * n.accel_random_walk * n.accel_random_walk * dt;
    // Guard the rotation/velocity blocks of a very short interval from a singular covariance.
    cov += Eigen::Matrix<double, 15, 15>::Identity() * 1e-12;
    sqrt_information_ = Eigen::LLT<Eigen::Matrix<double, 15, 15>>(cov.inverse()).matrixL().transpose();
    if (!bias_walk) sqrt_information_.bottomRows<6>().setZero();
    dq_ = Eigen::Quaterniond(pre_->DeltaR()).normalized();
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    using Eigen::Matrix3d;
    using Eigen::Vector3d;
    const Eigen::Map<const Vector3d> p_i(parameters[0]), p_j(parameters[2]);
    const Eigen::Map<const Eigen::Quaterniond> q_i(parameters[0] + 3), q_j(parameters[2] + 3);
    const Eigen::Map<const Vector3d> v_i(parameters[1]), bg_i(parameters[1] + 3),
        ba_i(parameters[1] + 6);
    const Eigen::Map<const Vector3d> v_j(parameters[3]), bg_j(parameters[3] + 3),
        ba_j(parameters[3] + 6);
    const Vector3d dbg = bg_i - pre_->GyroBias();
    const Vector3d dba = ba_i - pre_->AccelBias();
    const double dt = pre_->DeltaTime();
    const Vector3d g(0.0, 0.0, -kGravity);

    const Vector3d phi = pre_->dR_dbg() * dbg;
    const Eigen::Quaterniond dq = dq_ * QuaternionExp(phi);
    const Eigen::Quaterniond error = dq.conjugate() * (q_i.conjugate() * q_j);
    const Matrix3d Ri_t = q_i.conjugate().toRotationMatrix();
    const Vector3d dv_world = v_j - v_i - g * dt;
    const Vector3d dp_world = p_j - p_i - v_i * dt - 0.5 * dt * dt * g;

    Eigen::Matrix<double, 15, 1> r;
    r.segment<3>(0) = QuaternionLog(error);
    r.segment<3>(3) = Ri_t * dv_world - (pre_->DeltaV() + pre_->dv_dbg() * dbg + pre_->dv_dba() * dba);
    r.segment<3>(6) = Ri_t * dp_world - (pre_->DeltaP() + pre_->dp_dbg() * dbg + pre_->dp_dba() * dba);
    r.segment<3>(9) = bg_j - bg_i;
    r.segment<3>(12) = ba_j - ba_i;
    Eigen::Map<Eigen::Matrix<double, 15, 1>> weighted(residuals);
    weighted = sqrt_information_ * r;
    if (jacobians == nullptr) return true;

    const Matrix3d Jr_inv = InverseRightJacobianSO3(r.segment<3>(0));
    const Matrix3d I = Matrix3d::Identity();
    if (jacobians[0] != nullptr) {
      // Tangent (p_i, phi_i), then phi_i onto the stored quaternion.
      Eigen::Matrix<double, 15, 6> J = Eigen::Matrix<double, 15, 6>::Zero();
      J.block<3, 3>(0, 3) = -Jr_inv * (q_j.conjugate() * q_i).toRotationMatrix();
      J.block<3, 3>(3, 3) = Skew(Ri_t * dv_world);
      J.block<3, 3>(6, 0) = -Ri_t;
      J.block<3, 3>(6, 3) = Skew(Ri_t * dp_world);
      WritePoseJacobian(J, q_i, jacobians[0]);
    }
    if (jacobians[1] != nullptr) {
      Eigen::Matrix<double, 15, 9> J = Eigen::Matrix<double, 15, 9>::Zero();
      J.block<3, 3>(0, 3) = -Jr_inv * error.conjugate().toRotationMatrix() *
                            RightJacobianSO3(phi) * pre_->dR_dbg();
      J.block<3, 3>(3, 0) = -Ri_t;
      J.block<3, 3>(3, 3) = -pre_->dv_dbg();
      J.block<3, 3>(3, 6) = -pre_->dv_dba();
      J.block<3, 3>(6, 0) = -Ri_t * dt;
      J.block<3, 3>(6, 3) = -pre_->dp_dbg();
      J.block<3, 3>(6, 6) = -pre_->dp_dba();
      J.block<3, 3>(9, 3) = -I;
      J.block<3, 3>(12, 6) = -I;
      Eigen::Map<Eigen::Matrix<double, 15, 9, Eigen::RowMajor>> out(jacobians[1]);
      out = sqrt_information_ * J;
    }
    if (jacobians[2] != nullptr) {
      Eigen::Matrix<double, 15, 6> J = Eigen::Matrix<double, 15, 6>::Zero();
      J.block<3, 3>(0, 3) = Jr_inv;
      J.block<3, 3>(6, 0) = Ri_t;
      WritePoseJacobian(J, q_j, jacobians[2]);
    }
    if (jacobians[3] != nullptr) {
      Eigen::Matrix<double, 15, 9> J = Eigen::Matrix<double, 15, 9>::Zero();
      J.block<3, 3>(3, 0) = Ri_t;
      J.block<3, 3>(9, 3) = I;
      J.block<3, 3>(12, 6) = I;
      Eigen::Map<Eigen::Matrix<double, 15, 9, Eigen::RowMajor>> out(jacobians[3]);
      out = sqrt_information_ * J;
    }
    return true;
  }

  static ceres::CostFunction* Create(std::shared_ptr<const ImuPreintegration> pre,
                                     bool bias_walk = true) {
    return new ImuFactor(std::move(pre), bias_walk);
  }

  static constexpr double kGravity = 9.80665;

 private:
  // J: the residual against (p, phi) of one pose, phi the body-frame rotation perturbation.
  // phi = 2 vec(q^-1 dq) for a change dq of the stored (x y z w) coordinates.
  void WritePoseJacobian(const Eigen::Matrix<double, 15, 6>& J, const Eigen::Quaterniond& q,
                         double* out) const {
    Eigen::Matrix<double, 15, 7> ambient;
    ambient.leftCols<3>() = J.leftCols<3>();
    ambient.rightCols<4>() = J.rightCols<3>() * BodyRotationOfQuaternion(q);
    Eigen::Map<Eigen::Matrix<double, 15, 7, Eigen::RowMajor>> jacobian(out);
    jacobian = sqrt_information_ * ambient;
  }

  std::shared_ptr<const ImuPreintegration> pre_;
  Eigen::Quaterniond dq_;
  Eigen::Matrix<double, 15, 15> sqrt_information_;
};

}  // namespace pipeslam
