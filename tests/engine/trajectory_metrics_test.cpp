#include "eval/trajectory_metrics.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <optional>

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

// A robot's truth at the simulator's 50 Hz: creeping with a start and a stop, standing still
// between, its heading wobbling by up to 1 mrad (the steering), as kunming's truth does.
std::vector<StampedPose> CreepingTruth(double seconds) {
  std::vector<StampedPose> truth;
  double x = 0.0;
  for (int i = 0; i <= static_cast<int>(50 * seconds); ++i) {
    const double t = i / 50.0;
    const double phase = std::fmod(t, 20.0);  // 12 s moving, 8 s standing, in turn
    const double v = phase < 12.0 ? 0.2 * std::min(1.0, std::min(phase, 12.0 - phase) / 0.5) : 0.0;
    x += v / 50.0;
    StampedPose p = At(t, x, 0.01 * std::sin(0.05 * x), 0.001 * x);
    if (v > 0.0) {
      const double yaw =
          1e-3 * std::sin(2.0 * M_PI * 3.1 * t) + 4e-4 * std::sin(2.0 * M_PI * 7.3 * t);
      p.pose.world_q_body = Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()));
    }
    truth.push_back(p);
  }
  return truth;
}

// The truth kept where interpolation needs it: every pose of the simulator's within the bound of
// TruthAt over the kept ones, a pose kept at least once a second, far fewer kept than fed.
TEST(TruthThinner, KeepsWhatInterpolationNeedsWithinItsBound) {
  const std::vector<StampedPose> truth = CreepingTruth(600.0);
  TruthThinner thinner;
  std::vector<StampedPose> kept;
  for (const StampedPose& p : truth) thinner.Add(p, kept);
  thinner.Flush(kept);
  ASSERT_GE(kept.size(), 2u);
  EXPECT_EQ(kept.front().stamp_s, truth.front().stamp_s);
  EXPECT_EQ(kept.back().stamp_s, truth.back().stamp_s);
  for (std::size_t i = 1; i < kept.size(); ++i) {
    EXPECT_GT(kept[i].stamp_s, kept[i - 1].stamp_s);
    EXPECT_LE(kept[i].stamp_s - kept[i - 1].stamp_s, TruthThinner::kMaxGapS + 1e-9);
  }
  double worst_m = 0.0, worst_rad = 0.0;
  for (const StampedPose& p : truth) {
    const std::optional<Pose3> at = TruthAt(kept, p.stamp_s);
    ASSERT_TRUE(at) << p.stamp_s;
    worst_m = std::max(worst_m, (at->world_p_body - p.pose.world_p_body).norm());
    worst_rad = std::max(worst_rad, at->world_q_body.angularDistance(p.pose.world_q_body));
  }
  EXPECT_LE(worst_m, TruthThinner::kPositionM * (1.0 + 1e-9));
  EXPECT_LE(worst_rad, TruthThinner::kRotationRad * (1.0 + 1e-9));
  EXPECT_GT(worst_rad, 0.3 * TruthThinner::kRotationRad) << "the wobble is what sets the rate";
  EXPECT_LT(kept.size(), truth.size() / 2);  // kunming seed 1: 38 %
  // Standing still it keeps one pose a second.
  std::size_t standing = 0;
  for (const StampedPose& k : kept)
    standing += std::fmod(k.stamp_s, 20.0) > 12.5 && std::fmod(k.stamp_s, 20.0) < 19.5;
  EXPECT_NEAR(static_cast<double>(standing), 30.0 * 7.0, 30.0 * 1.5);
}

