// Every factor's Jacobian (automatic differentiation, or analytic for the IMU and joint prior
// factors) against central differences taken in the tangent space of its parameter manifolds.
#include <gtest/gtest.h>

#include <memory>
#include <random>

#include "estimation/factors/attitude_factor.h"
#include "estimation/factors/bias_process_factor.h"
#include "estimation/factors/gps_factor.h"
#include "estimation/factors/imu_factor.h"
#include "estimation/factors/joint_prior_factor.h"
#include "estimation/factors/marginal_prior_factor.h"
#include "estimation/factors/pipe_axis_factor.h"
#include "estimation/factors/range_factor.h"
#include "estimation/factors/standstill_factor.h"
#include "estimation/factors/state_prior_factor.h"
#include "estimation/factors/wheel_odometry_factor.h"

namespace pipeslam {
namespace {

using Block = std::vector<double>;

std::vector<double> Evaluate(const ceres::CostFunction& f, const std::vector<Block>& x) {
  std::vector<const double*> ptrs;
  for (const auto& b : x) ptrs.push_back(b.data());
  std::vector<double> r(f.num_residuals());
  EXPECT_TRUE(f.Evaluate(ptrs.data(), r.data(), nullptr));
  return r;
}

// manifolds[k] == nullptr: Euclidean block.
void CheckJacobians(const ceres::CostFunction& f, const std::vector<Block>& x,
                    const std::vector<const ceres::Manifold*>& manifolds, double tol) {
  const int m = f.num_residuals();
  std::vector<const double*> ptrs;
  for (const auto& b : x) ptrs.push_back(b.data());
  std::vector<std::vector<double>> jac(x.size());
  std::vector<double*> jptrs;
  for (std::size_t k = 0; k < x.size(); ++k) {
    jac[k].resize(m * x[k].size());
    jptrs.push_back(jac[k].data());
  }
  std::vector<double> r(m);
  ASSERT_TRUE(f.Evaluate(ptrs.data(), r.data(), jptrs.data()));
  for (std::size_t k = 0; k < x.size(); ++k) {
    const int ambient = static_cast<int>(x[k].size());
    const int tangent = manifolds[k] ? manifolds[k]->TangentSize() : ambient;
    Eigen::MatrixXd plus = Eigen::MatrixXd::Identity(ambient, tangent);
    if (manifolds[k]) {
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> pj(ambient, tangent);
      manifolds[k]->PlusJacobian(x[k].data(), pj.data());
      plus = pj;
    }
    const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> J(
        jac[k].data(), m, ambient);
    const Eigen::MatrixXd analytic = J * plus;
    const double h = 1e-6;
    for (int d = 0; d < tangent; ++d) {
      std::vector<double> delta(tangent, 0.0);
      std::vector<Block> xp = x, xm = x;
      delta[d] = h;
      if (manifolds[k]) manifolds[k]->Plus(x[k].data(), delta.data(), xp[k].data());
      else xp[k][d] += h;
      delta[d] = -h;
      if (manifolds[k]) manifolds[k]->Plus(x[k].data(), delta.data(), xm[k].data());
      else xm[k][d] -= h;
      const auto rp = Evaluate(f, xp), rm = Evaluate(f, xm);
      for (int i = 0; i < m; ++i) {
        const double numeric = (rp[i] - rm[i]) / (2 * h);
        EXPECT_NEAR(analytic(i, d), numeric, tol * std::max(1.0, std::abs(numeric)))
            << "block " << k << " tangent " << d << " residual " << i;
      }
    }
  }
}

Block RandomPose(std::mt19937& rng) {
  std::normal_distribution<double> n;
  Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
  q.normalize();
  return {n(rng), n(rng), n(rng), q.x(), q.y(), q.z(), q.w()};
}

// Half a second of turning and accelerating, pre-integrated about a small bias.
std::shared_ptr<ImuPreintegration> Turning() {
  auto pre = std::make_shared<ImuPreintegration>(Eigen::Vector3d(0.01, 0, -0.01),
                                                 Eigen::Vector3d(0.02, 0.01, 0), ImuNoise{});
  for (int k = 0; k < 100; ++k) pre->Integrate({0.1, -0.2, 0.3}, {0.3, 0.1, 9.8}, 0.005);
  return pre;
}

TEST(FactorJacobians, ImuFactor) {
  std::mt19937 rng(1);
  std::normal_distribution<double> n;
  const auto pre = Turning();
  std::unique_ptr<ceres::CostFunction> f(ImuFactor::Create(pre));
  const std::unique_ptr<ceres::Manifold> pose(NewPoseManifold());
  for (int trial = 0; trial < 3; ++trial) {
    Block sb_i(9), sb_j(9);
    for (auto& v : sb_i) v = 0.05 * n(rng);
    for (auto& v : sb_j) v = 0.05 * n(rng);
    CheckJacobians(*f, {RandomPose(rng), sb_i, RandomPose(rng), sb_j},
                   {pose.get(), nullptr, pose.get(), nullptr}, 1e-5);
  }
}

TEST(FactorJacobians, ImuFactorIsZeroAtAConsistentState) {
  auto pre = std::make_shared<ImuPreintegration>(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), ImuNoise{});
  // At rest, level: the accelerometer reads +g and nothing moves.
  for (int k = 0; k < 200; ++k) pre->Integrate(Eigen::Vector3d::Zero(), {0, 0, ImuFactor::kGravity}, 0.005);
  std::unique_ptr<ceres::CostFunction> f(ImuFactor::Create(pre));
  const Block pose = {1, 2, 3, 0, 0, 0, 1};
  const auto r = Evaluate(*f, {pose, Block(9, 0.0), pose, Block(9, 0.0)});
  for (double v : r) EXPECT_NEAR(v, 0.0, 1e-6);
}

// Without its bias walk the factor's last six rows are zero and its others unchanged.
TEST(FactorJacobians, ImuFactorWithoutItsBiasWalk) {
  std::mt19937 rng(11);
  std::normal_distribution<double> n;
  const auto pre = Turning();
  std::unique_ptr<ceres::CostFunction> with(ImuFactor::Create(pre)),
      without(ImuFactor::Create(pre, false));
  const std::unique_ptr<ceres::Manifold> pose(NewPoseManifold());
  Block sb_i(9), sb_j(9);
  for (auto& v : sb_i) v = 0.05 * n(rng);
  for (auto& v : sb_j) v = 0.05 * n(rng);
  const std::vector<Block> x = {RandomPose(rng), sb_i, RandomPose(rng), sb_j};
  CheckJacobians(*without, x, {pose.get(), nullptr, pose.get(), nullptr}, 1e-5);
  const auto a = Evaluate(*with, x), b = Evaluate(*without, x);
  for (int k = 0; k < 9; ++k) EXPECT_DOUBLE_EQ(a[k], b[k]) << k;
  for (int k = 9; k < 15; ++k) {
    EXPECT_NE(a[k], 0.0) << k;
    EXPECT_EQ(b[k], 0.0) << k;
  }
}

TEST(FactorJacobians, BiasProcessFactors) {
  std::mt19937 rng(12);
  std::normal_distribution<double> n;
  BiasProcess p;
  p.gyro_sigma = 7.03e-5;
  p.gyro_tau_s = 1000.0;
  p.accel_sigma = 2.45e-3;
  p.accel_tau_s = 300.0;
  p.gyro_turn_on_sigma = 1e-3;
  p.accel_turn_on_sigma = 1e-2;
  Block sb_i(9), sb_j(9), c(6);
  for (auto& v : sb_i) v = 0.01 * n(rng);
  for (auto& v : sb_j) v = 0.01 * n(rng);
  for (auto& v : c) v = 0.01 * n(rng);
  const GaussMarkovBiasFactor link(p, 6.7);
  CheckJacobians(link, {sb_i, sb_j, c}, {nullptr, nullptr, nullptr}, 1e-6);
  CheckJacobians(BiasStartFactor(p), {sb_i, c}, {nullptr, nullptr}, 1e-6);
  CheckJacobians(TurnOnBiasPrior(p), {c}, {nullptr}, 1e-6);
  // A bias sitting on its constant has nothing to return to; one step of the process from
  // b_i - c is phi (b_i - c), whatever the velocity.
  Block on_c = sb_i;
  for (int k = 0; k < 6; ++k) on_c[3 + k] = c[k];
  for (double r : Evaluate(link, {on_c, on_c, c})) EXPECT_NEAR(r, 0.0, 1e-12);
  Block next = sb_j;
  for (int k = 0; k < 6; ++k) {
    const double tau = k < 3 ? p.gyro_tau_s : p.accel_tau_s;
    next[3 + k] = c[k] + std::exp(-6.7 / tau) * (sb_i[3 + k] - c[k]);
  }
  for (double r : Evaluate(link, {sb_i, next, c})) EXPECT_NEAR(r, 0.0, 1e-9);
  // Over one correlation time the step's sigma is sigma sqrt(1 - e^-2).
  const GaussMarkovBiasFactor tau_link(p, p.accel_tau_s);
  Block moved = on_c;
  moved[6] += 1.0;
  const double expected = 1.0 / (p.accel_sigma * std::sqrt(1.0 - std::exp(-2.0)));
  EXPECT_NEAR(Evaluate(tau_link, {on_c, moved, c})[3], expected, 1e-9 * expected);
}

TEST(FactorJacobians, RangeGpsAndOdometryFactors) {
  std::mt19937 rng(2);
  const std::unique_ptr<ceres::Manifold> pose(NewPoseManifold());
  for (int trial = 0; trial < 3; ++trial) {
    // Random poses put the source beside the body and above or below its rim: both branches.
    std::unique_ptr<ceres::CostFunction> range(
        RangeFactor::Create(1.7, RangeTarget{}, Eigen::Vector3d(-0.065, 0, 0.03), 0.01));
    CheckJacobians(*range, {RandomPose(rng), RandomPose(rng)}, {pose.get(), pose.get()}, 1e-5);
    Block level_leader = RandomPose(rng), level_follower = RandomPose(rng);
    level_leader[3] = level_leader[4] = level_follower[3] = level_follower[4] = 0.0;
    level_leader[2] = level_follower[2] = 0.0;
    Eigen::Map<Eigen::Quaterniond>(level_leader.data() + 3).normalize();
    Eigen::Map<Eigen::Quaterniond>(level_follower.data() + 3).normalize();
    CheckJacobians(*range, {level_leader, level_follower}, {pose.get(), pose.get()}, 1e-5);
    std::unique_ptr<ceres::CostFunction> attitude(AttitudeFactor::Create(
        Eigen::Quaterniond(0.9, 0.1, -0.3, 0.2).normalized(), 2e-3));
    CheckJacobians(*attitude, {RandomPose(rng)}, {pose.get()}, 1e-5);
    std::unique_ptr<ceres::CostFunction> gps(
        GpsFactor::Create({1, 2, 3}, {0, 0, 0.04}, 0.0085, 0.015));
    CheckJacobians(*gps, {RandomPose(rng)}, {pose.get()}, 1e-5);
    Eigen::Matrix3d s = Eigen::Matrix3d::Identity();
    s.diagonal() << 100, 300, 300;
    std::unique_ptr<ceres::CostFunction> odo(WheelOdometryFactor::Create({0.5, 0.01, 0}, s));
    CheckJacobians(*odo, {RandomPose(rng), RandomPose(rng), Block{0.003}}, {pose.get(), pose.get(), nullptr}, 1e-5);
  }
}

TEST(FactorJacobians, PriorAndStandstillFactors) {
  std::mt19937 rng(3);
  std::normal_distribution<double> n;
  const std::unique_ptr<ceres::Manifold> pose(NewPoseManifold());
  Eigen::Matrix<double, 15, 15> s = Eigen::Matrix<double, 15, 15>::Identity() * 10.0;
  s(0, 5) = 2.0;  // an off-diagonal term, as a marginal has
  const Block p0 = RandomPose(rng);
  std::array<double, 7> pose0;
  std::copy(p0.begin(), p0.end(), pose0.begin());
  std::array<double, 9> sb0{};
  Eigen::Matrix<double, 15, 1> offset;
  for (int k = 0; k < 15; ++k) offset[k] = 0.1 * k - 0.7;
  std::unique_ptr<ceres::CostFunction> prior(MarginalPriorFactor::Create(pose0, sb0, s, offset));
  Block sb(9);
  for (auto& v : sb) v = 0.1 * n(rng);
  CheckJacobians(*prior, {RandomPose(rng), sb}, {pose.get(), nullptr}, 1e-5);
  // At its linearisation point the prior's residual is its linear term.
  const auto at_mean = Evaluate(*prior, {p0, Block(9, 0.0)});
  for (int k = 0; k < 15; ++k) EXPECT_NEAR(at_mean[k], offset[k], 1e-12);
  std::unique_ptr<ceres::CostFunction> still(StandstillFactor::Create(1e-3, 1e-3, 1e-2));
  CheckJacobians(*still, {RandomPose(rng), RandomPose(rng), sb}, {pose.get(), pose.get(), nullptr}, 1e-5);
  std::unique_ptr<ceres::CostFunction> state(
      StatePriorFactor::Create(pose0, sb0, Eigen::Matrix<double, 15, 1>::Constant(3.0)));
  CheckJacobians(*state, {RandomPose(rng), sb}, {pose.get(), nullptr}, 1e-5);
}

// A line whose offset is free too (the wall factor with its offset rows): all four coordinates.
TEST(FactorJacobians, JointPriorFactorOnALineWithItsOffset) {
  std::vector<PriorState> states(1);
  states[0].kind = PriorState::kLine;
  states[0].line_first_free = 0;
  states[0].line = {0.01, -0.02, 0.003, 0.004};
  Eigen::MatrixXd S(4, 4);
  S << 30, 1, -2, 0.5, 0, 20, 3, -1, 0, 0, 40, 2, 0, 0, 0, 25;
  std::unique_ptr<ceres::CostFunction> prior(
      JointPriorFactor::Create(states, S, Eigen::Vector4d(0.1, -0.2, 0.3, 0.0)));
  CheckJacobians(*prior, {{0.02, -0.01, 0.001, 0.006}}, {nullptr}, 1e-5);
}

// The joint window's prior over two keyframes, a wheel scale and a line (direction free).
TEST(FactorJacobians, JointPriorFactor) {
  std::mt19937 rng(11);
  std::normal_distribution<double> n;
  const std::unique_ptr<ceres::Manifold> pose(NewPoseManifold());
  ceres::SubsetManifold direction_only(kStraightSize, {0, 1});
  std::vector<PriorState> states(4);
  std::vector<Block> x;
  std::vector<const ceres::Manifold*> manifolds;
  for (int i : {0, 3}) {
    const Block p = RandomPose(rng);
    std::copy(p.begin(), p.end(), states[i].pose.begin());
    for (auto& v : states[i].speed_bias) v = 0.1 * n(rng);
    Block sb(9);
    for (auto& v : sb) v = 0.1 * n(rng);
    x.push_back(RandomPose(rng));
    x.push_back(sb);
    manifolds.push_back(pose.get());
    manifolds.push_back(nullptr);
    if (i == 0) {
      states[1].kind = PriorState::kScale;
      states[1].scale = 0.001;
      x.push_back({0.003});
      manifolds.push_back(nullptr);
      states[2].kind = PriorState::kLine;
      states[2].line = {0.0, 0.0, 0.01, -0.02};
      x.push_back({0.0, 0.0, 0.012, -0.018});
      manifolds.push_back(&direction_only);
    }
  }
  const int tangent = 15 + 1 + 2 + 15;
  Eigen::MatrixXd S = Eigen::MatrixXd::Identity(tangent, tangent) * 10.0;
  for (int i = 0; i + 5 < tangent; ++i) S(i, i + 5) = 0.5 * n(rng);
  S.conservativeResize(tangent - 2, Eigen::NoChange);  // a prior may lack rows
  Eigen::VectorXd offset = Eigen::VectorXd::LinSpaced(tangent - 2, -0.5, 0.5);
  std::unique_ptr<ceres::CostFunction> prior(JointPriorFactor::Create(states, S, offset));
  ASSERT_EQ(prior->num_residuals(), tangent - 2);
  CheckJacobians(*prior, x, manifolds, 1e-5);
  // At its linearisation point the prior's residual is its linear term.
  std::vector<Block> at_mean = x;
  at_mean[0].assign(states[0].pose.begin(), states[0].pose.end());
  at_mean[1].assign(states[0].speed_bias.begin(), states[0].speed_bias.end());
  at_mean[2] = {states[1].scale};
  at_mean[3].assign(states[2].line.begin(), states[2].line.end());
  at_mean[4].assign(states[3].pose.begin(), states[3].pose.end());
  at_mean[5].assign(states[3].speed_bias.begin(), states[3].speed_bias.end());
  const auto r = Evaluate(*prior, at_mean);
  for (int k = 0; k < tangent - 2; ++k) EXPECT_NEAR(r[k], offset[k], 1e-12);
}

TEST(FactorJacobians, PipeAxisAndLineFactors) {
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0.0, 0.02);
  const std::unique_ptr<ceres::Manifold> pose(NewPoseManifold());
  const StraightFrame frame =
      StraightFrame::Through(Eigen::Vector3d(3.0, -1.0, 0.5), Eigen::Vector3d(0.99, 0.1, 0.02));
  for (int trial = 0; trial < 3; ++trial) {
    const Block line = {n(rng), n(rng), n(rng), n(rng)};
    // The whole sweep's factor, and half a sweep's (no vertical direction row).
    for (const double sigma_up : {3e-4, 0.0}) {
      std::unique_ptr<ceres::CostFunction> axis(
          PipeAxisFactor::Create(frame, Eigen::Vector3d(0.98, -0.15, 0.0).normalized(),
                                 Eigen::Vector3d(-0.1, 0.03, 0.43), 3e-4, sigma_up, 4e-3));
      CheckJacobians(*axis, {line, RandomPose(rng)}, {nullptr, pose.get()}, 1e-5);
    }
    std::unique_ptr<ceres::CostFunction> on_line(PipeLineFactor::Create(frame, 0.05, 0.01));
    CheckJacobians(*on_line, {line, RandomPose(rng), RandomPose(rng)}, {nullptr, pose.get(), pose.get()}, 1e-5);
  }
}

