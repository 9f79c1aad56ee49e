// Levenberg-Marquardt over a built ceres::Problem, its linear solves by our block Cholesky
// (block_cholesky.h) instead of Ceres' CHOLMOD: for the mission-end smoothing of a whole
// keyframe chain, where the factorisation was most of the time.
//
// It follows Ceres' trust-region minimizer with its Levenberg-Marquardt strategy as Ceres 2.1
// documents and runs it by default, so that a problem solved either way takes the same steps:
// the Jacobian's columns scaled once at the start by 1 / (1 + |column|), the damping
// diag(J^T J) / radius with the diagonal clamped to [1e-6, 1e32], a step accepted when it
// achieves more than 1e-3 of the model's decrease, the radius then divided by
// max(1/3, 1 - (2 rho - 1)^3) and otherwise divided by a factor that doubles with each refusal;
// the robust losses' residuals and Jacobians corrected as Ceres' Corrector does (Triggs et al.,
// with the curvature term dropped where rho'' <= 0); the function, parameter and gradient
// tolerances and the iteration callbacks as Ceres applies them, callbacks seeing the current
// iterate in the parameter blocks.
//
// Not supported (none of pipeslam's problems has them): parameter bounds, evaluation callbacks,
// inner iterations, non-monotonic steps.
#pragma once

#include <string>
#include <vector>

namespace ceres {
class Problem;
class IterationCallback;
}  // namespace ceres

namespace pipeslam {

struct BlockSolveOptions {
  int max_iterations = 50;
  double function_tolerance = 1e-6;  // Ceres' defaults
  double parameter_tolerance = 1e-8;
  double gradient_tolerance = 1e-10;
  double initial_trust_region_radius = 1e4;
  unsigned threads = 1;  // residuals and Jacobians evaluated on this many threads
  std::vector<ceres::IterationCallback*> callbacks;
};

struct BlockSolveSummary {
  bool usable = false;  // as Ceres' Summary::IsSolutionUsable
  int iterations = 0;   // as Ceres' Summary::iterations.size(): the start included
  double initial_cost = 0.0;
  double final_cost = 0.0;
  std::string message;
  double preprocessor_s = 0.0;  // the pattern, the ordering and the symbolic factorisation
  double residual_s = 0.0;
  double jacobian_s = 0.0;
  double linear_solver_s = 0.0;  // forming J^T J, factoring and solving
};

// groups: parameter blocks ordered and factored together as one node (a keyframe's pose with
// its speed and biases); every other free block is a node of its own. On return the parameter
// blocks hold the last accepted iterate (the start when no step was taken).
BlockSolveSummary SolveBlockLevenbergMarquardt(ceres::Problem& problem,
                                               const std::vector<std::vector<double*>>& groups,
                                               const BlockSolveOptions& options);

}  // namespace pipeslam
