#include "estimation/block_levenberg_marquardt.h"

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <unordered_map>

#include "core/parallel_for.h"
#include "estimation/block_cholesky.h"

namespace pipeslam {
namespace {

using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using BlockMap = Eigen::Map<Eigen::MatrixXd, 0, Eigen::OuterStride<>>;

// Ceres' LevenbergMarquardtStrategy and TrustRegionMinimizer defaults.
constexpr double kMinDiagonal = 1e-6;
constexpr double kMaxDiagonal = 1e32;
constexpr double kMinRelativeDecrease = 1e-3;
constexpr double kMaxTrustRegionRadius = 1e16;
constexpr double kMinTrustRegionRadius = 1e-32;
constexpr int kMaxConsecutiveInvalidSteps = 5;

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

struct FreeBlock {
  double* values = nullptr;
  int ambient = 0, tangent = 0;
  const ceres::Manifold* manifold = nullptr;
  int node = 0, in_node = 0;      // its node and its first column within it
  int column = 0;                 // its first column of the whole system (BlockCholesky's offsets)
  std::size_t plus_jacobian = 0;  // its ambient x tangent Plus Jacobian in plus_jacobians
  std::size_t saved = 0;          // its values in the saved iterate
};

struct Term {
  const ceres::CostFunction* cost = nullptr;
  const ceres::LossFunction* loss = nullptr;
  int residuals = 0;
  int first = 0, count = 0;     // its parameters in Problem's order, in params
  std::size_t residual_at = 0;  // in residuals
  int update_first = 0, updates = 0;
};

struct TermParameter {
  int block = -1;               // in blocks; -1: held constant
  std::size_t jacobian_at = 0;  // its residuals x tangent Jacobian (row-major) in jacobians
};

// J_p^T J_q of one term into its place in the factorisation's storage.
struct Update {
  int p = 0, q = 0;  // indices in params
  std::size_t at = 0;
  int stride = 0;
  bool transposed = false;  // the place holds J_q^T J_p
};

class Solver {
 public:
  Solver(ceres::Problem& problem, const std::vector<std::vector<double*>>& groups,
         const BlockSolveOptions& options);
  BlockSolveSummary Run();

 private:
  bool Evaluate(bool with_jacobians, double* cost);
  void Gradient();
  void Assemble(double radius);
  bool SolveStep(double radius, double* model_cost_change);
  double ModelCostChange();
  void Save();
  void Restore();
  void MoveToCandidate();
  double GradientMaxNorm();
  double SavedNorm() const;
  // The callbacks on the current iterate; false once one of them ends the solve.
  bool RunCallbacks(const ceres::IterationSummary& summary, BlockSolveSummary& out);

