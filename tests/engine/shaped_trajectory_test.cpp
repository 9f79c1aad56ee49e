#include "mapping/shaped_trajectory.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "mapping/pose_interpolation.h"

namespace pipeslam {
namespace {

// A creeping robot on the floor: it stands 1 s, accelerates to 0.2 m/s in 0.5 s, drives, turns
// through a 0.8 m radius arc from 3 s to 5 s, brakes to a stop at 6.5 s and stands again. The
// truth is integrated at 1 ms; the gyro (200 Hz, with a bias) and the wheels (50 Hz) are sampled
// from it as the simulator's sensors are.
struct Drive {
  double gyro_bias_rad_s = 0.0;
  double wheel_scale = 1.0;
  std::vector<StampedPose> truth;  // every millisecond
  std::vector<ImuSample> imu;
  std::vector<WheelTicks> ticks;
  std::vector<double> travel_at_tick;

  static double Speed(double t) {
    if (t < 1.0) return 0.0;
    if (t < 1.5) return 0.4 * (t - 1.0);
    if (t < 6.0) return 0.2;
    if (t < 6.5) return 0.2 - 0.4 * (t - 6.0);
    return 0.0;
  }
  static double YawRate(double t) { return t >= 3.0 && t < 5.0 ? Speed(t) / 0.8 : 0.0; }

  void Run(const RobotCalibration& calibration) {
    double yaw = 0.3, travel = 0.0;
    Eigen::Vector3d p(1.0, 2.0, 0.0);
    const double dt = 1e-3;
    for (int i = 0; i <= 8000; ++i) {
      const double t = i * dt;
      truth.push_back(
          {t, {p, Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()))}});
      if (i % 5 == 0) {
        ImuSample s;
        s.stamp_s = t;
        s.gyro_rad_s = Eigen::Vector3f(
            0.0f, 0.0f, static_cast<float>(YawRate(t + 0.5 * 5e-3) + gyro_bias_rad_s));
        s.accel_m_s2 = Eigen::Vector3f(0.0f, 0.0f, 9.81f);
        imu.push_back(s);
      }
      if (i % 20 == 0) {
        const auto n = static_cast<std::int64_t>(
            std::floor(wheel_scale * travel / calibration.MetresPerTick()));
        ticks.push_back({t, n, n});
        travel_at_tick.push_back(travel);
      }
      const double v = Speed(t + 0.5 * dt), w = YawRate(t + 0.5 * dt);
      p +=
          v * dt * Eigen::Vector3d(std::cos(yaw + 0.5 * w * dt), std::sin(yaw + 0.5 * w * dt), 0.0);
      yaw += w * dt;
      travel += v * dt;
    }
  }
  StampedPose TruthAt(double t) const {
    return truth[static_cast<std::size_t>(std::lround(t * 1e3))];
  }
  // Keyframes at wheel ticks every `spacing_m` of travel, and where the robot stops and starts.
  std::vector<StampedPose> Keyframes(double spacing_m) const {
    std::vector<StampedPose> k{TruthAt(0.0)};
    double last_travel = 0.0;
    for (std::size_t i = 1; i < ticks.size(); ++i) {
      const double t = ticks[i].stamp_s;
      const bool starts = Speed(t - 0.02) == 0.0 && Speed(t) > 0.0 && t > k.back().stamp_s;
      const bool stops = Speed(t) == 0.0 && Speed(t - 0.02) > 0.0;
      if (starts || stops || travel_at_tick[i] - last_travel >= spacing_m) {
        k.push_back(TruthAt(starts ? t - 0.02 : t));
        last_travel = travel_at_tick[i];
      }
    }
    if (k.back().stamp_s < ticks.back().stamp_s) k.push_back(TruthAt(ticks.back().stamp_s));
    return k;
  }
  // The measurements stamped in (from_s, until_s], in time order.
  void FeedTo(ShapedTrajectory& shape, RobotId robot, double until_s = 1e9,
              double from_s = -1.0) const {
    std::size_t i = 0, j = 0;
    while (i < imu.size() || j < ticks.size()) {
      const bool imu_first =
          j == ticks.size() || (i < imu.size() && imu[i].stamp_s <= ticks[j].stamp_s);
      const double t = imu_first ? imu[i].stamp_s : ticks[j].stamp_s;
      if (t > until_s) return;
      if (imu_first) {
        if (t > from_s) shape.OnImu(robot, imu[i]);
        ++i;
      } else {
        if (t > from_s) shape.OnWheelTicks(robot, ticks[j]);
        ++j;
      }
    }
  }
};

struct Errors {
  double position_m = 0.0;
  double rotation_rad = 0.0;
};

