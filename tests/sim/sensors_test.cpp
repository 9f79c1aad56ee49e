#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "geometry/pipe_mesh.h"
#include "geometry/world_geometry.h"
#include "sensors/broadcast_channel.h"
#include "sensors/gps_receiver.h"
#include "sensors/imu_model.h"
#include "sensors/lidar_sensor.h"
#include "sensors/slip_model.h"
#include "sensors/ultrasonic_sensor.h"
#include "sensors/wheel_encoder.h"
#include "world/world_loader.h"

namespace pipeslam {
namespace {

struct Stats {
  double mean = 0.0, std = 0.0;
};
Stats Of(const std::vector<double>& v) {
  Stats s;
  s.mean = std::accumulate(v.begin(), v.end(), 0.0) / v.size();
  double ss = 0.0;
  for (double x : v) ss += (x - s.mean) * (x - s.mean);
  s.std = std::sqrt(ss / v.size());
  return s;
}

// The sample std of n Gaussian draws is within about 4 sigma / sqrt(2 n) of the truth with
// overwhelming probability; the streams are seeded, so the test is also repeatable.
void ExpectStd(const std::vector<double>& v, double sigma) {
  const double tol = 4.0 * sigma / std::sqrt(2.0 * v.size());
  EXPECT_NEAR(Of(v).std, sigma, tol);
}

TEST(ImuModel, WhiteNoiseAndBiasWalkMatchTheDensities) {
  ImuSettings s;
  s.gyro_random_walk = 0.0;
  s.accel_random_walk = 0.0;
  ImuModel imu(s, RandomStream(7, "imu-test"));
  const double dt = 1.0 / s.rate_hz;
  std::vector<double> gx, az;
  for (int k = 0; k < 40000; ++k) {
    const ImuSample m = imu.Measure(k * dt, Eigen::Vector3d(0.1, 0, 0), Eigen::Vector3d(0, 0, 9.81));
    gx.push_back(m.gyro_rad_s.x() - 0.1 - imu.GyroBias().x());
    az.push_back(m.accel_m_s2.z() - 9.81 - imu.AccelBias().z());
  }
  ExpectStd(gx, s.gyro_noise_density / std::sqrt(dt));
  ExpectStd(az, s.accel_noise_density / std::sqrt(dt));
  EXPECT_NEAR(Of(gx).mean, 0.0, 4.0 * s.gyro_noise_density / std::sqrt(dt) / 200.0);

  // Bias random walk: after T seconds the bias has moved with std random_walk * sqrt(T).
  ImuSettings w;
  w.gyro_turn_on_bias_sigma = 0.0;
  std::vector<double> end_bias;
  for (int run = 0; run < 400; ++run) {
    ImuModel walker(w, RandomStream(run, "walk"));
    for (int k = 0; k < 2000; ++k) walker.Measure(k * dt, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
    end_bias.push_back(walker.GyroBias().x());
  }
  ExpectStd(end_bias, w.gyro_random_walk * std::sqrt(2000 * dt));
}

TEST(WheelEncoder, CountsShaftRotationInTicks) {
  WheelEncoderSettings s;
  s.travel_noise_ratio = 0.0;
  WheelEncoder enc(s, 4096, RandomStream(1, "enc"));
  const WheelTicks t = enc.Measure(1.0, 2.0 * M_PI * 3.5, -2.0 * M_PI * 0.25);
  EXPECT_EQ(t.left_ticks, 3 * 4096 + 2048);
  EXPECT_EQ(t.right_ticks, -1024);
  // With noise, increments scatter by the stated ratio.
  WheelEncoderSettings noisy;
  noisy.travel_noise_ratio = 0.01;
  WheelEncoder n(noisy, 4096, RandomStream(2, "enc"));
  std::vector<double> ratios;
  std::int64_t last = 0;
  for (int k = 1; k <= 5000; ++k) {
    const WheelTicks m = n.Measure(k, k * 2.0 * M_PI * 10.0, 0.0);
    ratios.push_back((m.left_ticks - last) / (10.0 * 4096) - 1.0);
    last = m.left_ticks;
  }
  ExpectStd(ratios, 0.01);
}

TEST(SlipModel, BendsSlipOuterWheelMoreAndEventsFollowTheirRate) {
  SlipSettings s;
  s.straight_events_per_km = 0.0;
  SlipModel bends(s, RandomStream(3, "slip"));
  PathPoint left_turn;
  left_turn.in_turn = true;
  left_turn.kappa_g = 0.3;
  const Eigen::Vector2d slip = bends.Update(left_turn, 0.0, 0.002, true);
  EXPECT_GT(slip.y(), slip.x());  // right wheel is the outer one in a left turn
  EXPECT_NEAR(slip.x(), 0.5 * slip.y(), 1e-12);
  EXPECT_EQ(bends.Update(left_turn, 0.0, 0.002, false), Eigen::Vector2d::Zero());

  SlipSettings e;
  e.straight_events_per_km = 20.0;
  SlipModel events(e, RandomStream(4, "slip"));
  PathPoint straight;
  double t = 0.0;
  for (int k = 0; k < 2500000; ++k) events.Update(straight, t += 0.005, 0.002, true);  // 5 km
  EXPECT_NEAR(events.Events(), 100.0, 4.0 * std::sqrt(100.0));
}

World Straight() {
  return LoadWorldText(
      "format: pipeslam-world/1\nname: t\nkind: pipes\ninner_diameter_m: 1.0\n"
      "nodes:\n  - {id: A, type: opening, at: [0, 0, 0]}\n  - {id: B, type: opening, at: [40, 0, 0]}\n"
      "pipes:\n  - [A, B]\nroutes:\n  - {name: r, via: [A, B]}\n",
      "straight.yaml");
}

Pose3 OnFloor(const WorldGeometry& g, double s) {
  return PoseOnFloor(g.path.Floor(s, 0.0), RobotCalibration{}.wheel_radius_m);
}

TEST(UltrasonicSensor, NoiseOutliersAndDropoutsAtTheirRates) {
  const WorldGeometry g = WorldGeometry::Build(Straight());
  UltrasonicSettings s;
  UltrasonicSensor sensor(s, RobotCalibration{}, RandomStream(5, "us"));
  const Pose3 leader = OnFloor(g, 12.0), follower = OnFloor(g, 10.0);
  std::vector<double> errors;
  int outliers = 0, dropouts = 0, n = 20000;
  double truth = 0.0;
  for (int k = 0; k < n; ++k) {
    const UltrasonicResult r = sensor.Measure(k * 0.1, leader, 0.0, follower, *g.caster);
    ASSERT_TRUE(r.follower_in_cone);
    ASSERT_TRUE(r.line_of_sight);
    truth = r.true_range_m;
    if (r.source == EchoSource::kDropout) ++dropouts;
    if (r.source == EchoSource::kOutlier) ++outliers;
    if (r.source == EchoSource::kFollower) errors.push_back(r.reading->range_m - r.true_range_m);
  }
  // Centre distance 2 m minus the transducer's 0.065 m offset and the 0.075 m body radius.
  EXPECT_NEAR(truth, 2.0 - 0.065 - 0.075, 0.01);
  ExpectStd(errors, std::sqrt(s.sigma_m * s.sigma_m + 1e-6 / 12.0));  // plus 1 mm rounding
  const double p_out = (1 - s.dropout_probability) * s.outlier_probability;
  EXPECT_NEAR(dropouts, n * s.dropout_probability, 4 * std::sqrt(n * s.dropout_probability));
  EXPECT_NEAR(outliers, n * p_out, 4 * std::sqrt(n * p_out));
}

TEST(UltrasonicSensor, OutsideTheConeTheWallAnswers) {
  const WorldGeometry g = WorldGeometry::Build(Straight());
  UltrasonicSettings s;
  s.dropout_probability = s.outlier_probability = 0.0;
  UltrasonicSensor sensor(s, RobotCalibration{}, RandomStream(6, "us"));
  // Head turned 60 deg: the beam meets the pipe wall about half a metre away.
  const UltrasonicResult r =
      sensor.Measure(0.0, OnFloor(g, 12.0), 60.0 * M_PI / 180.0, OnFloor(g, 10.0), *g.caster);
  EXPECT_FALSE(r.follower_in_cone);
  EXPECT_EQ(r.source, EchoSource::kWall);
  ASSERT_TRUE(r.reading.has_value());
  EXPECT_LT(r.reading->range_m, 1.2);
}

TEST(UltrasonicSensor, CloseUpTheBodyAnswersAnAimOffByMoreThanTheCone) {
  const WorldGeometry g = WorldGeometry::Build(Straight());
  UltrasonicSettings s;
  s.dropout_probability = s.outlier_probability = 0.0;
  UltrasonicSensor sensor(s, RobotCalibration{}, RandomStream(7, "us"));
  // Aimed 20 deg off (twice the 10 deg half-angle): at 0.3 m the 0.075 m body subtends 14 deg
  // and part of it is inside the cone; at 2 m it subtends 2 deg and the beam misses it.
  const double pan = 20.0 * M_PI / 180.0;
  const UltrasonicResult near = sensor.Measure(0.0, OnFloor(g, 12.0), pan, OnFloor(g, 11.7), *g.caster);
  EXPECT_TRUE(near.follower_in_cone);
  EXPECT_EQ(near.source, EchoSource::kFollower);
  const UltrasonicResult far = sensor.Measure(0.0, OnFloor(g, 12.0), pan, OnFloor(g, 10.0), *g.caster);
  EXPECT_FALSE(far.follower_in_cone);
  EXPECT_NE(far.source, EchoSource::kFollower);
}

TEST(GpsReceiver, FixesOnlyNearOpeningsWithTheirSigma) {
  const WorldGeometry g = WorldGeometry::Build(Straight());
  GpsSettings s;
  GpsReceiver gps(s, RobotCalibration{}, g.openings, RandomStream(8, "gps"));
  EXPECT_FALSE(gps.Measure(0.0, OnFloor(g, 20.0)).has_value());
  std::vector<double> ex, ez;
  const Pose3 at_entry = OnFloor(g, 1.0);
  const Eigen::Vector3d antenna = at_entry.ToWorld(RobotCalibration{}.body_p_gps);
  for (int k = 0; k < 10000; ++k) {
    const auto fix = gps.Measure(k, at_entry);
    ASSERT_TRUE(fix.has_value());
    ex.push_back(fix->world_p_antenna.x() - antenna.x());
    ez.push_back(fix->world_p_antenna.z() - antenna.z());
  }
  ExpectStd(ex, s.sigma_horizontal_m);
  ExpectStd(ez, s.sigma_vertical_m);
}

TEST(BroadcastChannel, LossAndLatencyAsConfigured) {
  BroadcastSettings s;
  BroadcastChannel channel(s, RandomStream(9, "radio"));
  const int n = 20000;
  std::vector<double> latency;
  for (int k = 0; k < n; ++k) {
    channel.Send(BroadcastMessage{}, k * 1.0);
    for (const auto& m : channel.Deliver(k * 1.0 + 0.9)) latency.push_back(m.received_s - m.sent_s);
  }
  EXPECT_EQ(channel.Sent(), n);
  EXPECT_NEAR(channel.Lost(), n * s.loss_probability, 4 * std::sqrt(n * s.loss_probability));
  EXPECT_EQ(static_cast<long>(latency.size()), n - channel.Lost());
  const Stats st = Of(latency);
  // Exponential part: mean and std both equal its mean.
  EXPECT_NEAR(st.mean, s.latency_min_s + s.latency_mean_extra_s, 4 * s.latency_mean_extra_s / std::sqrt(latency.size()));
  EXPECT_GE(*std::min_element(latency.begin(), latency.end()), s.latency_min_s);
}

TEST(LidarSensor, ReturnsLieOnTheWallWithTheStatedRangeError) {
  const WorldGeometry g = WorldGeometry::Build(Straight());
  LidarSettings s;
  LidarSensor lidar(s, RobotCalibration{}, RandomStream(10, "lidar"));
  const Pose3 pose = OnFloor(g, 20.0);
  const LidarScan scan = lidar.Sweep(0.0, [&](double) { return pose; }, *g.caster);
  ASSERT_EQ(scan.range_2mm.size(), static_cast<std::size_t>(16 * 1800));
  const Eigen::Vector3d origin = pose.ToWorld(RobotCalibration{}.body_p_lidar);
  std::vector<double> radial_error;
  int returns = 0;
  for (int ch = 0; ch < 16; ++ch) {
    for (int c = 0; c < 1800; ++c) {
      const auto v = scan.range_2mm[ch * 1800 + c];
      if (v == 0) continue;
      ++returns;
      const Eigen::Vector3d d = pose.world_q_body * lidar.Direction(ch, c);
      const auto exact = g.caster->Cast({origin, d, 100.0});
      ASSERT_TRUE(exact.has_value());
      // Near the minimum range, noisy values below it are dropped, which biases what is left.
      if (*exact > s.min_range_m + 4.0 * s.sigma_m) radial_error.push_back(v * 0.002 - *exact);
      const Eigen::Vector3d hit = origin + *exact * d;
      if (hit.x() > 1.0 && hit.x() < 39.0) {
        // On the analytic wall: 0.5 m from the axis, within the 48-gon's chord error.
        ASSERT_NEAR(hit.tail<2>().norm(), 0.5, 0.0015);
      }
    }
  }
  // A closed pipe answers every beam; the steepest ones meet the curved floor inside the
  // minimum range and are dropped.
  EXPECT_GT(returns, 16 * 1800 * 3 / 4);
  ExpectStd(radial_error, std::sqrt(s.sigma_m * s.sigma_m + 0.002 * 0.002 / 12.0));
  EXPECT_NEAR(Of(radial_error).mean, 0.0, 0.002);
}

}  // namespace
}  // namespace pipeslam
