#include "estimation/block_levenberg_marquardt.h"

#include <ceres/ceres.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

namespace pipeslam {
namespace {

// A point seen in a rotated, shifted and scaled frame: r = s R(q) p + t - y.
struct SeenPoint {
  SeenPoint(const Eigen::Vector3d& p, const Eigen::Vector3d& y) : p(p), y(y) {}
  template <typename T>
  bool operator()(const T* q, const T* t, const T* s, T* r) const {
    const Eigen::Quaternion<T> rotation(q[3], q[0], q[1], q[2]);
    const Eigen::Matrix<T, 3, 1> seen =
        s[0] * (rotation * p.cast<T>()) + Eigen::Map<const Eigen::Matrix<T, 3, 1>>(t) - y.cast<T>();
    for (int k = 0; k < 3; ++k) r[k] = seen[k];
    return true;
  }
  Eigen::Vector3d p, y;
};

// Rosenbrock's valley chained from one node to the next: r = (10 (x_j - x_i^2), 1 - x_i).
struct Valley {
  template <typename T>
  bool operator()(const T* xi, const T* xj, T* r) const {
    r[0] = T(10.0) * (xj[0] - xi[0] * xi[0]);
    r[1] = T(1.0) - xi[0];
    return true;
  }
};

struct Fixture {
  std::vector<double> q{0.3, -0.2, 0.1, 0.93};  // x y z w, not unit: the manifold normalises
  std::vector<double> t{0.5, -1.0, 2.0};
  std::vector<double> s{0.7};
  std::vector<std::vector<double>> chain;
  void Build(ceres::Problem& problem, bool scale_constant) {
    std::mt19937 rng(4);
    std::normal_distribution<double> n01;
    const Eigen::Quaterniond truth =
        Eigen::Quaterniond(Eigen::AngleAxisd(0.8, Eigen::Vector3d(1, 2, 3).normalized()));
    problem.AddParameterBlock(q.data(), 4, new ceres::EigenQuaternionManifold);
    for (int i = 0; i < 40; ++i) {
      const Eigen::Vector3d p(n01(rng), n01(rng), n01(rng));
      Eigen::Vector3d y = 1.2 * (truth * p) + Eigen::Vector3d(1, 2, 3) +
                          0.01 * Eigen::Vector3d(n01(rng), n01(rng), n01(rng));
      if (i % 10 == 0) y += Eigen::Vector3d(3, -2, 1);  // outliers, for the robust loss
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<SeenPoint, 3, 4, 3, 1>(new SeenPoint(p, y)),
          new ceres::CauchyLoss(0.1), q.data(), t.data(), s.data());
    }
    if (scale_constant) problem.SetParameterBlockConstant(s.data());
    chain.assign(30, std::vector<double>{-1.2});
    for (std::size_t k = 0; k + 1 < chain.size(); ++k) {
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<Valley, 2, 1, 1>(new Valley),
                               nullptr, chain[k].data(), chain[k + 1].data());
    }
  }
  std::vector<double> All() const {
    std::vector<double> out(q.begin(), q.end());
    out.insert(out.end(), t.begin(), t.end());
    out.insert(out.end(), s.begin(), s.end());
    for (const auto& c : chain) out.push_back(c[0]);
    return out;
  }
};

// From the same start, with Ceres' defaults, our solver takes Ceres' steps: the same number of
// iterations and the same solution, a robust loss, a quaternion and a held block included.
TEST(BlockLevenbergMarquardt, TakesTheStepsCeresTakes) {
  for (bool scale_constant : {false, true}) {
    Fixture ours, theirs;
    ceres::Problem ours_problem, theirs_problem;
    ours.Build(ours_problem, scale_constant);
    theirs.Build(theirs_problem, scale_constant);
    ceres::Solver::Options options;
    options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
    options.max_num_iterations = 100;
    ceres::Solver::Summary summary;
    ceres::Solve(options, &theirs_problem, &summary);
    ASSERT_TRUE(summary.IsSolutionUsable());
    BlockSolveOptions block;
    block.max_iterations = 100;
    block.threads = 2;
    const BlockSolveSummary mine =
        SolveBlockLevenbergMarquardt(ours_problem, {{ours.q.data(), ours.t.data()}}, block);
    ASSERT_TRUE(mine.usable) << mine.message;
    EXPECT_EQ(mine.iterations, static_cast<int>(summary.iterations.size())) << summary.FullReport();
    EXPECT_NEAR(mine.initial_cost, summary.initial_cost, 1e-12 * summary.initial_cost);
    EXPECT_NEAR(mine.final_cost, summary.final_cost, 1e-9 * summary.initial_cost);
    const std::vector<double> a = ours.All(), b = theirs.All();
    for (std::size_t i = 0; i < a.size(); ++i) EXPECT_NEAR(a[i], b[i], 1e-7) << "parameter " << i;
    EXPECT_NEAR(ours.chain.back()[0], 1.0, 1e-4) << "Rosenbrock's minimum";
    if (scale_constant) {
      EXPECT_EQ(ours.s[0], 0.7);
    }
  }
}

// One term over six quaternions: each rotates the x axis, and the rotated axes should sum to
// (1, 2, 3) with each of them held near its start. Every block goes through its manifold's Plus
// Jacobian in the same evaluation.
struct SixRotations {
  template <typename T>
  bool operator()(const T* q0, const T* q1, const T* q2, const T* q3, const T* q4, const T* q5,
                  T* r) const {
    const T* q[6] = {q0, q1, q2, q3, q4, q5};
    Eigen::Matrix<T, 3, 1> sum = Eigen::Matrix<T, 3, 1>::Zero();
    for (const T* k : q)
      sum += Eigen::Quaternion<T>(k[3], k[0], k[1], k[2]) * Eigen::Matrix<T, 3, 1>::UnitX();
    for (int k = 0; k < 3; ++k) r[k] = sum[k] - T(k + 1.0);
    return true;
  }
};

