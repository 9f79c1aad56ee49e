// SO(3) pieces for the factors that give Ceres analytic Jacobians: the rotation vector of a
// unit quaternion, the inverse right Jacobian, and the derivative of a small rotation with
// respect to the quaternion's four stored coordinates (x y z w, Eigen's order). A factor
// differentiates against a rotation perturbation and maps the result through the latter;
// Ceres' manifold then takes the quaternion coordinates to its own tangent.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>

#include "estimation/imu_preintegration.h"  // Skew, ExpSO3, LogSO3, RightJacobianSO3

namespace pipeslam {

inline Eigen::Quaterniond QuaternionExp(const Eigen::Vector3d& phi) {
  const double angle = phi.norm();
  if (angle < 1e-12) return Eigen::Quaterniond(1.0, 0.5 * phi.x(), 0.5 * phi.y(), 0.5 * phi.z());
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, phi / angle));
}

// The rotation vector of a unit quaternion, its angle in [0, pi].
inline Eigen::Vector3d QuaternionLog(const Eigen::Quaterniond& q) {
  const double sign = q.w() < 0.0 ? -1.0 : 1.0;
  const Eigen::Vector3d v = sign * q.vec();
  const double s = v.norm();
  if (s < 1e-12) return 2.0 * v;
  return 2.0 * std::atan2(s, sign * q.w()) / s * v;
}

// Jr^-1(phi): Log(Exp(phi) Exp(d)) = phi + Jr^-1(phi) d to first order. Jl^-1(phi) is its
// transpose.
inline Eigen::Matrix3d InverseRightJacobianSO3(const Eigen::Vector3d& phi) {
  const double a = phi.norm();
  const Eigen::Matrix3d K = Skew(phi);
  if (a < 1e-6) return Eigen::Matrix3d::Identity() + 0.5 * K + K * K / 12.0;
  return Eigen::Matrix3d::Identity() + 0.5 * K +
         (1.0 / (a * a) - (1.0 + std::cos(a)) / (2.0 * a * std::sin(a))) * K * K;
}

// d phi / d q for the body-frame perturbation R Exp(phi): phi = 2 vec(q^-1 dq).
inline Eigen::Matrix<double, 3, 4> BodyRotationOfQuaternion(const Eigen::Quaterniond& q) {
  Eigen::Matrix<double, 3, 4> m;
  m.leftCols<3>() = 2.0 * (q.w() * Eigen::Matrix3d::Identity() - Skew(q.vec()));
  m.col(3) = -2.0 * q.vec();
  return m;
}

// d theta / d q for the world-frame perturbation Exp(theta) R: theta = 2 vec(dq q^-1).
inline Eigen::Matrix<double, 3, 4> WorldRotationOfQuaternion(const Eigen::Quaterniond& q) {
  Eigen::Matrix<double, 3, 4> m;
  m.leftCols<3>() = 2.0 * (q.w() * Eigen::Matrix3d::Identity() + Skew(q.vec()));
  m.col(3) = -2.0 * q.vec();
  return m;
}

}  // namespace pipeslam