  const BlockSolveOptions& options_;
  std::vector<FreeBlock> blocks_;
  std::vector<Term> terms_;
  std::vector<TermParameter> params_;
  std::vector<const double*> values_;  // per params_ entry, for CostFunction::Evaluate
  std::vector<Update> updates_;
  std::unique_ptr<BlockCholesky> cholesky_;
  std::vector<double> residuals_, candidate_residuals_, jacobians_, plus_jacobians_, saved_;
  Eigen::VectorXd scaling_, gradient_, step_;
  double gradient_max_norm_ = 0.0;        // of the iterate's gradient (GradientMaxNorm)
  std::size_t max_ambient_jacobian_ = 0;  // the most any one term needs
  double preprocessor_s_ = 0.0;
};

Solver::Solver(ceres::Problem& problem, const std::vector<std::vector<double*>>& groups,
               const BlockSolveOptions& options)
    : options_(options) {
  const auto t0 = std::chrono::steady_clock::now();
  std::unordered_map<const double*, int> block_of;
  std::vector<int> node_sizes;
  const auto add_block = [&](double* values, int node) {
    if (block_of.count(values) || problem.IsParameterBlockConstant(values)) return false;
    const int tangent = problem.ParameterBlockTangentSize(values);
    if (tangent == 0) return false;
    FreeBlock b;
    b.values = values;
    b.ambient = problem.ParameterBlockSize(values);
    b.tangent = tangent;
    b.manifold = problem.GetManifold(values);
    b.node = node;
    b.in_node = node_sizes[static_cast<std::size_t>(node)];
    node_sizes[static_cast<std::size_t>(node)] += tangent;
    block_of[values] = static_cast<int>(blocks_.size());
    blocks_.push_back(b);
    return true;
  };
  for (const auto& group : groups) {
    node_sizes.push_back(0);
    for (double* values : group) {
      if (problem.HasParameterBlock(values))
        add_block(values, static_cast<int>(node_sizes.size()) - 1);
    }
    if (node_sizes.back() == 0) node_sizes.pop_back();
  }
  // The other blocks in the order the residual blocks name them: Problem lists its parameter
  // blocks by address, which would number the nodes (and so break AMD's ties, and round the
  // factorisation) differently from one process to the next.
  const auto add_own_node = [&](double* values) {
    node_sizes.push_back(0);
    if (!add_block(values, static_cast<int>(node_sizes.size()) - 1)) node_sizes.pop_back();
  };
  std::vector<ceres::ResidualBlockId> ids;
  problem.GetResidualBlocks(&ids);
  std::vector<double*> term_values;
  std::vector<int> term_first(1, 0);  // each residual block's parameters in values_
  for (const ceres::ResidualBlockId id : ids) {
    problem.GetParameterBlocksForResidualBlock(id, &term_values);
    for (double* values : term_values) {
      values_.push_back(values);
      add_own_node(values);
    }
    term_first.push_back(static_cast<int>(values_.size()));
  }
  std::vector<double*> unused;  // by no residual block: nodes that touch nothing
  problem.GetParameterBlocks(&unused);
  for (double* values : unused) add_own_node(values);
  std::vector<std::pair<int, int>> pairs;
  std::size_t residuals = 0, jacobians = 0;
  for (std::size_t r = 0; r < ids.size(); ++r) {
    Term t;
    t.cost = problem.GetCostFunctionForResidualBlock(ids[r]);
    t.loss = problem.GetLossFunctionForResidualBlock(ids[r]);
    t.residuals = t.cost->num_residuals();
    t.residual_at = residuals;
    residuals += static_cast<std::size_t>(t.residuals);
    t.first = term_first[r];
    t.count = term_first[r + 1] - term_first[r];
    std::size_t ambient = 0;  // the term's Jacobians before their manifolds' Plus Jacobians
    for (int k = t.first; k < t.first + t.count; ++k) {
      TermParameter p;
      const auto found = block_of.find(values_[static_cast<std::size_t>(k)]);
      if (found != block_of.end()) {
        p.block = found->second;
        p.jacobian_at = jacobians;
        const FreeBlock& b = blocks_[static_cast<std::size_t>(p.block)];
        jacobians += static_cast<std::size_t>(t.residuals * b.tangent);
        if (b.manifold) ambient += static_cast<std::size_t>(t.residuals * b.ambient);
      }
      params_.push_back(p);
    }
    max_ambient_jacobian_ = std::max(max_ambient_jacobian_, ambient);
    for (int a = t.first; a < t.first + t.count; ++a) {
      for (int c = a + 1; c < t.first + t.count; ++c) {
        const int ba = params_[static_cast<std::size_t>(a)].block,
                  bc = params_[static_cast<std::size_t>(c)].block;
        if (ba < 0 || bc < 0) continue;
        const int na = blocks_[static_cast<std::size_t>(ba)].node,
                  nc = blocks_[static_cast<std::size_t>(bc)].node;
        if (na != nc) pairs.emplace_back(na, nc);
      }
    }
    terms_.push_back(t);
  }
  cholesky_ = std::make_unique<BlockCholesky>(node_sizes, pairs);
  for (FreeBlock& b : blocks_) b.column = cholesky_->Offset(b.node) + b.in_node;

  // Each term's J_p^T J_q into the lower triangle of the stored matrix.
  std::size_t plus = 0, saved = 0;
  for (FreeBlock& b : blocks_) {
    if (b.manifold) {
      b.plus_jacobian = plus;
      plus += static_cast<std::size_t>(b.ambient * b.tangent);
    }
    b.saved = saved;
    saved += static_cast<std::size_t>(b.ambient);
  }
  for (Term& t : terms_) {
    t.update_first = static_cast<int>(updates_.size());
    for (int a = t.first; a < t.first + t.count; ++a) {
      for (int c = a; c < t.first + t.count; ++c) {
        const int ba = params_[static_cast<std::size_t>(a)].block,
                  bc = params_[static_cast<std::size_t>(c)].block;
        if (ba < 0 || bc < 0) continue;
        const FreeBlock& pa = blocks_[static_cast<std::size_t>(ba)];
        const FreeBlock& pc = blocks_[static_cast<std::size_t>(bc)];
        Update u;
        const BlockCholesky::Slot slot = cholesky_->Locate(pa.node, pc.node);
        u.stride = slot.stride;
        // rows of a by columns of c, or the transpose where the place holds c's rows.
        bool rows_of_c = slot.transposed;
        if (pa.node == pc.node) rows_of_c = pc.in_node > pa.in_node;
        u.p = a;
        u.q = c;
        u.transposed = rows_of_c;
        const int row = rows_of_c ? pc.in_node : pa.in_node,
                  col = rows_of_c ? pa.in_node : pc.in_node;
        u.at = slot.offset + static_cast<std::size_t>(row) +
               static_cast<std::size_t>(col) * static_cast<std::size_t>(slot.stride);
        updates_.push_back(u);
      }
    }
    t.updates = static_cast<int>(updates_.size()) - t.update_first;
  }
  residuals_.assign(residuals, 0.0);
  candidate_residuals_.assign(residuals, 0.0);
  jacobians_.assign(jacobians, 0.0);
  plus_jacobians_.assign(plus, 0.0);
  saved_.assign(saved, 0.0);
  scaling_ = Eigen::VectorXd::Ones(cholesky_->Dimension());
  gradient_.setZero(cholesky_->Dimension());
  step_.setZero(cholesky_->Dimension());
  preprocessor_s_ = Seconds(t0);
}

bool Solver::Evaluate(bool with_jacobians, double* cost) {
  const unsigned threads = std::max(
      1u, std::min<unsigned>(options_.threads, static_cast<unsigned>(terms_.size() / 64 + 1)));
  if (with_jacobians) {
    ParallelFor(threads, [&](unsigned t) {
      for (std::size_t i = t; i < blocks_.size(); i += threads) {
        const FreeBlock& b = blocks_[i];
        if (b.manifold)
          b.manifold->PlusJacobian(b.values, plus_jacobians_.data() + b.plus_jacobian);
      }
    });
  }
  std::vector<double> costs(threads, 0.0);
  std::atomic<bool> ok{true};
  ParallelFor(threads, [&](unsigned t) {
    std::vector<double*> jacobian_of;
    std::vector<double> ambient(max_ambient_jacobian_);
    const std::size_t begin = terms_.size() * t / threads, end = terms_.size() * (t + 1) / threads;
    double sum = 0.0;
    for (std::size_t i = begin; i < end && ok; ++i) {
      const Term& term = terms_[i];
      // A candidate's residuals go aside: a refused step is solved again from the iterate's.
      double* r = (with_jacobians ? residuals_ : candidate_residuals_).data() + term.residual_at;
      jacobian_of.assign(static_cast<std::size_t>(term.count), nullptr);
      std::size_t ambient_used = 0;
      if (with_jacobians) {
        for (int k = 0; k < term.count; ++k) {
          const TermParameter& p = params_[static_cast<std::size_t>(term.first + k)];
          if (p.block < 0) continue;
          const FreeBlock& b = blocks_[static_cast<std::size_t>(p.block)];
          if (!b.manifold) {
            jacobian_of[static_cast<std::size_t>(k)] = jacobians_.data() + p.jacobian_at;
          } else {
            jacobian_of[static_cast<std::size_t>(k)] = ambient.data() + ambient_used;
            ambient_used += static_cast<std::size_t>(term.residuals * b.ambient);
          }
        }
      }
      if (!term.cost->Evaluate(values_.data() + term.first, r,
                               with_jacobians ? jacobian_of.data() : nullptr)) {
        ok = false;
        break;
      }
      Eigen::Map<Eigen::VectorXd> res(r, term.residuals);
      if (!res.allFinite()) {
        ok = false;
        break;
      }
      if (with_jacobians) {
        for (int k = 0; k < term.count; ++k) {
          const TermParameter& p = params_[static_cast<std::size_t>(term.first + k)];
          if (p.block < 0) continue;
          const FreeBlock& b = blocks_[static_cast<std::size_t>(p.block)];
          if (!b.manifold) continue;
          const Eigen::Map<const RowMajor> a(jacobian_of[static_cast<std::size_t>(k)],
                                             term.residuals, b.ambient);
          const Eigen::Map<const RowMajor> plus(plus_jacobians_.data() + b.plus_jacobian, b.ambient,
                                                b.tangent);
          Eigen::Map<RowMajor>(jacobians_.data() + p.jacobian_at, term.residuals, b.tangent)
              .noalias() = a * plus;
        }
      }
      const double sq = res.squaredNorm();
      if (!term.loss) {
        sum += 0.5 * sq;
        continue;
      }
      double rho[3];
      term.loss->Evaluate(sq, rho);
      sum += 0.5 * rho[0];
      // Ceres' Corrector: the curvature correction only where rho'' > 0.
      const double sqrt_rho1 = std::sqrt(rho[1]);
      double residual_scaling = sqrt_rho1, alpha_sq_norm = 0.0;
      if (sq > 0.0 && rho[2] > 0.0) {
        const double alpha = 1.0 - std::sqrt(1.0 + 2.0 * sq * rho[2] / rho[1]);
        residual_scaling = sqrt_rho1 / (1.0 - alpha);
        alpha_sq_norm = alpha / sq;
      }
      if (with_jacobians) {
        for (int k = 0; k < term.count; ++k) {
          const TermParameter& p = params_[static_cast<std::size_t>(term.first + k)];
          if (p.block < 0) continue;
          const int n = blocks_[static_cast<std::size_t>(p.block)].tangent;
          Eigen::Map<RowMajor> j(jacobians_.data() + p.jacobian_at, term.residuals, n);
          if (alpha_sq_norm != 0.0) {
            const Eigen::RowVectorXd rj = res.transpose() * j;
            j -= alpha_sq_norm * res * rj;
          }
          j *= sqrt_rho1;
        }
      }
      res *= residual_scaling;
    }
    costs[t] = sum;
  });
  double total = 0.0;
  for (double c : costs) total += c;
  *cost = total;
  return ok && std::isfinite(total);
}

// J^T r of the scaled Jacobian, and its norm for the gradient tolerance.
void Solver::Gradient() {
  gradient_.setZero();
  for (const Term& term : terms_) {
    const Eigen::Map<const Eigen::VectorXd> r(residuals_.data() + term.residual_at, term.residuals);
    for (int k = 0; k < term.count; ++k) {
      const TermParameter& p = params_[static_cast<std::size_t>(term.first + k)];
      if (p.block < 0) continue;
      const FreeBlock& b = blocks_[static_cast<std::size_t>(p.block)];
      const Eigen::Map<const RowMajor> j(jacobians_.data() + p.jacobian_at, term.residuals,
                                         b.tangent);
      gradient_.segment(b.column, b.tangent).noalias() += j.transpose() * r;
    }
  }
  gradient_max_norm_ = GradientMaxNorm();
}

// J^T J of the scaled Jacobian with Levenberg-Marquardt's damping, into the factorisation.
void Solver::Assemble(double radius) {
  cholesky_->SetZero();
  double* values = cholesky_->Values();
  for (const Term& term : terms_) {
    for (int u = term.update_first; u < term.update_first + term.updates; ++u) {
      const Update& up = updates_[static_cast<std::size_t>(u)];
      const TermParameter& pp = params_[static_cast<std::size_t>(up.p)];
      const TermParameter& pq = params_[static_cast<std::size_t>(up.q)];
      const int np = blocks_[static_cast<std::size_t>(pp.block)].tangent;
      const int nq = blocks_[static_cast<std::size_t>(pq.block)].tangent;
      const Eigen::Map<const RowMajor> jp(jacobians_.data() + pp.jacobian_at, term.residuals, np);
      const Eigen::Map<const RowMajor> jq(jacobians_.data() + pq.jacobian_at, term.residuals, nq);
      if (up.transposed) {
        BlockMap(values + up.at, nq, np, Eigen::OuterStride<>(up.stride)).noalias() +=
            jq.transpose() * jp;
      } else {
        BlockMap(values + up.at, np, nq, Eigen::OuterStride<>(up.stride)).noalias() +=
            jp.transpose() * jq;
      }
    }
  }
  // Levenberg-Marquardt's damping on the diagonal: diag(J^T J), clamped, over the radius.
  for (const FreeBlock& b : blocks_) {
    const BlockCholesky::Slot slot = cholesky_->Locate(b.node, b.node);
    for (int k = 0; k < b.tangent; ++k) {
      double& d = values[slot.offset + static_cast<std::size_t>(b.in_node + k) *
                                           static_cast<std::size_t>(slot.stride + 1)];
      d += std::clamp(d, kMinDiagonal, kMaxDiagonal) / radius;
    }
  }
}

bool Solver::SolveStep(double radius, double* model_cost_change) {
  Assemble(radius);
  if (!cholesky_->Factorize()) return false;
  const Eigen::VectorXd rhs = -gradient_;
  cholesky_->Solve(rhs.data(), step_.data());
  if (!step_.allFinite()) return false;
  *model_cost_change = ModelCostChange();
  return *model_cost_change > 0.0;
}

// Ceres' model decrease: -(J d) . (r + J d / 2), J and d both scaled.
double Solver::ModelCostChange() {
  double change = 0.0;
  Eigen::VectorXd m;
  for (const Term& term : terms_) {
    m.setZero(term.residuals);
    for (int k = 0; k < term.count; ++k) {
      const TermParameter& p = params_[static_cast<std::size_t>(term.first + k)];
      if (p.block < 0) continue;
      const FreeBlock& b = blocks_[static_cast<std::size_t>(p.block)];
      m.noalias() +=
          Eigen::Map<const RowMajor>(jacobians_.data() + p.jacobian_at, term.residuals, b.tangent) *
          step_.segment(b.column, b.tangent);
    }
    const Eigen::Map<const Eigen::VectorXd> r(residuals_.data() + term.residual_at, term.residuals);
    change -= m.dot(r + 0.5 * m);
  }
  return change;
}

void Solver::Save() {
  for (const FreeBlock& b : blocks_)
    std::copy(b.values, b.values + b.ambient, saved_.data() + b.saved);
}

void Solver::Restore() {
  for (const FreeBlock& b : blocks_)
    std::copy(saved_.data() + b.saved, saved_.data() + b.saved + b.ambient, b.values);
}

// x + S d, block by block through each block's manifold, from the saved iterate.
void Solver::MoveToCandidate() {
  Eigen::VectorXd delta;
  for (const FreeBlock& b : blocks_) {
    delta = step_.segment(b.column, b.tangent).cwiseProduct(scaling_.segment(b.column, b.tangent));
    const double* x = saved_.data() + b.saved;
    if (b.manifold) {
      b.manifold->Plus(x, delta.data(), b.values);
    } else {
      for (int k = 0; k < b.ambient; ++k) b.values[k] = x[k] + delta[k];
    }
  }
}

// Ceres' gradient norm: |x - Plus(x, -g)|_inf, g unscaled.
double Solver::GradientMaxNorm() {
  double norm = 0.0;
  Eigen::VectorXd minus, moved;
  for (const FreeBlock& b : blocks_) {
    minus = -gradient_.segment(b.column, b.tangent)
                 .cwiseQuotient(scaling_.segment(b.column, b.tangent));
    moved.resize(b.ambient);
    if (b.manifold) {
      b.manifold->Plus(b.values, minus.data(), moved.data());
    } else {
      moved = Eigen::Map<const Eigen::VectorXd>(b.values, b.ambient) + minus;
    }
    norm = std::max(
        norm,
        (Eigen::Map<const Eigen::VectorXd>(b.values, b.ambient) - moved).lpNorm<Eigen::Infinity>());
  }
  return norm;
}

double Solver::SavedNorm() const {
  return Eigen::Map<const Eigen::VectorXd>(saved_.data(), static_cast<Eigen::Index>(saved_.size()))
      .norm();
}

bool Solver::RunCallbacks(const ceres::IterationSummary& summary, BlockSolveSummary& out) {
  for (ceres::IterationCallback* callback : options_.callbacks) {
    const ceres::CallbackReturnType r = (*callback)(summary);
    if (r == ceres::SOLVER_ABORT) {
      out.usable = false;
      out.message = "User callback returned SOLVER_ABORT.";
      return false;
    }
    if (r == ceres::SOLVER_TERMINATE_SUCCESSFULLY) {
      out.usable = true;
      out.message = "User callback returned SOLVER_TERMINATE_SUCCESSFULLY.";
      return false;
    }
  }
  return true;
}

BlockSolveSummary Solver::Run() {
  BlockSolveSummary out;
  out.preprocessor_s = preprocessor_s_;
  const auto timed = [](double& into, auto&& f) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto r = f();
    into += Seconds(t0);
    return r;
  };
  double cost = 0.0;
  if (!timed(out.jacobian_s, [&] { return Evaluate(true, &cost); })) {
    out.message = "Residual and Jacobian evaluation failed at the start.";
    out.iterations = 1;
    return out;
  }
  // The columns' scaling, once, from the first Jacobian.
  {
    Eigen::VectorXd squared = Eigen::VectorXd::Zero(cholesky_->Dimension());
    for (const Term& term : terms_) {
      for (int k = 0; k < term.count; ++k) {
        const TermParameter& p = params_[static_cast<std::size_t>(term.first + k)];
        if (p.block < 0) continue;
        const FreeBlock& b = blocks_[static_cast<std::size_t>(p.block)];
        squared.segment(b.column, b.tangent) +=
            Eigen::Map<const RowMajor>(jacobians_.data() + p.jacobian_at, term.residuals, b.tangent)
                .colwise()
                .squaredNorm()
                .transpose();
      }
    }
    scaling_ = (1.0 + squared.array().sqrt()).inverse().matrix();
  }
  const auto scale_jacobians = [&] {
    for (const Term& term : terms_) {
      for (int k = 0; k < term.count; ++k) {
        const TermParameter& p = params_[static_cast<std::size_t>(term.first + k)];
        if (p.block < 0) continue;
        const FreeBlock& b = blocks_[static_cast<std::size_t>(p.block)];
        Eigen::Map<RowMajor> j(jacobians_.data() + p.jacobian_at, term.residuals, b.tangent);
        j = j * scaling_.segment(b.column, b.tangent).asDiagonal();
      }
    }
  };
  scale_jacobians();
  Gradient();
  out.initial_cost = out.final_cost = cost;
  out.usable = true;
  Save();
  double radius = options_.initial_trust_region_radius, decrease_factor = 2.0;
  ceres::IterationSummary summary;
  summary.iteration = 0;
  summary.cost = cost;
  summary.trust_region_radius = radius;
  int invalid = 0;
  // As Ceres' loop: each iteration ends by recording it, the callbacks, then the limits; a
  // tolerance met by a candidate ends the solve at once, on the last accepted iterate.
  while (true) {
    out.iterations = summary.iteration + 1;
    if (!RunCallbacks(summary, out)) return out;
    if (summary.iteration >= options_.max_iterations) {
      out.message = "Maximum number of iterations reached.";
      return out;
    }
    if (gradient_max_norm_ <= options_.gradient_tolerance) {
      out.message = "Gradient tolerance reached.";
      return out;
    }
    if (radius < kMinTrustRegionRadius) {
      out.message = "Minimum trust region radius reached.";
      return out;
    }
    const int iteration = summary.iteration + 1;
    summary = ceres::IterationSummary();
    summary.iteration = iteration;
    double model_change = 0.0;
    const bool valid = timed(out.linear_solver_s, [&] { return SolveStep(radius, &model_change); });
    summary.step_is_valid = valid;
    if (!valid) {
      if (++invalid > kMaxConsecutiveInvalidSteps) {
        out.usable = false;
        out.message = "Number of consecutive invalid steps more than the limit.";
        return out;
      }
      radius /= decrease_factor;
      decrease_factor *= 2.0;
      summary.cost = cost;
      summary.trust_region_radius = radius;
      continue;
    }
    invalid = 0;
    MoveToCandidate();
    double candidate_cost = std::numeric_limits<double>::max();
    const bool evaluated = timed(out.residual_s, [&] { return Evaluate(false, &candidate_cost); });
    if (!evaluated) candidate_cost = std::numeric_limits<double>::max();
    double step_norm = 0.0;
    for (const FreeBlock& b : blocks_) {
      for (int k = 0; k < b.ambient; ++k) {
        const double d = b.values[k] - saved_[b.saved + static_cast<std::size_t>(k)];
        step_norm += d * d;
      }
    }
    if (std::sqrt(step_norm) <=
        options_.parameter_tolerance * (SavedNorm() + options_.parameter_tolerance)) {
      Restore();
      out.message = "Parameter tolerance reached.";
      return out;
    }
    if (std::abs(cost - candidate_cost) <= options_.function_tolerance * cost) {
      Restore();
      out.message = "Function tolerance reached.";
      return out;
    }
    const double quality = (cost - candidate_cost) / model_change;
    summary.relative_decrease = quality;
    summary.step_is_successful = evaluated && quality > kMinRelativeDecrease;
    if (summary.step_is_successful) {
      Save();
      radius = std::min(kMaxTrustRegionRadius,
                        radius / std::max(1.0 / 3.0, 1.0 - std::pow(2.0 * quality - 1.0, 3)));
      decrease_factor = 2.0;
      if (!timed(out.jacobian_s, [&] { return Evaluate(true, &cost); })) {
        out.usable = false;
        out.message = "Residual and Jacobian evaluation failed.";
        return out;
      }
      scale_jacobians();
      Gradient();
      out.final_cost = cost;
    } else {
      Restore();
      radius /= decrease_factor;
      decrease_factor *= 2.0;
    }
    summary.cost = cost;
    summary.trust_region_radius = radius;
  }
}

}  // namespace

BlockSolveSummary SolveBlockLevenbergMarquardt(ceres::Problem& problem,
                                               const std::vector<std::vector<double*>>& groups,
                                               const BlockSolveOptions& options) {
  Solver solver(problem, groups, options);
  return solver.Run();
}

}  // namespace pipeslam
