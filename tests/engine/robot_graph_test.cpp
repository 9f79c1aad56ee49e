#include "estimation/robot_graph.h"

#include <ceres/ceres.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <memory>
#include <random>
#include <thread>
#include <vector>

#include "core/robot_calibration.h"
#include "estimation/factors/imu_factor.h"
#include "estimation/factors/state_prior_factor.h"
#include "estimation/factors/wheel_odometry_factor.h"
#include "estimation/solve_checked.h"

namespace pipeslam {
namespace {

constexpr double kG = 9.80665;

// A level robot driving along +x at constant speed: perfect IMU, wheel displacement scaled by
// (1 + slip), as a slipping encoder over-reports.
std::shared_ptr<ImuPreintegration> Level(double duration_s) {
  auto pre = std::make_shared<ImuPreintegration>(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), ImuNoise{});
  for (int k = 0; k < static_cast<int>(std::lround(duration_s / 0.005)); ++k) {
    pre->Integrate(Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, kG), 0.005);
  }
  return pre;
}

StampedPose StartAt(double x) {
  StampedPose p;
  p.pose.world_p_body = {x, 0, 0};
  return p;
}

// The Leader extends 2 m from a Follower standing at the origin; its encoders over-report by
// 10 %. Without the range factor the estimate ends 0.2 m too far; the ranges pull it back.
TEST(RobotGraph, RangeFactorRemovesAnInjectedSlipError) {
  const RobotCalibration cal;
  auto run = [&](bool with_ranges) {
    GraphSettings s;
    s.window_keyframes = 100;
    s.prior_velocity_sigma_m_s = 10.0;  // already moving at the first keyframe
    // A 10 % slip is far outside a slip-free odometry model; give it room so that the test
    // shows the mechanism (ranges against a standing reference) rather than the weighting.
    s.odometry_sigma_per_sqrt_m = 0.03;
    s.range_loss_scale = 5.0;
    RobotGraph leader(StartAt(0.6), s, ImuNoise{});
    const double v = 0.2, dt = 1.25;  // 0.25 m per keyframe
    for (int k = 1; k <= 8; ++k) {
      leader.AddKeyframe(k * dt, Level(dt), Eigen::Vector3d(1.10 * v * dt, 0, 0), 1.10 * v * dt, false);
      if (with_ranges) {
        RangeObservation obs;
        obs.reference.world_p_body = Eigen::Vector3d::Zero();
        obs.this_is_leader = true;
        const double true_x = 0.6 + k * v * dt;
        const Eigen::Vector3d pivot = cal.body_p_pan_pivot;
        // Both level at the same height: the beam runs horizontally at the pivot's height.
        obs.range_m = (Eigen::Vector3d(true_x, 0, 0) + pivot).head<2>().norm() - cal.body_radius_m;
        leader.AddRange(leader.Size() - 1, obs, pivot, RangeTarget{cal.body_radius_m, 0.5 * cal.body_height_m});
      }
    }
    const SolveReport r = leader.SolveAll();
    EXPECT_TRUE(r.usable) << r.message;
    return leader.Last().Pose().world_p_body.x() - (0.6 + 8 * v * dt);
  };
  const double without = run(false);
  const double with = run(true);
  EXPECT_GT(without, 0.1);  // the slip error shows
  EXPECT_LT(std::abs(with), 0.02) << "without ranges: " << without;
}

// A straight along +x, `n` keyframes 2 m apart at 0.3 m/s, dead-reckoned with a gyro whose yaw
// bias the start prior does not know, and a GPS fix at the start; FixAtEnd adds the far one.
constexpr double kChainSpacing = 2.0;

GpsFix ChainFix(double x) {
  GpsFix fix;
  fix.sigma_horizontal_m = 0.0085f;
  fix.sigma_vertical_m = 0.015f;
  fix.world_p_antenna = Eigen::Vector3d(x, 0, 0.04);
  return fix;
}

// A straight chain along x with the fix at the start (FixAtEnd adds the far one): the gyro off by
// yaw_bias (rad/s) about the vertical, the wheels reporting wheel_ratio times the true travel.
void StraightChain(RobotGraph& g, int n, double yaw_bias, double wheel_ratio) {
  const ImuNoise noise;
  const double v = 0.3, dt = 0.05;
  g.AddGps(0, ChainFix(0.0), Eigen::Vector3d(0, 0, 0.04));
  for (int k = 1; k <= n; ++k) {
    auto pre = std::make_shared<ImuPreintegration>(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), noise);
    for (int i = 0; i < static_cast<int>(std::lround(kChainSpacing / v / dt)); ++i) {
      pre->Integrate(Eigen::Vector3d(0, 0, yaw_bias), Eigen::Vector3d(0, 0, kG), dt);
    }
    g.AddKeyframe(k * kChainSpacing / v, pre, Eigen::Vector3d(wheel_ratio * kChainSpacing, 0, 0),
                  wheel_ratio * kChainSpacing, false);
  }
}

