// The cooperative estimator fed synthetic, noise-free measurements in the simulator's order
// (each IMU sample one tick after its stamp, then the wheel ticks of that tick).
#include "estimation/cooperative_estimator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>

namespace pipeslam {
namespace {

constexpr double kG = 9.80665;
constexpr double kImuDt = 0.005;
constexpr int kTicksPerImu = 4;  // encoders at 50 Hz

// A planar robot's motion: speed and yaw rate as functions of time.
struct Motion {
  std::function<double(double)> speed;
  std::function<double(double)> yaw_rate;
};

class SyntheticRobot {
 public:
  SyntheticRobot(RobotId id, const Motion& motion, double x0 = 0.0) : id_(id), motion_(motion) {
    pose_.world_p_body = {x0, 0, 0};
  }
  StampedPose Initial() const { return {0.0, pose_}; }
  // Advances one IMU step from t to t + dt, feeding the sample stamped t and, on the encoder
  // clock, the ticks at t + dt.
  void Step(int k, CooperativeEstimator& est, const RobotCalibration& cal) {
    const double t = k * kImuDt;
    const double v0 = motion_.speed(t), v1 = motion_.speed(t + kImuDt);
    const double w = motion_.yaw_rate(t);
    ImuSample s;
    s.stamp_s = t;
    s.gyro_rad_s = Eigen::Vector3f(0, 0, static_cast<float>(w));
    s.accel_m_s2 = Eigen::Vector3f(static_cast<float>((v1 - v0) / kImuDt),
                                   static_cast<float>(v0 * w), static_cast<float>(kG));
    if (k > 0) est.OnImu(id_, s);
    // Truth: constant-rate arc over the step.
    const double yaw = std::atan2(2.0 * (pose_.world_q_body.w() * pose_.world_q_body.z()),
                                  1.0 - 2.0 * pose_.world_q_body.z() * pose_.world_q_body.z());
    const double mid = yaw + 0.5 * w * kImuDt;
    const double ds = 0.5 * (v0 + v1) * kImuDt;
    pose_.world_p_body += ds * Eigen::Vector3d(std::cos(mid), std::sin(mid), 0.0);
    pose_.world_q_body = Eigen::Quaterniond(Eigen::AngleAxisd(yaw + w * kImuDt, Eigen::Vector3d::UnitZ()));
    travel_ += ds;
    if ((k + 1) % kTicksPerImu == 0) {
      const double per_tick = 2.0 * M_PI * cal.wheel_radius_m / cal.ticks_per_wheel_rev;
      WheelTicks ticks;
      ticks.stamp_s = (k + 1) * kImuDt;
      ticks.left_ticks = ticks.right_ticks = static_cast<std::int64_t>(std::floor(travel_ / per_tick));
      est.OnWheelTicks(id_, ticks);
    }
  }
  const Pose3& Pose() const { return pose_; }

