#include "estimation/solve_checked.h"

#include <ceres/ceres.h>

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <ctime>
#include <limits>
#include <memory>
#include <unordered_set>

#include "estimation/block_levenberg_marquardt.h"

namespace pipeslam {
namespace {

// Ends the solve once an accepted step has moved no keyframe's position by more than a bound.
// Ceres writes each accepted iterate into the parameter blocks (update_state_every_iteration),
// so the keyframes read here are the current estimate.
class StepConvergence final : public ceres::IterationCallback {
 public:
  StepConvergence(const std::vector<std::pair<std::vector<Keyframe>*, int>>& graphs, double bound_m)
      : graphs_(graphs), bound_m_(bound_m) {
    Snapshot();
  }
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& summary) override {
    if (summary.iteration == 0) return ceres::SOLVER_CONTINUE;
    // A step refused after one that moved nothing by a centimetre: the quadratic model no
    // longer predicts the cost at this scale, and shrinking the region only crawls on.
    if (!summary.step_is_successful) {
      return last_largest_m_ < 10.0 * bound_m_ ? ceres::SOLVER_TERMINATE_SUCCESSFULLY : ceres::SOLVER_CONTINUE;
    }
    double largest = 0.0;
    std::size_t i = 0;
    for (const auto& [g, first] : graphs_) {
      for (auto k = g->begin() + first; k != g->end(); ++k, ++i) {
        const Eigen::Map<const Eigen::Vector3d> p(k->pose.data());
        largest = std::max(largest, (p - positions_[i]).norm());
      }
    }
    Snapshot();
    last_largest_m_ = largest;
    return largest < bound_m_ ? ceres::SOLVER_TERMINATE_SUCCESSFULLY : ceres::SOLVER_CONTINUE;
  }

 private:
  void Snapshot() {
    positions_.clear();
    for (const auto& [g, first] : graphs_) {
      for (auto k = g->begin() + first; k != g->end(); ++k) positions_.emplace_back(k->pose[0], k->pose[1], k->pose[2]);
    }
  }
  std::vector<std::pair<std::vector<Keyframe>*, int>> graphs_;
  double bound_m_;
  double last_largest_m_ = std::numeric_limits<double>::infinity();
  std::vector<Eigen::Vector3d> positions_;
};

class Abandon final : public ceres::IterationCallback {
 public:
  explicit Abandon(const std::function<bool()>& when) : when_(when) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& summary) override {
    return summary.step_is_successful && when_() ? ceres::SOLVER_ABORT : ceres::SOLVER_CONTINUE;
  }

 private:
  const std::function<bool()>& when_;
};

// The calling thread's CPU time so far.
double ThreadCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

}  // namespace

SolveStart SolveStart::Now() { return {std::chrono::steady_clock::now(), ThreadCpuSeconds()}; }

SolveReport SolveChecked(ceres::Problem& problem,
                         const std::vector<std::pair<std::vector<Keyframe>*, int>>& graphs,
                         const SolveLimits& limits, const SolveStart& start) {
  SolveReport report;
  std::vector<std::vector<Keyframe>> before;
  for (const auto& [g, first] : graphs) before.emplace_back(g->begin() + first, g->end());
  ceres::Solver::Options options;
  options.max_num_iterations = limits.max_iterations;
  options.function_tolerance = limits.function_tolerance;
  options.parameter_tolerance = limits.parameter_tolerance;
  options.initial_trust_region_radius = limits.initial_trust_region_radius;
  options.linear_solver_type = limits.sparse || problem.NumParameterBlocks() > 100 ? ceres::SPARSE_NORMAL_CHOLESKY
                                                                  : ceres::DENSE_NORMAL_CHOLESKY;
  options.num_threads = limits.threads;
  options.logging_type = ceres::SILENT;
  std::unique_ptr<StepConvergence> converged;
  if (limits.converged_step_m > 0.0) {
    converged = std::make_unique<StepConvergence>(graphs, limits.converged_step_m);
    options.update_state_every_iteration = true;
    options.callbacks.push_back(converged.get());
  }
  std::unique_ptr<Abandon> abandon;
  if (limits.abandon) {
    abandon = std::make_unique<Abandon>(limits.abandon);
    options.update_state_every_iteration = true;
    options.callbacks.push_back(abandon.get());
  }
  BlockSolveSummary summary;
  if (limits.block_cholesky) {
    BlockSolveOptions block;
    block.max_iterations = options.max_num_iterations;
    block.function_tolerance = options.function_tolerance;
    block.parameter_tolerance = options.parameter_tolerance;
    block.gradient_tolerance = options.gradient_tolerance;
    block.initial_trust_region_radius = options.initial_trust_region_radius;
    block.threads = static_cast<unsigned>(std::max(1, limits.threads));
    block.callbacks = options.callbacks;
    // A keyframe's pose with its speed and biases: one node of the factorisation.
    std::vector<std::vector<double*>> groups;
    for (const auto& [g, first] : graphs) {
      for (auto k = g->begin() + first; k != g->end(); ++k)
        groups.push_back({k->pose.data(), k->speed_bias.data()});
    }
    summary = SolveBlockLevenbergMarquardt(problem, groups, block);
  } else {
    ceres::Solver::Summary ceres_summary;
    ceres::Solve(options, &problem, &ceres_summary);
    const ceres::Solver::Summary& c = ceres_summary;
    summary = {c.IsSolutionUsable(),
               static_cast<int>(c.iterations.size()),
               c.initial_cost,
               c.final_cost,
               c.message,
               c.preprocessor_time_in_seconds,
               c.residual_evaluation_time_in_seconds,
               c.jacobian_evaluation_time_in_seconds,
               c.linear_solver_time_in_seconds};
  }
  report.usable = summary.usable;
  report.iterations = summary.iterations;
  report.final_cost = summary.final_cost;
  report.preprocessor_s = summary.preprocessor_s;
  report.residual_s = summary.residual_s;
  report.jacobian_s = summary.jacobian_s;
  report.linear_solver_s = summary.linear_solver_s;
  if (!report.usable) report.message = summary.message;
  bool finite = true;
  for (const auto& [g, first] : graphs) {
    for (auto k = g->begin() + first; k != g->end(); ++k) {
      for (double v : k->pose) finite = finite && std::isfinite(v);
      for (double v : k->speed_bias) finite = finite && std::isfinite(v);
    }
  }
  if (!report.usable || !finite) {
    for (std::size_t i = 0; i < graphs.size(); ++i) {
      std::copy(before[i].begin(), before[i].end(), graphs[i].first->begin() + graphs[i].second);
    }
    report.usable = false;
    if (!finite) report.message = "solution not finite; estimate kept";
  }
  for (const auto& [g, first] : graphs) {
    for (auto k = g->begin() + first; k != g->end(); ++k) {
      Eigen::Map<Eigen::Quaterniond>(k->pose.data() + 3).normalize();
    }
  }
  report.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start.wall).count();
  report.thread_cpu_seconds = ThreadCpuSeconds() - start.thread_cpu_s;
  return report;
}