void DriftingChain(RobotGraph& g, int n, double yaw_bias) { StraightChain(g, n, yaw_bias, 1.0); }

void FixAtEnd(RobotGraph& g, int n) { g.AddGps(n, ChainFix(n * kChainSpacing), Eigen::Vector3d(0, 0, 0.04)); }

// The worst horizontal distance of any keyframe from the true straight.
double WorstOffTheStraight(const RobotGraph& g, int n) {
  double worst = 0.0;
  for (int k = 0; k <= n; ++k) {
    const Eigen::Vector3d e = g.At(k).Pose().world_p_body - Eigen::Vector3d(k * kChainSpacing, 0, 0);
    worst = std::max(worst, e.head<2>().norm());
  }
  return worst;
}

// 2 km with a yaw bias of 2e-5 rad/s: dead reckoning curves away by over 100 m. GPS at both
// ends; the smoothing must take the curve out along the whole length, not only near the fixes.
struct Square {
  template <typename T>
  bool operator()(const T* x, T* r) const {
    r[0] = x[0] - T(3.0);
    return true;
  }
};

// A solve reports its wall time and its thread's CPU time from the same start: time the thread
// did not run (here a sleep, in a run the other threads holding the cores) counts in the first
// only.
TEST(SolveChecked, TheThreadsCpuTimeLeavesOutTimeItDidNotRun) {
  double x = 0.0;
  ceres::Problem problem;
  problem.AddResidualBlock(new ceres::AutoDiffCostFunction<Square, 1, 1>(new Square), nullptr, &x);
  const SolveStart start = SolveStart::Now();
  std::this_thread::sleep_for(std::chrono::milliseconds(60));
  const SolveReport r = SolveChecked(problem, {}, SolveLimits{}, start);
  EXPECT_TRUE(r.usable);
  EXPECT_NEAR(x, 3.0, 1e-9);
  EXPECT_GE(r.seconds, 0.06);
  EXPECT_GT(r.thread_cpu_seconds, 0.0);
  EXPECT_LT(r.thread_cpu_seconds, 0.03);
}

TEST(RobotGraph, SmoothingWithFixesAtBothEndsRemovesHeadingDriftEverywhere) {
  const int n = 1000;
  RobotGraph g(StartAt(0.0), GraphSettings{}, ImuNoise{});
  DriftingChain(g, n, 2e-5);
  const double drift = std::abs(g.Last().Pose().world_p_body.y());
  EXPECT_GT(drift, 100.0);  // what the smoothing has to remove
  FixAtEnd(g, n);
  const SolveReport r = g.SolveAll();
  ASSERT_TRUE(r.usable) << r.message;
  // Stopping once an iteration gains under 0.1 % of the cost left 13 m here.
  EXPECT_LT(WorstOffTheStraight(g, n), 0.15) << "after " << r.iterations << " iterations; drift was " << drift << " m";
}

// The full smoothing's own block Cholesky against Ceres with CHOLMOD, from the same 2 km chain
// (its IMU, wheel, scale and fix factors): the same iterations and, to rounding, the same
// trajectory and scale. Both chains: one the window has already met the fix on, one it has not.
TEST(RobotGraph, BlockCholeskySmoothingTakesCeresSteps) {
  const int n = 1000;
  for (const double yaw_bias : {2e-5, 2e-4}) {
    GraphSettings ceres_settings;
    ceres_settings.full_block_cholesky = false;
    RobotGraph ours(StartAt(0.0), GraphSettings{}, ImuNoise{});
    RobotGraph theirs(StartAt(0.0), ceres_settings, ImuNoise{});
    for (RobotGraph* g : {&ours, &theirs}) {
      DriftingChain(*g, n, yaw_bias);
      FixAtEnd(*g, n);
    }
    ASSERT_TRUE(GraphSettings{}.full_block_cholesky) << "the default";
    const SolveReport a = ours.SolveAll(), b = theirs.SolveAll();
    ASSERT_TRUE(a.usable) << a.message;
    ASSERT_TRUE(b.usable) << b.message;
    EXPECT_EQ(a.iterations, b.iterations) << "yaw bias " << yaw_bias;
    EXPECT_EQ(a.message, b.message);
    double apart = 0.0;
    for (int k = 0; k <= n; ++k)
      apart = std::max(apart,
                       (ours.At(k).Pose().world_p_body - theirs.At(k).Pose().world_p_body).norm());
    EXPECT_LT(apart, 1e-6) << "yaw bias " << yaw_bias;
    EXPECT_NEAR(ours.OdometryScaleError(), theirs.OdometryScaleError(), 1e-9);
  }
}