 private:
  RobotId id_;
  Motion motion_;
  Pose3 pose_;
  double travel_ = 0.0;
};

// Stop and go: stand 2 s, then cycles of 3 s driving a left turn and 3 s standing. Motion
// starts between two encoder ticks (at 2.010 s), as it does on the robots.
double StopAndGoSpeed(double t) {
  const double cycle = 6.0, start = 2.010;
  if (t < start) return 0.0;
  const double u = std::fmod(t - start, cycle);
  if (u >= 3.0) return 0.0;
  const double ramp = 0.2;
  return 0.3 * std::min({1.0, u / ramp, (3.0 - u) / ramp});
}

TEST(CooperativeEstimator, StandstillHoldsNoneOfTheMotionAtARestart) {
  const RobotCalibration cal;
  EstimatorSettings s;
  s.cooperative = false;
  CooperativeEstimator est(cal, s);
  Motion m{StopAndGoSpeed, [](double t) { return StopAndGoSpeed(t) > 0.0 ? 0.2 : 0.0; }};
  SyntheticRobot robot(RobotId::kBaseline, m);
  est.AddRobot(RobotId::kBaseline, robot.Initial());
  for (int k = 0; k < static_cast<int>(32.0 / kImuDt); ++k) robot.Step(k, est, cal);
  est.Finish();
  const EstimatorStats& stats = est.Stats();
  EXPECT_GE(stats.standstill_links, 5);
  // A standstill that took in the first milliseconds of the motion would hold their rotation:
  // 0.2 rad/s over 5-15 ms, 1e-3 rad and more.
  EXPECT_LT(stats.standstill_rotation_rms_rad, 2e-5);
  // And the heading at the end is the true one.
  const auto last = est.Smoothed(RobotId::kBaseline).back().pose;
  const double yaw_error =
      Eigen::AngleAxisd(last.world_q_body.conjugate() * robot.Pose().world_q_body).angle();
  EXPECT_LT(yaw_error, 1e-3);
}

// A robot driving 0.3 m/s past three openings: fixes heard 0-10 s (the entry), 150-160 s and
// 390-400 s (the last, where the mission ends). An opening's full smoothing comes once both
// robots have left it (120 s without a fix), with every fix heard there: the entry's by 140 s,
// the middle one's by 290 s, and none at the last opening, whose smoothing is the mission end's.
TEST(CooperativeEstimator, AnOpeningIsSmoothedOnceItIsBehindTheRobotsAndTheLastOneOnlyAtTheEnd) {
  const RobotCalibration cal;
  EstimatorSettings s;
  s.cooperative = false;
  CooperativeEstimator est(cal, s);
  Motion m{[](double t) { return t < 1.0 ? 0.0 : 0.3 * std::min(1.0, t - 1.0); },
           [](double) { return 0.0; }};
  SyntheticRobot robot(RobotId::kBaseline, m);
  est.AddRobot(RobotId::kBaseline, robot.Initial());
  const auto heard = [](double t) {
    return t < 10.0 || (t >= 150.0 && t < 160.0) || (t >= 390.0 && t < 400.0);
  };
  long at_200 = -1, at_380 = -1;
  for (int k = 0; k < static_cast<int>(400.0 / kImuDt); ++k) {
    robot.Step(k, est, cal);
    const double t = (k + 1) * kImuDt;
    if (heard(t) && (k + 1) % 200 == 0) {  // one fix a second
      GpsFix fix;
      fix.stamp_s = t;
      fix.world_p_antenna = robot.Pose().world_p_body + robot.Pose().world_q_body * cal.body_p_gps;
      fix.sigma_horizontal_m = 0.0085f;
      fix.sigma_vertical_m = 0.015f;
      est.OnGps(RobotId::kBaseline, fix);
    }
    if (k + 1 == static_cast<int>(200.0 / kImuDt)) at_200 = est.Stats().full_smoothings;
    if (k + 1 == static_cast<int>(380.0 / kImuDt)) at_380 = est.Stats().full_smoothings;
  }
  const long before_end = est.Stats().full_smoothings;
  est.Finish();
  EXPECT_EQ(at_200, 1) << "the entry's, not yet the middle opening's";
  EXPECT_EQ(at_380, 2);
  EXPECT_EQ(before_end, 2) << "none at the last opening before the mission's end";
  EXPECT_EQ(est.Stats().full_smoothings, 3);
  EXPECT_EQ(est.Stats().failed_solves, 0);
}

// One NaN gyro sample (and other garbage) at the door: refused and counted, never a Ceres
// CHECK; the estimate goes on from the good samples around it.
TEST(CooperativeEstimator, NonFiniteMeasurementsAreRefusedAtTheDoor) {
  const RobotCalibration cal;
  EstimatorSettings s;
  s.cooperative = false;
  CooperativeEstimator est(cal, s);
  Motion m{StopAndGoSpeed, [](double t) { return StopAndGoSpeed(t) > 0.0 ? 0.2 : 0.0; }};
  SyntheticRobot robot(RobotId::kBaseline, m);
  est.AddRobot(RobotId::kBaseline, robot.Initial());
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int k = 0; k < static_cast<int>(14.0 / kImuDt); ++k) {
    robot.Step(k, est, cal);
    if (k == 700) {
      ImuSample bad;
      bad.stamp_s = k * kImuDt + 1e-4;
      bad.gyro_rad_s = Eigen::Vector3f(nan, 0.0f, 0.0f);
      est.OnImu(RobotId::kBaseline, bad);
      bad.gyro_rad_s.setZero();
      bad.accel_m_s2 = Eigen::Vector3f(0.0f, 0.0f, std::numeric_limits<float>::infinity());
      est.OnImu(RobotId::kBaseline, bad);
      GpsFix fix;
      fix.stamp_s = bad.stamp_s;
      fix.world_p_antenna = Eigen::Vector3d(1e300, 0.0, 0.0);
      fix.sigma_horizontal_m = fix.sigma_vertical_m = 0.01f;
      est.OnGps(RobotId::kBaseline, fix);
      RangeReading r;
      r.stamp_s = bad.stamp_s;
      r.range_m = -nan;
      est.OnRange(r);
    }
  }
  est.Finish();
  const EstimatorStats& stats = est.Stats();
  EXPECT_EQ(stats.refused.count, 4);
  ASSERT_FALSE(stats.refused.first.empty());
  EXPECT_NE(stats.refused.first[0].find("IMU sample at t = 3.500 s refused: gyro is not finite"), std::string::npos)
      << stats.refused.first[0];
  EXPECT_EQ(stats.failed_solves, 0);
  const auto last = est.Smoothed(RobotId::kBaseline).back().pose;
  EXPECT_TRUE(last.world_p_body.allFinite());
  EXPECT_LT((last.world_p_body - robot.Pose().world_p_body).norm(), 0.05);
}

// The Leader extends 2 m from a Follower standing 0.6 m behind; the stage's first reading is
// an outlier. The gate must not anchor the whole stage on it.
// The Follower's pose as broadcast (sent 20 ms before t), then the Leader's range to it at t.
RangeReading HearFollowerAndRangeIt(CooperativeEstimator& est, const SyntheticRobot& leader,
                                    const SyntheticRobot& follower, const RobotCalibration& cal,
                                    double t) {
  BroadcastMessage m;
  m.sent_s = t - 0.02;
  m.received_s = t - 0.01;
  m.from = RobotId::kFollower;
  m.kind = static_cast<std::uint8_t>(BroadcastKind::kPose);
  m.pose = follower.Pose();
  est.OnBroadcast(RobotId::kLeader, m);
  const Eigen::Vector3d source = leader.Pose().ToWorld(cal.body_p_pan_pivot);
  RangeReading r;
  r.stamp_s = t;
  r.range_m = static_cast<float>((source - follower.Pose().world_p_body).head<2>().norm() -
                                 cal.body_radius_m);
  return r;
}

// The Leader drives 2 m away from the standing Follower in one extension stage, ranging it at
// 10 Hz. ranges_first: each range reaches the estimator before the encoder sample of the same
// instant (else after it, as the simulator delivers them). with_outlier: the stage's first
// reading taken is an echo from much farther.
EstimatorStats LeaderExtension(bool ranges_first, bool with_outlier,
                               bool between_keyframes = true) {
  const RobotCalibration cal;
  EstimatorSettings s;
  s.ranges_between_keyframes = between_keyframes;
  CooperativeEstimator est(cal, s);
  auto speed = [](double t) {
    if (t < 1.0 || t > 9.0) return 0.0;
    return 0.25 * std::min({1.0, (t - 1.0) / 0.2, (9.0 - t) / 0.2});
  };
  Motion leader_motion{speed, [](double) { return 0.0; }};
  Motion still{[](double) { return 0.0; }, [](double) { return 0.0; }};
  SyntheticRobot leader(RobotId::kLeader, leader_motion, 0.6);
  SyntheticRobot follower(RobotId::kFollower, still, 0.0);
  est.AddRobot(RobotId::kLeader, leader.Initial());
  est.AddRobot(RobotId::kFollower, follower.Initial());
  est.OnStage({0.5, CreepStage::kExtend});
  int outliers = 0;
  for (int k = 0; k < static_cast<int>(10.0 / kImuDt); ++k) {
    const double t = (k + 1) * kImuDt;
    if (!ranges_first) {
      leader.Step(k, est, cal);
      follower.Step(k, est, cal);
    }
    if ((k + 1) % 20 == 0 && t > 1.0) {
      RangeReading r = HearFollowerAndRangeIt(est, leader, follower, cal, t);
      // The stage's first reading the estimator takes is the outlier: the first keyframe's (0.25 m
      // of travel, on the 10 Hz range clock), or with the readings between keyframes the first
      // one under way.
      const double moved = leader.Pose().world_p_body.x() - 0.6;
      if (with_outlier && outliers == 0 && moved >= (between_keyframes ? 1e-3 : 0.25)) {
        r.range_m += 0.6f;  // an echo from much farther (the wall beyond)
        ++outliers;
      }
      est.OnRange(r);
    }
    if (ranges_first) {
      leader.Step(k, est, cal);
      follower.Step(k, est, cal);
    }
  }
  est.Finish();
  EXPECT_EQ(outliers, with_outlier ? 1 : 0);
  return est.Stats();
}

TEST(CooperativeEstimator, RangeGateRecoversWhenAnOutlierOpensAStage) {
  for (bool between : {false, true}) {
    const EstimatorStats stats = LeaderExtension(true, true, between);
    EXPECT_EQ(stats.gate_recoveries, 1) << between;
    // 2 m at one keyframe per 0.25 m: about 8 ranges, less the outlier and the two it took to
    // see it was one; with every reading of the 8 s at 10 Hz, some 75.
    EXPECT_GE(stats.range_factors, between ? 60 : 5) << between;
    EXPECT_LE(stats.ranges_gated, 2) << between;
  }
}

TEST(CooperativeEstimator, EveryRangeReadingOfTheMotionJoinsAKeyframe) {
  // Between keyframes a reading joins the one before, with the mover's lever since: each one
  // agrees with the truth there, so none is gated and the range residuals stay at the
  // readings' own rounding.
  const EstimatorStats all = LeaderExtension(true, false, true);
  const EstimatorStats keyframes_only = LeaderExtension(true, false, false);
  EXPECT_LE(keyframes_only.range_factors, 10);
  EXPECT_EQ(keyframes_only.range_factors_between_keyframes, 0);
  EXPECT_GE(all.range_factors, 70);
  EXPECT_EQ(all.range_factors - all.range_factors_between_keyframes, keyframes_only.range_factors);
  EXPECT_EQ(all.ranges_gated, 0);
  EXPECT_EQ(all.ranges_inconsistent, 0);
}

TEST(CooperativeEstimator, NoRangeWhileTheReferenceIsStillMoving) {
  // The Follower is the reference but still driving when the Leader's stage starts: its
  // readings would tie the Leader to a Follower pose it had already left. None is taken until
  // the Follower has stood long enough to close its resting keyframe and broadcast from it.
  const RobotCalibration cal;
  EstimatorSettings s;
  CooperativeEstimator est(cal, s);
  auto leader_speed = [](double t) { return t > 1.0 && t < 5.0 ? 0.25 : 0.0; };
  auto follower_speed = [](double t) { return t < 2.0 ? 0.2 : 0.0; };
  SyntheticRobot leader(RobotId::kLeader, {leader_speed, [](double) { return 0.0; }}, 2.0);
  SyntheticRobot follower(RobotId::kFollower, {follower_speed, [](double) { return 0.0; }}, 0.0);
  est.AddRobot(RobotId::kLeader, leader.Initial());
  est.AddRobot(RobotId::kFollower, follower.Initial());
  est.OnStage({0.5, CreepStage::kExtend});
  for (int k = 0; k < static_cast<int>(6.0 / kImuDt); ++k) {
    const double t = (k + 1) * kImuDt;
    if ((k + 1) % 20 == 0 && t > 1.0)
      est.OnRange(HearFollowerAndRangeIt(est, leader, follower, cal, t));
    leader.Step(k, est, cal);
    follower.Step(k, est, cal);
  }
  est.Finish();
  const EstimatorStats stats = est.Stats();
  // The Follower moves until 2 s and its resting keyframe closes still_after_s later: the
  // readings of 1.1-2.3 s are refused, those after taken.
  EXPECT_GE(stats.ranges_reference_moving, 10);
  EXPECT_LE(stats.ranges_reference_moving, 14);
  EXPECT_GE(stats.range_factors, 20);
}

TEST(CooperativeEstimator, TheLeaderKeepsARangeThatArrivesAfterItsKeyframe) {
  // The simulator's order: the encoder sample closes the keyframe, the range of the same
  // instant comes next. Every keyframe on the range clock still gets its range (none did).
  for (bool ranges_first : {true, false}) {
    const EstimatorStats stats = LeaderExtension(ranges_first, false);
    EXPECT_GE(stats.range_factors, 7) << (ranges_first ? "ranges first" : "ticks first");
    EXPECT_EQ(stats.ranges_gated, 0);
  }
}

}  // namespace
}  // namespace pipeslam
