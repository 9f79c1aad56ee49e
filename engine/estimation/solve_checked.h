// One solve of a keyframe problem: Levenberg-Marquardt with the limits below, the summary
// checked, and the previous estimate put back when the solution is not usable (robot_graph.cpp
// and joint_window.cpp build the problems).
#pragma once

#include <Eigen/Core>
#include <chrono>
#include <functional>
#include <utility>
#include <vector>

#include "estimation/robot_graph.h"

namespace ceres {
class Problem;
}

namespace pipeslam {

struct SolveLimits {
  int max_iterations = 4;
  // Levenberg-Marquardt's first trust region. Ceres' default (1e4) damps the first steps of
  // these problems hard: a standstill's 1e-4 m sigma puts 1e8 on the diagonal, and the region
  // only triples per successful step, so a window of four iterations ended with a large
  // accelerometer bias barely begun and the full smoothings took several times the iterations
  // (the README has the measurements). The problems start near their solution (warm started),
  // so Gauss-Newton-like first steps are the right ones; a step that raises the cost still
  // shrinks the region.
  double initial_trust_region_radius = 1e10;
  double function_tolerance = 1e-6;   // Ceres' default
  double parameter_tolerance = 1e-8;  // Ceres' default
  double converged_step_m = 0.0;      // 0: Ceres' tolerances only
  int threads = 1;
  // A sparse Cholesky however small the problem: the joint window's information is a band
  // (the two chains) plus its prior, and forming the dense J^T J of all its columns was the
  // larger part of its solve.
  bool sparse = false;
  // Our block Cholesky (block_levenberg_marquardt.h) instead of Ceres' solver: for a whole
  // mission's smoothing, whose factorisations by CHOLMOD were most of its time.
  bool block_cholesky = false;
  // Asked after each accepted iteration, with the iterate in the parameter blocks: true abandons
  // the solve (not usable, the graphs as they were). For a solve whose end would be refused
  // anyway once it has gone where this looks (a chain stretching its wheels to a far fix).
  std::function<bool()> abandon;
};

// When a solve began (building its problem included): the wall clock and the thread's CPU time.
struct SolveStart {
  std::chrono::steady_clock::time_point wall;
  double thread_cpu_s = 0.0;
  static SolveStart Now();
};

// graphs: the keyframe lists and the first index the problem may change. The report's seconds
// and thread_cpu_seconds run from `start` to the solve's end.
SolveReport SolveChecked(ceres::Problem& problem,
                         const std::vector<std::pair<std::vector<Keyframe>*, int>>& graphs,
                         const SolveLimits& limits, const SolveStart& start);

// The covariance of one pose block at the problem's current estimate, in Ceres' tangent
// [dp, dq] (dq half the rotation angle): the inverse of J^T J over every free block, by a
// sparse LDLT of the Jacobi-scaled information. Ceres' own Covariance with DENSE_SVD treats
// directions whose information is below 1e-14 of the largest as absent and gives them zero
// variance; in a window whose standstills put 1e8 and more on the diagonal, that is the
// heading-driven drift across the pipe of a 4 km mission. False if the information is
// singular.
bool PoseCovariance(ceres::Problem& problem, const double* pose, Eigen::Matrix<double, 6, 6>* covariance);

}  // namespace pipeslam