// The smoothing stops once a step moves no keyframe by more than full_converged_step_m (or a
// step is refused after one under ten times that). Solved again from where it stopped, the
// chain must be done within a step or two and move by less than that looser bound: the rule
// must not stop short of the solution on a 2 km chain whose drift mode is soft.
TEST(RobotGraph, SmoothingStopsOnceAStepMovesNoKeyframe) {
  const int n = 1000;
  GraphSettings s;
  RobotGraph g(StartAt(0.0), s, ImuNoise{});
  DriftingChain(g, n, 2e-5);
  FixAtEnd(g, n);
  const SolveReport first = g.SolveAll();
  ASSERT_TRUE(first.usable) << first.message;
  std::vector<Eigen::Vector3d> solved;
  for (int k = 0; k <= n; ++k) solved.push_back(g.At(k).Pose().world_p_body);
  const SolveReport again = g.SolveAll();
  ASSERT_TRUE(again.usable) << again.message;
  EXPECT_LE(again.iterations, 3) << "iterations counted as Ceres does, the initial evaluation included";
  double moved = 0.0;
  for (int k = 0; k <= n; ++k) moved = std::max(moved, (g.At(k).Pose().world_p_body - solved[k]).norm());
  EXPECT_LT(moved, 10.0 * s.full_converged_step_m);
  EXPECT_LT(WorstOffTheStraight(g, n), 0.15);
}

// The same chain with a gyro bias ten times larger: the heading has turned 1.3 rad by the far
// fix and the chain ends kilometres away. Levenberg-Marquardt from there ended in a wrong
// basin (kunming's baseline: the wheels' scale 1.5-3.3x, the path folded, 1000-1900 m off);
// the chain is bent towards the fixes first.
TEST(RobotGraph, SmoothingFindsTheRightBasinFromAKilometreOff) {
  const int n = 1000;
  RobotGraph g(StartAt(0.0), GraphSettings{}, ImuNoise{});
  DriftingChain(g, n, 2e-4);
  const double miss = (g.Last().Pose().world_p_body - Eigen::Vector3d(n * kChainSpacing, 0, 0)).norm();
  EXPECT_GT(miss, 1000.0);
  FixAtEnd(g, n);
  // The online window meets the fix first, pulling its keyframes onto it: a jump before them.
  g.SolveWindow();
  const SolveReport r = g.SolveAll();
  ASSERT_TRUE(r.usable) << r.message;
  EXPECT_LT(WorstOffTheStraight(g, n), 0.5) << "after " << r.iterations << " iterations; the chain ended " << miss << " m off";
  EXPECT_LT(std::abs(g.OdometryScaleError()), 0.01);
}

// The straight chain without gyro bias, its wheels reporting `ratio` times the true travel.
void OverReportingChain(RobotGraph& g, int n, double ratio) { StraightChain(g, n, 0.0, ratio); }

// The wheels over-report by 0.3 % (three times the tyres' tolerance) on a straight 2 km chain
// with a fix at each end: SolveAll holds the scale on its first pass and frees it on the second,
// which must still find it (the far fix is 6 m short of where the wheels say).
TEST(RobotGraph, SmoothingStillEstimatesTheWheelsScaleAfterHoldingIt) {
  const int n = 1000;
  RobotGraph g(StartAt(0.0), GraphSettings{}, ImuNoise{});
  OverReportingChain(g, n, 1.003);
  FixAtEnd(g, n);
  const SolveReport r = g.SolveAll();
  ASSERT_TRUE(r.usable) << r.message;
  EXPECT_NEAR(g.OdometryScaleError(), 1.0 / 1.003 - 1.0, 0.0005);  // true = (1 + k) measured
  EXPECT_LT(std::abs(g.Last().Pose().world_p_body.x() - n * kChainSpacing), 0.05);
  EXPECT_EQ(r.message, "") << "2 sigma is no wrong basin";
}

