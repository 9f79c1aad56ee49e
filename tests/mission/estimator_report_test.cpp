#include "estimator_report.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

namespace pipeslam {
namespace {

// A robot heading along world +y (yawed 90 deg), its covariance 0.1 m along, 1 m across, 0.2 m
// up in its body frame, its error 0.1 m along and 2 m across (world -x): the NEES per body
// direction is 1 along and 4 across, 0 up; the 3D NEES is (1 + 4 + 0) / 3.
TEST(EstimatorReport, NeesIsReportedPerDirectionOfTheBody) {
  std::vector<StampedPose> truth(3);
  for (int i = 0; i < 3; ++i) truth[i].stamp_s = i;
  const Eigen::Quaterniond yaw(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()));
  const Eigen::Matrix3d R = yaw.toRotationMatrix();
  Eigen::Matrix3d body = Eigen::Vector3d(0.01, 1.0, 0.04).asDiagonal();
  EstimatorStats::CovarianceSample s;
  s.robot = RobotId::kLeader;
  s.estimate.stamp_s = 1.0;
  s.estimate.pose.world_q_body = yaw;
  s.estimate.pose.world_p_body = R * Eigen::Vector3d(0.1, 2.0, 0.0);
  s.position_covariance = R * body * R.transpose();
  EstimatorStats::CovarianceSample other = s;
  other.robot = RobotId::kFollower;  // not this robot's
  const NeesSummary n = OnlineNees({s, other}, RobotId::kLeader, truth);
  ASSERT_EQ(n.samples, 1u);
  EXPECT_NEAR(n.mean, 5.0 / 3.0, 1e-9);
  EXPECT_NEAR(n.along.nees, 1.0, 1e-9);
  EXPECT_NEAR(n.across.nees, 4.0, 1e-9);
  EXPECT_NEAR(n.up.nees, 0.0, 1e-9);
  EXPECT_NEAR(n.across.rms_error_m, 2.0, 1e-9);
  EXPECT_NEAR(n.across.rms_sigma_m, 1.0, 1e-9);
  // No truth near the sample in time: nothing to compare.
  s.estimate.stamp_s = 10.0;
  EXPECT_EQ(OnlineNees({s}, RobotId::kLeader, truth).samples, 0u);
}

// A first-order autoregressive series with unit variance: rho_k = phi^k, worth
// n (1 - phi) / (1 + phi) independent draws.
std::vector<double> Autoregressive(std::mt19937& rng, int n, double phi) {
  std::normal_distribution<double> normal;
  std::vector<double> z(n);
  double x = normal(rng);
  for (double& v : z) {
    v = x;
    x = phi * x + std::sqrt(1.0 - phi * phi) * normal(rng);
  }
  return z;
}

TEST(EstimatorReport, EffectiveSamplesCountIndependentDraws) {
  std::mt19937 rng(7);
  const int n = 4000;
  EXPECT_NEAR(EffectiveSamples(Autoregressive(rng, n, 0.0)), n, 0.15 * n);
  const double phi = 0.9, expected = n * (1 - phi) / (1 + phi);
  EXPECT_NEAR(EffectiveSamples(Autoregressive(rng, n, phi)), expected, 0.3 * expected);
  // An offset held over the whole run is one draw, however often it is sampled.
  EXPECT_DOUBLE_EQ(EffectiveSamples(std::vector<double>(300, 1.5)), 1.0);
  EXPECT_EQ(EffectiveSamples({}), 0.0);
}

// Against chi-square tables (chi2(0.025), chi2(0.975) over nu).
TEST(EstimatorReport, ConsistentNeesIntervalIsChiSquares) {
  const auto [lo30, hi30] = ConsistentNeesInterval(30.0);
  EXPECT_NEAR(lo30, 16.791 / 30.0, 2e-3);
  EXPECT_NEAR(hi30, 46.979 / 30.0, 2e-3);
  const auto [lo100, hi100] = ConsistentNeesInterval(100.0);
  EXPECT_NEAR(lo100, 74.222 / 100.0, 1e-3);
  EXPECT_NEAR(hi100, 129.561 / 100.0, 1e-3);
  const auto [lo3, hi3] = ConsistentNeesInterval(3.0);  // one draw: the approximation's worst
  EXPECT_NEAR(lo3, 0.216 / 3.0, 0.015);
  EXPECT_NEAR(hi3, 9.348 / 3.0, 0.02);
}

// A consistent estimator whose errors are slow (each direction autoregressive, sigma 1): its
// run-mean NEES scatters far beyond 1 +- 0.3 from run to run, and falls in the interval from
// its effective samples about 95 % of the time.
TEST(EstimatorReport, AConsistentEstimatorsMeanNeesFallsInItsInterval) {
  std::mt19937 rng(11);
  const int runs = 300, n = 300;
  int inside = 0, within_03 = 0;
  for (int run = 0; run < runs; ++run) {
    double sum = 0.0, draws = 0.0;
    for (int axis = 0; axis < 3; ++axis) {
      const std::vector<double> z = Autoregressive(rng, n, 0.98);
      for (double v : z) sum += v * v / 3.0;
      draws += EffectiveSamples(z);
    }
    const double mean = sum / n;
    const auto [lo, hi] = ConsistentNeesInterval(draws);
    inside += mean >= lo && mean <= hi;
    within_03 += std::abs(mean - 1.0) <= 0.3;
  }
  EXPECT_GT(inside, 0.88 * runs);
  EXPECT_LT(inside, 0.995 * runs);
  EXPECT_LT(within_03, 0.8 * runs);  // what a 1 +- 0.3 bound per run would refuse
}

}  // namespace
}  // namespace pipeslam