template <typename PoseAt>
Errors WorstError(const Drive& drive, PoseAt pose_at) {
  Errors e;
  for (double t = 0.0; t <= 7.9; t += 0.013) {
    const Pose3 estimate = pose_at(t);
    const Pose3 truth = drive.TruthAt(t).pose;
    e.position_m = std::max(e.position_m, (estimate.world_p_body - truth.world_p_body).norm());
    e.rotation_rad =
        std::max(e.rotation_rad, estimate.world_q_body.angularDistance(truth.world_q_body));
  }
  return e;
}

TEST(ShapedTrajectory, FollowsTheStartTheArcAndTheStopBetweenKeyframes) {
  RobotCalibration calibration;
  Drive drive;
  drive.Run(calibration);
  const std::vector<StampedPose> keyframes = drive.Keyframes(0.25);
  ShapedTrajectory shape(RobotId::kLeader, calibration);
  drive.FeedTo(shape, RobotId::kLeader);
  shape.SetKeyframes(keyframes);
  shape.Finish();
  const Errors shaped = WorstError(drive, [&](double t) { return shape.PoseAt(t); });
  const Errors linear = WorstError(drive, [&](double t) { return InterpolatePose(keyframes, t); });
  EXPECT_LT(shaped.position_m, 2e-3);
  EXPECT_LT(shaped.rotation_rad, 1e-3);
  // What the rebuild did before: the interval of the start is placed as if the robot had been
  // driving at its mean speed through it.
  EXPECT_GT(linear.position_m, 0.02);
  EXPECT_EQ(shape.LinearQueries(), 0);
  EXPECT_GT(shape.ShapedQueries(), 0);
  // At a keyframe the pose is the keyframe's.
  const Pose3 at = shape.PoseAt(keyframes[5].stamp_s);
  EXPECT_LT((at.world_p_body - keyframes[5].pose.world_p_body).norm(), 1e-12);
}

TEST(ShapedTrajectory, PinsAGyroBiasAndAWheelScaleErrorToTheKeyframes) {
  RobotCalibration calibration;
  Drive drive;
  drive.gyro_bias_rad_s = 0.01;  // 2000 deg/h
  drive.wheel_scale = 1.02;
  drive.Run(calibration);
  const std::vector<StampedPose> keyframes = drive.Keyframes(0.25);
  ShapedTrajectory shape(RobotId::kLeader, calibration);
  shape.SetKeyframes(keyframes);
  drive.FeedTo(shape, RobotId::kLeader);
  shape.Finish();
  const Errors shaped = WorstError(drive, [&](double t) { return shape.PoseAt(t); });
  EXPECT_LT(shaped.position_m, 2e-3);
  EXPECT_LT(shaped.rotation_rad, 1e-3);
  EXPECT_EQ(shape.LinearQueries(), 0);
}

TEST(ShapedTrajectory, AnotherRobotsMotionIsNotUsed) {
  RobotCalibration calibration;
  Drive drive;
  drive.Run(calibration);
  ShapedTrajectory shape(RobotId::kLeader, calibration);
  shape.SetKeyframes(drive.Keyframes(0.25));
  drive.FeedTo(shape, RobotId::kFollower);
  shape.Finish();
  shape.PoseAt(2.0);
  EXPECT_EQ(shape.ShapedQueries(), 0);
  EXPECT_EQ(shape.LinearQueries(), 1);
}

TEST(ShapedTrajectory, KeyframesThatDisagreeWithTheMotionFallBackToTheLine) {
  RobotCalibration calibration;
  Drive drive;
  drive.Run(calibration);
  std::vector<StampedPose> keyframes = drive.Keyframes(0.25);
  // Every other keyframe turned by 0.3 rad: no motion of this robot joins them.
  for (std::size_t i = 0; i < keyframes.size(); i += 2) {
    keyframes[i].pose.world_q_body =
        keyframes[i].pose.world_q_body *
        Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()));
  }
  ShapedTrajectory shape(RobotId::kLeader, calibration);
  shape.SetKeyframes(keyframes);
  drive.FeedTo(shape, RobotId::kLeader);
  shape.Finish();
  const double t = 0.5 * (keyframes[4].stamp_s + keyframes[5].stamp_s);
  const Pose3 pose = shape.PoseAt(t);
  const Pose3 line = InterpolatePose(keyframes, t);
  EXPECT_EQ(shape.LinearQueries(), 1);
  EXPECT_LT((pose.world_p_body - line.world_p_body).norm(), 1e-12);
}

TEST(ShapedTrajectory, KeepsOnlyTheMotionAroundTheSpansAskedFor) {
  RobotCalibration calibration;
  Drive drive;
  drive.Run(calibration);
  ShapedTrajectory shape(RobotId::kLeader, calibration);
  shape.SetKeyframes(drive.Keyframes(0.25));
  shape.KeepOnlyAround({{3.6, 3.7}});
  drive.FeedTo(shape, RobotId::kLeader);
  shape.Finish();
  const Pose3 in_span = shape.PoseAt(3.65);
  EXPECT_EQ(shape.ShapedQueries(), 1);
  EXPECT_LT((in_span.world_p_body - drive.TruthAt(3.65).pose.world_p_body).norm(), 2e-3);
  shape.PoseAt(1.4);  // not kept
  EXPECT_EQ(shape.LinearQueries(), 1);
}