// A scale error beyond RobotGraph::kScaleBasinSigmas of its prior is taken for a wrong basin:
// the solve is repeated from the same start with the scale held first, and says so. Here the
// prior is made 14 times too tight for the same 0.3 % chain (and the wheels otherwise exact), so
// the (right) solution, 30 sigma, trips the rule; the repeat must end there too.
TEST(RobotGraph, AWheelsScaleFarBeyondItsToleranceIsSolvedAgainWithItHeldFirst) {
  const int n = 1000;
  GraphSettings s;
  s.odometry_scale_sigma = 0.0001;
  s.odometry_sigma_per_sqrt_m = 0.0001;  // wheels that only the scale can be wrong in
  RobotGraph g(StartAt(0.0), s, ImuNoise{});
  OverReportingChain(g, n, 1.003);
  FixAtEnd(g, n);
  const SolveReport r = g.SolveAll();
  ASSERT_TRUE(r.usable) << r.message;
  EXPECT_NE(r.message.find("solved again with it held first"), std::string::npos) << r.message << " k " << g.OdometryScaleError();
  // The free solve is given up at the iteration that takes the scale past the bound, not run to
  // its end (it would be refused there anyway).
  const std::size_t at = r.message.find(" after ");
  ASSERT_NE(at, std::string::npos) << r.message;
  const int abandoned_after = std::stoi(r.message.substr(at + 7));
  EXPECT_GE(abandoned_after, 1);
  EXPECT_LT(abandoned_after, s.max_iterations_full / 5) << r.message;
  EXPECT_LT(std::abs(g.Last().Pose().world_p_body.x() - n * kChainSpacing), 0.05);
  EXPECT_LT(WorstOffTheStraight(g, n), 0.05);
}