// The wall factor observes the axis direction and the offset across it, nothing else: at a
// consistent state, moving the sweep's pose along the pipe or turning it about the pipe's
// axis leaves the residual at zero, and J has those two directions in its null space.
TEST(FactorJacobians, PipeAxisFactorCarriesNoInformationAlongTheAxisOrInRoll) {
  const Eigen::Vector3d d = Eigen::Vector3d(1.0, 0.2, 0.01).normalized();  // the pipe, world
  const Eigen::Vector3d x0(3.0, -1.0, 0.5);                                // a point on its axis
  auto observe = [&](const Eigen::Vector3d& p, const Eigen::Quaterniond& q, Eigen::Vector3d* a,
                     Eigen::Vector3d* c) {
    *a = q.conjugate() * d;
    Eigen::Vector3d point = q.conjugate() * (x0 - p);
    *c = point - point.dot(*a) * *a;
  };
  const Eigen::Vector3d p_j(9.0, 0.3, 0.2);
  const Eigen::Quaterniond q_j(Eigen::AngleAxisd(0.15, Eigen::Vector3d(0.1, 0.2, 1.0).normalized()));
  Eigen::Vector3d a_j, c_j;
  observe(p_j, q_j, &a_j, &c_j);
  // The line seen first 2 m further along (another point of the same axis).
  const StraightFrame frame = StraightFrame::Through(x0 - 2.0 * d, d);
  std::unique_ptr<ceres::CostFunction> f(PipeAxisFactor::Create(frame, a_j, c_j, 3e-4, 3e-4, 4e-3));
  auto block = [](const Eigen::Vector3d& p, const Eigen::Quaterniond& q) {
    return Block{p.x(), p.y(), p.z(), q.x(), q.y(), q.z(), q.w()};
  };
  const Block line = {0.0, 0.0, 0.0, 0.0};
  for (double v : Evaluate(*f, {line, block(p_j, q_j)})) EXPECT_NEAR(v, 0.0, 1e-9);
  for (double shift : {-3.0, 0.5, 40.0}) {
    for (double v : Evaluate(*f, {line, block(p_j + shift * d, q_j)})) EXPECT_NEAR(v, 0.0, 1e-8);
  }
  for (double roll : {-0.4, 0.1, 1.0}) {
    const Eigen::Quaterniond turn(Eigen::AngleAxisd(roll, d));
    const Block rolled = block(x0 + turn * (p_j - x0), turn * q_j);
    for (double v : Evaluate(*f, {line, rolled})) EXPECT_NEAR(v, 0.0, 1e-8);
  }
  // The other four directions are observed: a sideways step or a yaw shows.
  const auto side = Evaluate(*f, {line, block(p_j + 0.01 * d.cross(Eigen::Vector3d::UnitZ()).normalized(), q_j)});
  EXPECT_GT(std::abs(side[2]) + std::abs(side[3]), 1.0);
  const auto yaw = Evaluate(*f, {line, block(p_j, Eigen::Quaterniond(Eigen::AngleAxisd(1e-3, Eigen::Vector3d::UnitZ())) * q_j)});
  EXPECT_GT(std::abs(yaw[0]) + std::abs(yaw[1]), 1.0);
  // The line's four parameters are all observed by a sweep: none leaves the residual alone.
  for (int i = 0; i < 4; ++i) {
    Block moved = line;
    moved[i] = 1e-3;
    const auto r = Evaluate(*f, {moved, block(p_j, q_j)});
    EXPECT_GT(std::abs(r[0]) + std::abs(r[1]) + std::abs(r[2]) + std::abs(r[3]), 0.2) << "parameter " << i;
  }
}

