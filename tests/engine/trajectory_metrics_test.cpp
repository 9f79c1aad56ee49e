#include "eval/trajectory_metrics.h"

#include <gtest/gtest.h>

#include <cmath>

namespace pipeslam {
namespace {

StampedPose At(double t, double x, double y, double z) {
  StampedPose p;
  p.stamp_s = t;
  p.pose.world_p_body = {x, y, z};
  return p;
}

TEST(ErrorStatistics, HandComputed) {
  // errors 1, 2, 3, 4: mean 2.5, median 2.5, population std sqrt(1.25), sse 30, rmse sqrt(7.5)
  const ErrorStatistics s = ComputeStatistics({3.0, 1.0, 4.0, 2.0});
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_DOUBLE_EQ(s.median, 2.5);
  EXPECT_DOUBLE_EQ(s.std, std::sqrt(1.25));
  EXPECT_DOUBLE_EQ(s.sse, 30.0);
  EXPECT_DOUBLE_EQ(s.rmse, std::sqrt(7.5));
  EXPECT_DOUBLE_EQ(s.min, 1.0);
  EXPECT_DOUBLE_EQ(s.max, 4.0);
  EXPECT_DOUBLE_EQ(ComputeStatistics({5.0, 1.0, 3.0}).median, 3.0);
}

TEST(Ape, AssociatesNearestStampsWithinTolerance) {
  const std::vector<StampedPose> ref = {At(0.0, 0, 0, 0), At(1.0, 1, 0, 0), At(2.0, 2, 0, 0),
                                        At(3.0, 3, 0, 0)};
  // 0.005 s off: kept; 0.02 s off: dropped (evo's default max_diff is 0.01 s).
  const std::vector<StampedPose> est = {At(0.005, 0, 1, 0), At(1.02, 1, 5, 0), At(2.0, 2, 0, 2)};
  const ApeResult r = ComputeApe(ref, est, Alignment::kNone);
  ASSERT_EQ(r.stats.count, 2u);
  EXPECT_DOUBLE_EQ(r.stats.max, 2.0);
  EXPECT_DOUBLE_EQ(r.stats.min, 1.0);
  EXPECT_DOUBLE_EQ(r.stats.rmse, std::sqrt(2.5));
  EXPECT_THROW(ComputeApe(ref, {At(10.0, 0, 0, 0)}, Alignment::kNone), std::invalid_argument);
}

TEST(Umeyama, RecoversAKnownSimilarity) {
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::Vector3d t(4, -2, 0.5);
  const double c = 1.7;
  std::vector<Eigen::Vector3d> est, ref;
  for (int i = 0; i < 20; ++i) {
    const Eigen::Vector3d p(std::sin(i), std::cos(2.0 * i), 0.1 * i * i);
    est.push_back(p);
    ref.push_back(c * R * p + t);
  }
  const auto sim = Umeyama(est, ref, true);
  ASSERT_TRUE(sim.has_value());
  EXPECT_NEAR((sim->rotation - R).norm(), 0.0, 1e-9);
  EXPECT_NEAR((sim->translation - t).norm(), 0.0, 1e-9);
  EXPECT_NEAR(sim->scale, c, 1e-9);
  // SE(3) on data without scale.
  for (auto& r : ref) r = (r - t) / c + t;
  const auto se3 = Umeyama(est, ref, false);
  ASSERT_TRUE(se3.has_value());
  EXPECT_NEAR((se3->rotation - R).norm(), 0.0, 1e-9);
  EXPECT_DOUBLE_EQ(se3->scale, 1.0);
  // Collinear points do not define a rotation: reported, not guessed.
  EXPECT_FALSE(Umeyama({{0, 0, 0}, {1, 0, 0}, {2, 0, 0}}, {{0, 0, 0}, {0, 1, 0}, {0, 2, 0}}, false));
}

TEST(Ape, AlignmentRemovesARigidOffset) {
  std::vector<StampedPose> ref, est;
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  for (int i = 0; i < 50; ++i) {
    ref.push_back(At(0.1 * i, i, std::sin(0.3 * i), 0.01 * i));
    const Eigen::Vector3d p = R * ref.back().pose.world_p_body + Eigen::Vector3d(3, 1, 0);
    est.push_back(At(0.1 * i, p.x(), p.y(), p.z()));
  }
  EXPECT_GT(ComputeApe(ref, est, Alignment::kNone).stats.rmse, 1.0);
  EXPECT_LT(ComputeApe(ref, est, Alignment::kSE3).stats.rmse, 1e-9);
}

TEST(Rpe, PairsPosesDeltaMetresApartAlongTheReference) {
  std::vector<StampedPose> ref, est;
  for (int i = 0; i <= 10; ++i) {
    ref.push_back(At(i, i, 0, 0));
    est.push_back(At(i, 1.1 * i, 0, 0));  // 10 % scale drift
  }
  const RpeResult r = ComputeRpe(ref, est, 2.0);
  ASSERT_EQ(r.stats.count, 5u);  // (0,2) (2,4) (4,6) (6,8) (8,10)
  EXPECT_NEAR(r.stats.mean, 0.2, 1e-12);
  EXPECT_NEAR(r.stats.std, 0.0, 1e-12);
}

}  // namespace
}  // namespace pipeslam