// The window prior on keyframe 1 (keyframe 0 marginalised) against the Schur complement of the
// same factors' Gauss-Newton Hessian, taken here by central differences with the rotation
// perturbed as a full-angle vector on the left. Ceres' quaternion tangent is half that angle:
// read as if it were the full angle, the rotation information comes out four times too large.
TEST(RobotGraph, MarginalPriorMatchesAFiniteDifferenceMarginal) {
  GraphSettings s;
  s.window_keyframes = 2;
  const ImuNoise noise;
  RobotGraph g(StartAt(0.0), s, noise);
  auto pre = std::make_shared<ImuPreintegration>(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), noise);
  for (int k = 0; k < 200; ++k) pre->Integrate(Eigen::Vector3d(0.01, -0.02, 0.3), Eigen::Vector3d(0.2, 0.1, kG), 0.005);
  const Eigen::Vector3d displacement(0.25, 0.02, 0.0);
  g.AddKeyframe(1.0, pre, displacement, 0.25, false);
  ASSERT_TRUE(g.SolveWindow().usable);
  ASSERT_EQ(g.MarginalKeyframe(), 1);
  const Eigen::Matrix<double, 15, 15> ours = g.MarginalInformation();

  // The same factors as the graph adds them (robot_graph.cpp: AddStartPrior, AddLink).
  Eigen::Matrix<double, 15, 1> inv;
  inv << Eigen::Vector3d::Constant(1.0 / s.prior_position_sigma_m),
      Eigen::Vector3d::Constant(1.0 / s.prior_rotation_sigma_rad),
      Eigen::Vector3d::Constant(1.0 / s.prior_velocity_sigma_m_s),
      Eigen::Vector3d::Constant(1.0 / s.prior_gyro_bias_sigma),
      Eigen::Vector3d::Constant(1.0 / s.prior_accel_bias_sigma);
  std::array<double, 7> p0{0, 0, 0, 0, 0, 0, 1};
  std::array<double, 9> sb0{};
  std::unique_ptr<ceres::CostFunction> prior(StatePriorFactor::Create(p0, sb0, inv));
  std::unique_ptr<ceres::CostFunction> imu(ImuFactor::Create(pre));
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
  S(0, 0) = 1.0 / (s.odometry_sigma_per_sqrt_m * std::sqrt(0.25));
  S(1, 1) = S(2, 2) = 1.0 / s.odometry_sideways_sigma_m;
  std::unique_ptr<ceres::CostFunction> odometry(WheelOdometryFactor::Create(displacement, S));

  // x = [pose0, sb0, pose1, sb1] at the graph's estimate; 30 tangent directions.
  std::array<double, 7> pose[2] = {g.At(0).pose, g.At(1).pose};
  std::array<double, 9> sb[2] = {g.At(0).speed_bias, g.At(1).speed_bias};
  auto residuals = [&](const Eigen::Matrix<double, 30, 1>& d) {
    std::array<double, 7> pp[2];
    std::array<double, 9> ss[2];
    for (int r = 0; r < 2; ++r) {
      pp[r] = pose[r];
      ss[r] = sb[r];
      for (int i = 0; i < 3; ++i) pp[r][i] += d[15 * r + i];
      const Eigen::Vector3d theta = d.segment<3>(15 * r + 3);
      Eigen::Quaterniond q(pose[r][6], pose[r][3], pose[r][4], pose[r][5]);
      q = Eigen::Quaterniond(Eigen::AngleAxisd(theta.norm(), theta.norm() > 0 ? theta.normalized()
                                                                               : Eigen::Vector3d::UnitX())) * q;
      pp[r][3] = q.x(); pp[r][4] = q.y(); pp[r][5] = q.z(); pp[r][6] = q.w();
      for (int i = 0; i < 9; ++i) ss[r][i] += d[15 * r + 6 + i];
    }
    Eigen::VectorXd out(15 + 15 + 3);
    const double* prior_blocks[] = {pp[0].data(), ss[0].data()};
    const double* imu_blocks[] = {pp[0].data(), ss[0].data(), pp[1].data(), ss[1].data()};
    const double zero_scale = 0.0;
    const double* odo_blocks[] = {pp[0].data(), pp[1].data(), &zero_scale};
    prior->Evaluate(prior_blocks, out.data(), nullptr);
    imu->Evaluate(imu_blocks, out.data() + 15, nullptr);
    odometry->Evaluate(odo_blocks, out.data() + 30, nullptr);
    return out;
  };
  Eigen::MatrixXd J(33, 30);
  for (int c = 0; c < 30; ++c) {
    Eigen::Matrix<double, 30, 1> d = Eigen::Matrix<double, 30, 1>::Zero();
    const double h = 1e-6;
    d[c] = h;
    const Eigen::VectorXd plus = residuals(d);
    d[c] = -h;
    J.col(c) = (plus - residuals(d)) / (2 * h);
  }
  const Eigen::MatrixXd H = J.transpose() * J;
  const Eigen::MatrixXd numeric = H.bottomRightCorner(15, 15) -
      H.bottomLeftCorner(15, 15) * H.topLeftCorner(15, 15).ldlt().solve(H.topRightCorner(15, 15));
  for (int i = 0; i < 15; ++i) {
    for (int j = 0; j < 15; ++j) {
      const double scale = std::sqrt(numeric(i, i) * numeric(j, j));
      EXPECT_NEAR(ours(i, j), numeric(i, j), 1e-3 * scale) << "entry " << i << ", " << j;
    }
  }
}

// A straight pipe along +x, a yaw-biased gyro (2e-5 rad/s, unknown to the prior), no fix at
// the end: dead reckoning curves off by over 100 m in 2 km. Every keyframe's sweep sees the
// same axis (the pipe's, 0.4 m above the body origin) as keyframe 0 did: the heading drift goes.
TEST(RobotGraph, WallFactorRemovesTheHeadingDriftOfABiasedGyroInAStraightPipe) {
  auto run = [](bool wall) {
    GraphSettings s;
    const ImuNoise noise;
    const double v = 0.3, spacing = 2.0, dt = 0.05, bias = 2e-5;
    const int n = 1000;
    RobotGraph g(StartAt(0.0), s, noise);
    const Eigen::Vector3d axis_point(0.0, 0.0, 0.4);  // in the body frame, nearest the origin
    const int straight = g.AddStraight(0, Eigen::Vector3d::UnitX(), axis_point);
    for (int k = 1; k <= n; ++k) {
      auto pre = std::make_shared<ImuPreintegration>(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), noise);
      for (int i = 0; i < static_cast<int>(std::lround(spacing / v / dt)); ++i) {
        pre->Integrate(Eigen::Vector3d(0, 0, bias), Eigen::Vector3d(0, 0, kG), dt);
      }
      g.AddKeyframe(k * spacing / v, pre, Eigen::Vector3d(spacing, 0, 0), spacing, false);
      if (wall) {
        g.AddPipeAxis(k, straight, Eigen::Vector3d::UnitX(), axis_point, 3e-4, 3e-4, 4e-3);
      }
    }
    EXPECT_TRUE(g.SolveAll().usable);
    double worst = 0.0;
    for (int k = 0; k <= n; ++k) {
      worst = std::max(worst, std::abs(g.At(k).Pose().world_p_body.y() - 0.0));
    }
    return worst;
  };
  const double without = run(false), with = run(true);
  EXPECT_GT(without, 100.0);
  EXPECT_LT(with, 0.01) << "without the wall factor " << without << " m";
}