TEST(FactorJacobians, RangeFactorWithTheMoversLever) {
  // A reading between keyframes: the Leader's pivot where the lever put it, or the Follower's
  // body origin moved by its own. The Jacobians hold, and the Follower's lever is the same as
  // the Follower's keyframe moved there.
  std::mt19937 rng(7);
  const std::unique_ptr<ceres::Manifold> pose(NewPoseManifold());
  const Eigen::Vector3d pivot(-0.065, 0, 0.03), lever(0.18, 0.004, -0.001);
  std::unique_ptr<ceres::CostFunction> moved_follower(
      RangeFactor::Create(1.7, RangeTarget{}, pivot, 0.01, lever));
  for (int trial = 0; trial < 3; ++trial) {
    const Block l = RandomPose(rng), f = RandomPose(rng);
    CheckJacobians(*moved_follower, {l, f}, {pose.get(), pose.get()}, 1e-5);
    Block there = f;
    const Eigen::Quaterniond q(f[6], f[3], f[4], f[5]);
    Eigen::Map<Eigen::Vector3d>(there.data()) += q * lever;
    std::unique_ptr<ceres::CostFunction> at_keyframe(
        RangeFactor::Create(1.7, RangeTarget{}, pivot, 0.01));
    EXPECT_NEAR(Evaluate(*moved_follower, {l, f})[0], Evaluate(*at_keyframe, {l, there})[0], 1e-9);
  }
  // Without a lever the factor is the keyframe's.
  std::unique_ptr<ceres::CostFunction> zero(
      RangeFactor::Create(1.7, RangeTarget{}, pivot, 0.01, Eigen::Vector3d::Zero()));
  std::unique_ptr<ceres::CostFunction> plain(RangeFactor::Create(1.7, RangeTarget{}, pivot, 0.01));
  const Block l = RandomPose(rng), f = RandomPose(rng);
  EXPECT_EQ(Evaluate(*zero, {l, f})[0], Evaluate(*plain, {l, f})[0]);
}

TEST(FactorJacobians, RangeFactorMeasuresTheTransducerToTargetDistance) {
  // The pivot 3 cm above the Leader's axle, both robots level: the beam meets the Follower's
  // side at the pivot's height, so the range is horizontal, not to the Follower's centre.
  std::unique_ptr<ceres::CostFunction> f(
      RangeFactor::Create(2.0 - 0.065 - 0.075, RangeTarget{}, Eigen::Vector3d(-0.065, 0, 0.03), 0.01));
  const auto r = Evaluate(*f, {{2, 0, 0, 0, 0, 0, 1}, {0, 0, 0, 0, 0, 0, 1}});
  EXPECT_NEAR(r[0], 0.0, 1e-12);
  // Source 5 cm above the top rim (z 0.085 > 0.035): the distance to the rim's edge.
  const auto above = Evaluate(*f, {{2, 0, 0.055, 0, 0, 0, 1}, {0, 0, 0, 0, 0, 0, 1}});
  EXPECT_NEAR(above[0] * 0.01 + 2.0 - 0.065 - 0.075, std::hypot(2.0 - 0.065 - 0.075, 0.05), 1e-12);
}

}  // namespace
}  // namespace pipeslam
