// A straight pipe's axis as a line with four parameters about where it was first seen (see
// factors/pipe_axis_factor.h for the model). Eigen only: graphs hold these without Ceres.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace pipeslam {

template <typename T>
void AcrossAxisBasis(const Eigen::Matrix<T, 3, 1>& d, Eigen::Matrix<T, 3, 1>* e1,
                     Eigen::Matrix<T, 3, 1>* e2) {
  // Pipes are laid near level: d x z is well defined. (A vertical shaft would need another
  // helper; routes here do not climb shafts.)
  const Eigen::Matrix<T, 3, 1> z(T(0), T(0), T(1));
  *e1 = d.cross(z).normalized();
  *e2 = d.cross(*e1);
}

// The line in the world from its four parameters l: x = x0 + l0 e1 + l1 e2 on it, direction
// d = normalise(d0 + l2 e1 + l3 e2).
struct StraightFrame {
  Eigen::Vector3d x0, d0, e1, e2;
  static StraightFrame Through(const Eigen::Vector3d& x0, const Eigen::Vector3d& d0) {
    StraightFrame f;
    f.x0 = x0;
    f.d0 = d0.normalized();
    AcrossAxisBasis(f.d0, &f.e1, &f.e2);
    return f;
  }
  template <typename T>
  void Line(const T* l, Eigen::Matrix<T, 3, 1>* x, Eigen::Matrix<T, 3, 1>* d) const {
    *x = x0.cast<T>() + l[0] * e1.cast<T>() + l[1] * e2.cast<T>();
    *d = (d0.cast<T>() + l[2] * e1.cast<T>() + l[3] * e2.cast<T>()).normalized();
  }
};
constexpr int kStraightSize = 4;

}  // namespace pipeslam