bool PoseCovariance(ceres::Problem& problem, const double* pose, Eigen::Matrix<double, 6, 6>* covariance) {
  // The blocks in the order the residuals first use them (the order they were added):
  // Problem::GetParameterBlocks lists them by address, which changes from run to run and with
  // it the summation order (the NEES differed in its twelfth digit between identical runs).
  std::vector<double*> all, free;
  {
    std::vector<ceres::ResidualBlockId> residuals;
    problem.GetResidualBlocks(&residuals);
    std::unordered_set<const double*> seen;
    std::vector<double*> blocks;
    for (const ceres::ResidualBlockId r : residuals) {
      problem.GetParameterBlocksForResidualBlock(r, &blocks);
      for (double* b : blocks) {
        if (seen.insert(b).second) all.push_back(b);
      }
    }
    std::vector<double*> listed;
    problem.GetParameterBlocks(&listed);
    for (double* b : listed) {
      if (seen.insert(b).second) all.push_back(b);  // no residual uses it
    }
  }
  int column = -1, columns = 0;
  for (double* b : all) {
    if (problem.IsParameterBlockConstant(b)) continue;
    if (b == pose) column = columns;
    free.push_back(b);
    columns += problem.ParameterBlockTangentSize(b);
  }
  if (column < 0 || problem.ParameterBlockTangentSize(const_cast<double*>(pose)) != 6) return false;
  ceres::Problem::EvaluateOptions evaluate;
  evaluate.parameter_blocks = free;
  ceres::CRSMatrix crs;
  if (!problem.Evaluate(evaluate, nullptr, nullptr, nullptr, &crs) || crs.num_cols != columns) return false;
  std::vector<Eigen::Triplet<double>> entries;
  entries.reserve(crs.values.size());
  for (int row = 0; row < crs.num_rows; ++row) {
    for (int i = crs.rows[row]; i < crs.rows[row + 1]; ++i) entries.emplace_back(row, crs.cols[i], crs.values[i]);
  }
  Eigen::SparseMatrix<double> J(crs.num_rows, crs.num_cols);
  J.setFromTriplets(entries.begin(), entries.end());
  Eigen::SparseMatrix<double> H = (J.transpose() * J).pruned();
  // Jacobi scaling: the diagonal spans ten orders of magnitude (standstills, metres of drift).
  Eigen::VectorXd d(columns);
  for (int c = 0; c < columns; ++c) {
    const double h = H.coeff(c, c);
    if (!(h > 0.0) || !std::isfinite(h)) return false;  // a free direction nothing measures
    d[c] = 1.0 / std::sqrt(h);
  }
  H = d.asDiagonal() * H * d.asDiagonal();
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(H);
  if (ldlt.info() != Eigen::Success || (ldlt.vectorD().array() <= 0.0).any()) return false;
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(columns, 6);
  for (int i = 0; i < 6; ++i) rhs(column + i, i) = d[column + i];
  const Eigen::MatrixXd x = d.asDiagonal() * ldlt.solve(rhs);
  *covariance = x.middleRows(column, 6);
  *covariance = 0.5 * (*covariance + covariance->transpose()).eval();
  return covariance->allFinite();
}

}  // namespace pipeslam