TEST(ShapedTrajectory, IsCompleteOnceTheKeyframeAfterAStampHasBeenHeard) {
  RobotCalibration calibration;
  Drive drive;
  drive.Run(calibration);
  const std::vector<StampedPose> keyframes = drive.Keyframes(0.25);
  ASSERT_GE(keyframes.size(), 6u);
  ShapedTrajectory shape(RobotId::kLeader, calibration);
  shape.SetKeyframes(keyframes);
  const double t = 0.5 * (keyframes[2].stamp_s + keyframes[3].stamp_s);
  drive.FeedTo(shape, RobotId::kLeader, keyframes[3].stamp_s - 0.01);
  EXPECT_FALSE(shape.Complete(t));
  drive.FeedTo(shape, RobotId::kLeader, keyframes[3].stamp_s, keyframes[3].stamp_s - 0.01);
  EXPECT_TRUE(shape.Complete(t));
  shape.PoseAt(t);
  EXPECT_EQ(shape.ShapedQueries(), 1);
  // Forgotten motion is interpolated linearly again.
  shape.ForgetBefore(keyframes[5].stamp_s);
  shape.PoseAt(t);
  EXPECT_EQ(shape.LinearQueries(), 1);
}

// The long case: 4.1 km of weaving drive at 1 m/s (kunming's length), streamed as a run's rebuild
// reads it (the motion forgotten behind each query, as ShapedSweeps does): four kilometres out
// the poses between keyframes are as exact as at the start (the track is held in double).
TEST(ShapedTrajectory, HoldsItsPrecisionFourKilometresOut) {
  RobotCalibration calibration;
  const double dt = 0.005, speed = 1.0, duration = 4100.0;
  auto yaw_rate = [](double t) { return 0.02 * std::cos(0.05 * t); };
  std::vector<ImuSample> imu;
  std::vector<WheelTicks> ticks;
  std::vector<StampedPose> keyframes, queries;
  double yaw = 0.0, travel = 0.0, last_keyframe_travel = -1.0;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  const auto steps = static_cast<long>(duration / dt);
  for (long i = 0; i <= steps; ++i) {
    const double t = i * dt;
    const StampedPose here{
        t, {p, Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()))}};
    ImuSample s;
    s.stamp_s = t;
    s.gyro_rad_s = Eigen::Vector3f(0.0f, 0.0f, static_cast<float>(yaw_rate(t + 0.5 * dt)));
    imu.push_back(s);
    if (i % 4 == 0) {
      const auto n = static_cast<std::int64_t>(std::floor(travel / calibration.MetresPerTick()));
      ticks.push_back({t, n, n});
      if (travel - last_keyframe_travel >= 0.25) {
        keyframes.push_back(here);
        last_keyframe_travel = travel;
      }
    }
    if (i % 2000 == 7) queries.push_back(here);  // every 10 s, between ticks
    const double w = yaw_rate(t + 0.5 * dt);
    p += speed * dt *
         Eigen::Vector3d(std::cos(yaw + 0.5 * w * dt), std::sin(yaw + 0.5 * w * dt), 0.0);
    yaw += w * dt;
    travel += speed * dt;
  }
  ShapedTrajectory shape(RobotId::kLeader, calibration);
  shape.SetKeyframes(keyframes);
  std::size_t next_imu = 0, next_tick = 0;
  double worst_m = 0.0, worst_far_m = 0.0;
  for (const StampedPose& q : queries) {
    while (!shape.Complete(q.stamp_s)) {
      ASSERT_LT(next_tick, ticks.size());
      if (next_imu < imu.size() && imu[next_imu].stamp_s <= ticks[next_tick].stamp_s) {
        shape.OnImu(RobotId::kLeader, imu[next_imu++]);
      } else {
        shape.OnWheelTicks(RobotId::kLeader, ticks[next_tick++]);
      }
    }
    const double e = (shape.PoseAt(q.stamp_s).world_p_body - q.pose.world_p_body).norm();
    worst_m = std::max(worst_m, e);
    if (q.pose.world_p_body.norm() > 3000.0) worst_far_m = std::max(worst_far_m, e);
    shape.ForgetBefore(q.stamp_s);
  }
  ASSERT_GT(queries.size(), 400u);
  EXPECT_EQ(shape.LinearQueries(), 0);
  EXPECT_LT(worst_m, 1e-3);
  EXPECT_LT(worst_far_m, 1e-3);
}

}  // namespace
}  // namespace pipeslam