namespace pipeslam {
namespace {

// A truth at 200 Hz and two estimates at keyframe stamps off the truth's by up to 4 ms: the
// thinned truth is a small part of it and gives the same APE and RPE, to the last bit.
TEST(ThinTruth, KeepsWhatEvaluationAssociatesAndOneASecond) {
  std::vector<StampedPose> truth;
  for (int i = 0; i <= 200 * 600; ++i) {
    const double t = i / 200.0;
    truth.push_back(At(t, 0.1 * t, std::sin(0.01 * t), 0.001 * t));
  }
  std::vector<StampedPose> smoothed, online;
  for (int k = 0; k < 900; ++k) {
    const double t = 0.3 + 0.66 * k + 0.004 * std::sin(7.0 * k);
    smoothed.push_back(At(t, 0.1 * t + 0.01 * std::cos(0.1 * k), std::sin(0.01 * t), 0.001 * t));
    online.push_back(At(t + 0.002, 0.1 * t + 0.05, std::sin(0.01 * t) - 0.02, 0.001 * t));
  }
  const std::vector<StampedPose> thin = ThinTruth(truth, {&smoothed, &online});
  EXPECT_LT(thin.size(), truth.size() / 40);
  EXPECT_GT(thin.size(), smoothed.size());
  EXPECT_EQ(thin.front().stamp_s, truth.front().stamp_s);
  EXPECT_EQ(thin.back().stamp_s, truth.back().stamp_s);
  for (std::size_t i = 1; i < thin.size(); ++i)
    EXPECT_LE(thin[i].stamp_s - thin[i - 1].stamp_s, 1.0 + 1e-9);
  for (const auto* estimate : {&smoothed, &online}) {
    const ApeResult full = ComputeApe(truth, *estimate, Alignment::kNone);
    const ApeResult part = ComputeApe(thin, *estimate, Alignment::kNone);
    EXPECT_EQ(full.stats.count, part.stats.count);
    EXPECT_EQ(full.stats.rmse, part.stats.rmse);
    EXPECT_EQ(full.stats.max, part.stats.max);
    EXPECT_EQ(full.errors_m, part.errors_m);
    EXPECT_EQ(ComputeRpe(truth, *estimate, 1.0).stats.rmse,
              ComputeRpe(thin, *estimate, 1.0).stats.rmse);
  }
  // Out of order, nothing is dropped (the association's shortcut needs sorted stamps).
  std::vector<StampedPose> shuffled = {truth[5], truth[1], truth[9]};
  EXPECT_EQ(ThinTruth(shuffled, {&smoothed}).size(), 3u);
}

}  // namespace
}  // namespace pipeslam