// The same straight with the `paper` preset's IMU (its orientation reported) and a fix at each
// end, every sweep right but the first, which saw the axis turned by 2 mrad and 1 cm to the
// side (an unlucky fit). Tied to that first sweep, every later one would have to see the axis
// 2 mrad off the heading the IMU reports: 2 m off at 1 km. The line is what all 501 sweeps
// agree on.
TEST(RobotGraph, AStraightIsWhatAllItsSweepsSeeNotWhatItsFirstSaw) {
  GraphSettings s;
  s.wall_offset = true;  // the line's position across the axis estimated too
  const ImuNoise noise;
  const double v = 0.3, spacing = 2.0, dt = 0.05;
  const int n = 500;
  RobotGraph g(StartAt(0.0), s, noise);
  const Eigen::Vector3d axis_point(0.0, 0.0, 0.4);
  const Eigen::Vector3d first_axis(std::cos(2e-3), std::sin(2e-3), 0.0);
  const Eigen::Vector3d first_point(0.0, 0.01, 0.4);
  const int straight = g.AddStraight(0, first_axis, first_point);
  g.AddPipeAxis(0, straight, first_axis, first_point, 3e-4, 3e-4, 4e-3);
  for (int k = 1; k <= n; ++k) {
    auto pre = std::make_shared<ImuPreintegration>(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), noise);
    for (int i = 0; i < static_cast<int>(std::lround(spacing / v / dt)); ++i) {
      pre->Integrate(Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, kG), dt);
    }
    g.AddKeyframe(k * spacing / v, pre, Eigen::Vector3d(spacing, 0, 0), spacing, false);
    g.AddPipeAxis(k, straight, Eigen::Vector3d::UnitX(), axis_point, 3e-4, 3e-4, 4e-3);
    g.AddAttitude(k, Eigen::Quaterniond::Identity(), 1e-4);
  }
  GpsFix fix;
  fix.sigma_horizontal_m = 0.0085f;
  fix.sigma_vertical_m = 0.015f;
  fix.world_p_antenna = Eigen::Vector3d(n * spacing, 0, 0.04);
  g.AddGps(n, fix, Eigen::Vector3d(0, 0, 0.04));
  ASSERT_TRUE(g.SolveAll().usable);
  double worst = 0.0;
  for (int k = 0; k <= n; ++k) worst = std::max(worst, std::abs(g.At(k).Pose().world_p_body.y()));
  EXPECT_LT(worst, 0.01);
  const auto [d, x] = g.StraightInWorld(straight);
  EXPECT_LT(std::abs(d.y()), 1e-4) << "the line's direction " << d.transpose();
  // Its side: where the robots are (the first sweep's 1 cm is one of 501 opinions).
  const Eigen::Vector3d mid = g.At(n / 2).Pose().world_p_body;
  const Eigen::Vector3d on_line = x + (mid - x).dot(d) * d;
  EXPECT_LT(std::abs(on_line.y() - mid.y()), 1e-3) << x.transpose();
}

// Wheels that over-report by 0.3 % over 1 km, fixes at both ends: the full smoothing finds the
// scale error (k = 1 / 1.003 - 1) and the positions between the fixes with it.
TEST(RobotGraph, FullSmoothingEstimatesTheWheelsScaleError) {
  GraphSettings s;
  const ImuNoise noise;
  const double v = 0.3, spacing = 2.0, dt = 0.05;
  const int n = 500;
  RobotGraph g(StartAt(0.0), s, noise);
  GpsFix fix;
  fix.sigma_horizontal_m = 0.0085f;
  fix.sigma_vertical_m = 0.015f;
  for (int k = 1; k <= n; ++k) {
    auto pre = std::make_shared<ImuPreintegration>(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), noise);
    for (int i = 0; i < static_cast<int>(std::lround(spacing / v / dt)); ++i) {
      pre->Integrate(Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, kG), dt);
    }
    g.AddKeyframe(k * spacing / v, pre, Eigen::Vector3d(1.003 * spacing, 0, 0), 1.003 * spacing, false);
  }
  fix.world_p_antenna = Eigen::Vector3d(n * spacing, 0, 0.04);
  g.AddGps(n, fix, Eigen::Vector3d(0, 0, 0.04));
  ASSERT_TRUE(g.SolveAll().usable);
  EXPECT_NEAR(g.OdometryScaleError(), 1.0 / 1.003 - 1.0, 2e-4);
  EXPECT_NEAR(g.At(n / 2).Pose().world_p_body.x(), 0.5 * n * spacing, 0.05);
}