TEST(TruthAt, TakesAPoseAtItsStampAndInterpolatesOnlyAcrossShortGaps) {
  const std::vector<StampedPose> truth = {At(1.0, 0, 0, 0), At(2.0, 1, 0, 0), At(5.0, 4, 0, 0)};
  EXPECT_EQ(TruthAt(truth, 2.0)->world_p_body, Eigen::Vector3d(1, 0, 0));
  EXPECT_NEAR(TruthAt(truth, 1.25)->world_p_body.x(), 0.25, 1e-15);
  EXPECT_FALSE(TruthAt(truth, 3.0));   // a 3 s gap
  EXPECT_TRUE(TruthAt(truth, 0.995));  // the nearest within 10 ms of an end
  EXPECT_FALSE(TruthAt(truth, 0.9));
  EXPECT_FALSE(TruthAt(truth, 5.1));
  EXPECT_FALSE(TruthAt({}, 1.0));
  EXPECT_EQ(TruthAtStamps(truth, {At(1.5, 9, 9, 9), At(3.0, 9, 9, 9)}).size(), 1u);
}

// A thinned truth and two estimates at keyframe stamps off the truth's by up to 6 ms: the truth
// written beside them (ThinTruth) is a small part of it and, evaluated as evo does (the nearest
// stamp), gives the APE and RPE of the truth at the estimates' own stamps, to the last bit.
TEST(ThinTruth, KeepsTheTruthAtTheEstimatesStampsAndOneASecond) {
  std::vector<StampedPose> truth;
  for (int i = 0; i <= 50 * 600; ++i) {
    const double t = i / 50.0;
    truth.push_back(At(t, 0.1 * t, std::sin(0.01 * t), 0.001 * t));
  }
  std::vector<StampedPose> smoothed, online;
  for (int k = 0; k < 900; ++k) {
    const double t = 0.3 + 0.66 * k + 0.004 * std::sin(7.0 * k);
    smoothed.push_back(At(t, 0.1 * t + 0.01 * std::cos(0.1 * k), std::sin(0.01 * t), 0.001 * t));
    online.push_back(At(t + 0.002, 0.1 * t + 0.05, std::sin(0.01 * t) - 0.02, 0.001 * t));
  }
  const std::vector<StampedPose> thin = ThinTruth(truth, {&smoothed, &online});
  EXPECT_LT(thin.size(), truth.size() / 10);
  EXPECT_GT(thin.size(), smoothed.size() + online.size());
  EXPECT_EQ(thin.front().stamp_s, truth.front().stamp_s);
  EXPECT_EQ(thin.back().stamp_s, truth.back().stamp_s);
  for (std::size_t i = 1; i < thin.size(); ++i) {
    EXPECT_GT(thin[i].stamp_s, thin[i - 1].stamp_s);
    EXPECT_LE(thin[i].stamp_s - thin[i - 1].stamp_s, 1.0 + 1e-9);
  }
  for (const auto* estimate : {&smoothed, &online}) {
    const std::vector<StampedPose> reference = TruthAtStamps(truth, *estimate);
    ASSERT_EQ(reference.size(), estimate->size());
    const ApeResult exact = ComputeApe(reference, *estimate, Alignment::kNone);
    const ApeResult written = ComputeApe(thin, *estimate, Alignment::kNone);
    EXPECT_EQ(exact.stats.count, written.stats.count);
    EXPECT_EQ(exact.stats.rmse, written.stats.rmse);
    EXPECT_EQ(exact.errors_m, written.errors_m);
    EXPECT_EQ(ComputeRpe(reference, *estimate, 1.0).stats.rmse,
              ComputeRpe(thin, *estimate, 1.0).stats.rmse);
    // Against the nearest truth pose alone (up to 10 ms off) the figures would differ.
    EXPECT_NE(ComputeApe(truth, *estimate, Alignment::kNone).errors_m, exact.errors_m);
  }
  // Out of order, nothing is dropped (the association's shortcut needs sorted stamps).
  std::vector<StampedPose> shuffled = {truth[5], truth[1], truth[9]};
  EXPECT_EQ(ThinTruth(shuffled, {&smoothed}).size(), 3u);
}

}  // namespace
}  // namespace pipeslam