struct Near {
  explicit Near(const Eigen::Vector4d& start) : start(start) {}
  template <typename T>
  bool operator()(const T* q, T* r) const {
    for (int k = 0; k < 4; ++k) r[k] = T(0.3) * (q[k] - T(start[k]));
    return true;
  }
  Eigen::Vector4d start;
};

TEST(BlockLevenbergMarquardt, ATermOverManyRotationsTakesTheStepsCeresTakes) {
  std::vector<std::vector<double>> ours(6), theirs(6);
  ceres::Problem ours_problem, theirs_problem;
  for (auto* set : {&ours, &theirs}) {
    ceres::Problem& problem = set == &ours ? ours_problem : theirs_problem;
    for (int k = 0; k < 6; ++k) {
      const Eigen::Quaterniond q(
          Eigen::AngleAxisd(0.4 * k, Eigen::Vector3d(k, 1, 2 - k).normalized()));
      (*set)[k] = {q.x(), q.y(), q.z(), q.w()};
      problem.AddParameterBlock((*set)[k].data(), 4, new ceres::EigenQuaternionManifold);
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<Near, 4, 4>(new Near(Eigen::Vector4d((*set)[k].data()))),
          nullptr, (*set)[k].data());
    }
    auto& v = *set;
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<SixRotations, 3, 4, 4, 4, 4, 4, 4>(new SixRotations),
        nullptr, v[0].data(), v[1].data(), v[2].data(), v[3].data(), v[4].data(), v[5].data());
  }
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &theirs_problem, &summary);
  ASSERT_TRUE(summary.IsSolutionUsable());
  const BlockSolveSummary mine =
      SolveBlockLevenbergMarquardt(ours_problem, {}, BlockSolveOptions{});
  ASSERT_TRUE(mine.usable) << mine.message;
  EXPECT_EQ(mine.iterations, static_cast<int>(summary.iterations.size()));
  for (int k = 0; k < 6; ++k) {
    for (int c = 0; c < 4; ++c) EXPECT_NEAR(ours[k][c], theirs[k][c], 1e-9) << k << " " << c;
  }
}

struct NotANumber {
  template <typename T>
  bool operator()(const T* x, T* r) const {
    r[0] = x[0] * std::numeric_limits<double>::quiet_NaN();
    return true;
  }
};

TEST(BlockLevenbergMarquardt, ReportsAProblemItCannotEvaluate) {
  double x = 1.0;
  ceres::Problem problem;
  problem.AddResidualBlock(new ceres::AutoDiffCostFunction<NotANumber, 1, 1>(new NotANumber),
                           nullptr, &x);
  const BlockSolveSummary s = SolveBlockLevenbergMarquardt(problem, {}, BlockSolveOptions{});
  EXPECT_FALSE(s.usable);
  EXPECT_NE(s.message.find("evaluation failed"), std::string::npos) << s.message;
  EXPECT_EQ(x, 1.0);
}

// x0 and x1 seen only through their difference: the sum is free (a gauge left open). The
// damping keeps every factorisation positive definite; the solve ends usable, not crashed.
struct Difference {
  template <typename T>
  bool operator()(const T* a, const T* b, T* r) const {
    r[0] = a[0] - b[0] - T(2.0);
    return true;
  }
};

TEST(BlockLevenbergMarquardt, ADirectionNothingObservesIsHeldByTheDamping) {
  double a = 0.0, b = 0.0;
  ceres::Problem problem;
  problem.AddResidualBlock(new ceres::AutoDiffCostFunction<Difference, 1, 1, 1>(new Difference),
                           nullptr, &a, &b);
  const BlockSolveSummary s = SolveBlockLevenbergMarquardt(problem, {}, BlockSolveOptions{});
  EXPECT_TRUE(s.usable) << s.message;
  EXPECT_NEAR(a - b, 2.0, 1e-6);
  EXPECT_NEAR(a + b, 0.0, 1e-6);
}

// The callbacks see each iteration as Ceres' would: abandoning makes the solution unusable,
// terminating keeps it.
class StopAt final : public ceres::IterationCallback {
 public:
  StopAt(int iteration, ceres::CallbackReturnType how) : iteration_(iteration), how_(how) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    seen.push_back(s.iteration);
    return s.iteration == iteration_ ? how_ : ceres::SOLVER_CONTINUE;
  }
  std::vector<int> seen;

 private:
  int iteration_;
  ceres::CallbackReturnType how_;
};

TEST(BlockLevenbergMarquardt, CallbacksEndTheSolveAsCeresCallbacksDo) {
  for (const ceres::CallbackReturnType how :
       {ceres::SOLVER_ABORT, ceres::SOLVER_TERMINATE_SUCCESSFULLY}) {
    Fixture f;
    ceres::Problem problem;
    f.Build(problem, false);
    StopAt stop(2, how);
    BlockSolveOptions o;
    o.callbacks = {&stop};
    const BlockSolveSummary s = SolveBlockLevenbergMarquardt(problem, {}, o);
    EXPECT_EQ(s.usable, how == ceres::SOLVER_TERMINATE_SUCCESSFULLY) << s.message;
    EXPECT_EQ(s.iterations, 3);
    EXPECT_EQ(stop.seen, (std::vector<int>{0, 1, 2}));
  }
}

}  // namespace
}  // namespace pipeslam