TEST(RobotGraph, DegenerateProblemIsReportedNotCrashed) {
  RobotGraph g(StartAt(0.0), GraphSettings{}, ImuNoise{});
  // A keyframe with no IMU samples, no wheel travel and no standstill: nothing constrains it.
  auto empty = std::make_shared<ImuPreintegration>(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), ImuNoise{});
  g.AddKeyframe(1.0, empty, Eigen::Vector3d::Zero(), 0.0, false);
  const SolveReport r = g.SolveWindow();
  EXPECT_FALSE(r.usable);
  EXPECT_TRUE(r.degenerate);
  EXPECT_NE(r.message.find("not constrained"), std::string::npos);
  EXPECT_TRUE(std::isfinite(g.Last().pose[0]));
}

// The `paper` preset's accelerometer turn-on bias is 0.1 m/s^2 per axis. Standing 2 s, the
// window must take it from the accelerometer within its iteration budget; it used to end with
// the bias barely begun and the velocity (0.13 m/s downwards) taking the rest.
TEST(RobotGraph, WindowLearnsALargeAccelerometerBiasAtTheFirstStandstill) {
  GraphSettings s;
  s.prior_accel_bias_sigma = 0.1;
  ImuNoise noise;
  noise.gyro_noise_density = 1.41e-5;
  noise.accel_noise_density = 1.2e-3;
  noise.gyro_random_walk = 1e-8;
  noise.accel_random_walk = 1e-6;
  const Eigen::Vector3d bias(0.02, 0.005, -0.13);
  auto pre = std::make_shared<ImuPreintegration>(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), noise);
  for (int k = 0; k < 400; ++k) pre->Integrate(Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, kG) + bias, 0.005);
  RobotGraph g(StartAt(0.0), s, noise);
  g.AddKeyframe(2.0, pre, Eigen::Vector3d::Zero(), 0.0, true);
  ASSERT_TRUE(g.SolveWindow().usable);
  const Eigen::Map<const Eigen::Vector3d> v(g.Last().speed_bias.data());
  const Eigen::Map<const Eigen::Vector3d> ba(g.Last().speed_bias.data() + 6);
  EXPECT_LT((ba - bias).norm(), 2e-3) << ba.transpose();
  EXPECT_LT(v.norm(), 2e-3) << v.transpose();
}

// Three level straights of 600 m joined by 90-degree bends (left, then right), driven at
// 0.3 m/s: over an hour, twelve of the accelerometer's correlation times. Its bias is the
// `datasheet` kind: a turn-on constant (8 and -6 mg on x and y) plus a Gauss-Markov in-run part
// (0.25 mg, 300 s), with white noise; the gyro is exact. GPS at both ends. A tilt and an
// accelerometer bias look alike on a straight; a bend tells them apart, but under a random walk
// each straight's bias may wander off on its own, and the far fix's height is shared out among
// them. With the bias's own process the turn-on constant is one state for the whole route.
TEST(RobotGraph, FullSmoothingCarriesAGaussMarkovBiasByItsProcess) {
  struct Result {
    double vertical_rms = 0.0;
    Eigen::Vector3d accel_turn_on = Eigen::Vector3d::Zero();
  };
  const Eigen::Vector3d turn_on(0.08 * 0.0980665, -0.06 * 0.0980665, 0.0);
  const double sigma = 2.4517e-3, tau = 300.0;
  auto run = [&](bool by_process, unsigned seed) {
    GraphSettings s;
    s.prior_accel_bias_sigma = std::hypot(1e-2, sigma);
    if (by_process) {
      s.bias_process.gyro_sigma = 7.03e-5;
      s.bias_process.gyro_tau_s = 1000.0;
      s.bias_process.accel_sigma = sigma;
      s.bias_process.accel_tau_s = tau;
      s.bias_process.gyro_turn_on_sigma = 1e-3;
      s.bias_process.accel_turn_on_sigma = 1e-2;
    }
    const ImuNoise noise;  // its random walks: the same process's spectrum over a link
    std::mt19937 rng(seed);
    std::normal_distribution<double> normal;
    const double v = 0.3, dt = 0.05, spacing = 2.0, link_s = spacing / v;
    const int per_straight = 300, per_bend = 3;
    const double bend_turn = M_PI / 2.0 / per_bend, radius = spacing / bend_turn;
    Eigen::Vector3d in_run(sigma * normal(rng), sigma * normal(rng), sigma * normal(rng));
    const double phi = std::exp(-dt / tau), step = sigma * std::sqrt(1.0 - phi * phi);
    const double white = noise.accel_noise_density / std::sqrt(dt);
    RobotGraph g(StartAt(0.0), s, noise);
    g.AddGps(0, ChainFix(0.0), Eigen::Vector3d(0, 0, 0.04));
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    double yaw = 0.0;
    std::vector<Eigen::Vector3d> truth = {p};
    const auto link = [&](double turn) {
      const double rate = turn / link_s;
      auto pre = std::make_shared<ImuPreintegration>(Eigen::Vector3d::Zero(),
                                                     Eigen::Vector3d::Zero(), noise);
      for (int i = 0; i < static_cast<int>(std::lround(link_s / dt)); ++i) {
        for (int a = 0; a < 3; ++a) in_run[a] = phi * in_run[a] + step * normal(rng);
        const Eigen::Vector3d f(0.0, v * rate, kG);  // level: gravity and the bend's centripetal
        const Eigen::Vector3d noise_sample(white * normal(rng), white * normal(rng),
                                           white * normal(rng));
        pre->Integrate(Eigen::Vector3d(0, 0, rate), f + turn_on + in_run + noise_sample, dt);
      }
      const Eigen::Vector3d d =
          turn == 0.0 ? Eigen::Vector3d(spacing, 0, 0)
                      : Eigen::Vector3d(radius * std::sin(std::abs(turn)),
                                        std::copysign(radius * (1.0 - std::cos(turn)), turn), 0);
      p += Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * d;
      yaw += turn;
      truth.push_back(p);
      g.AddKeyframe(g.Size() * link_s, pre, d, spacing, false);
    };
    for (int k = 0; k < per_straight; ++k) link(0.0);
    for (int k = 0; k < per_bend; ++k) link(bend_turn);
    for (int k = 0; k < per_straight; ++k) link(0.0);
    for (int k = 0; k < per_bend; ++k) link(-bend_turn);
    for (int k = 0; k < per_straight; ++k) link(0.0);
    GpsFix end = ChainFix(0.0);
    end.world_p_antenna = p + Eigen::Vector3d(0, 0, 0.04);
    g.AddGps(g.Size() - 1, end, Eigen::Vector3d(0, 0, 0.04));
    EXPECT_TRUE(g.SolveAll().usable);
    Result r;
    for (int k = 0; k < g.Size(); ++k) {
      r.vertical_rms += std::pow(g.At(k).Pose().world_p_body.z() - truth[k].z(), 2);
    }
    r.vertical_rms = std::sqrt(r.vertical_rms / g.Size());
    r.accel_turn_on = Eigen::Map<const Eigen::Vector3d>(g.TurnOnBias().data() + 3);
    return r;
  };
  for (unsigned seed : {1u, 2u, 3u}) {
    const Result walk = run(false, seed), process = run(true, seed);
    EXPECT_LT(process.vertical_rms, 0.5 * walk.vertical_rms)
        << "seed " << seed << ": " << process.vertical_rms << " m by the process, "
        << walk.vertical_rms << " m by the walk";
    // The horizontal constant: what the bends show of it, to a fraction of the in-run sigma.
    EXPECT_LT((process.accel_turn_on - turn_on).head<2>().norm(), sigma)
        << "seed " << seed << ": " << process.accel_turn_on.transpose();
    EXPECT_EQ(walk.accel_turn_on, Eigen::Vector3d::Zero());  // not estimated by the walk
  }
}

TEST(RobotGraph, StandingRobotDoesNotDrift) {
  GraphSettings s;
  RobotGraph g(StartAt(5.0), s, ImuNoise{});
  for (int k = 1; k <= 5; ++k) g.AddKeyframe(10.0 * k, Level(10.0), Eigen::Vector3d::Zero(), 0.0, true);
  EXPECT_TRUE(g.SolveAll().usable);
  EXPECT_NEAR((g.Last().Pose().world_p_body - Eigen::Vector3d(5, 0, 0)).norm(), 0.0, 1e-3);
}

}  // namespace
}  // namespace pipeslam
