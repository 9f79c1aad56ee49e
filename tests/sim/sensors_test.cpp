#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "estimation/factors/range_factor.h"
#include "geometry/pipe_mesh.h"
#include "geometry/ray_caster.h"
#include "geometry/world_geometry.h"
#include "sensors/broadcast_channel.h"
#include "sensors/gps_receiver.h"
#include "sensors/imu_model.h"
#include "sensors/lidar_sensor.h"
#include "sensors/slip_model.h"
#include "sensors/ultrasonic_sensor.h"
#include "sensors/wheel_encoder.h"
#include "core/robot_calibration.h"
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

  // Bias random walk (the `stress` preset): after T seconds the bias has moved with std
  // random_walk * sqrt(T).
  ImuSettings w;
  w.bias_model = BiasModel::kRandomWalk;
  w.gyro_turn_on_bias_sigma = 0.0;
  std::vector<double> end_bias;
  for (int run = 0; run < 400; ++run) {
    ImuModel walker(w, RandomStream(run, "walk"));
    for (int k = 0; k < 2000; ++k) walker.Measure(k * dt, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
    end_bias.push_back(walker.GyroBias().x());
  }
  ExpectStd(end_bias, w.gyro_random_walk * std::sqrt(2000 * dt));
}

// The ADIS16448 outputs 16-bit counts (25 LSB per deg/s, 1200 LSB per g): every value is a
// count of its resolution, the registers saturate, and a continuous output (lsb 0) is not
// rounded.
TEST(ImuModel, OutputsTheDevicesCountsAndSaturates) {
  ImuSettings s;
  ImuModel imu(s, RandomStream(3, "counts"));
  const float gyro_lsb = static_cast<float>(s.gyro_lsb_rad_s),
              accel_lsb = static_cast<float>(s.accel_lsb_m_s2);
  EXPECT_NEAR(gyro_lsb, 6.98e-4, 1e-6);
  EXPECT_NEAR(accel_lsb, 8.17e-3, 1e-5);
  for (int k = 0; k < 1000; ++k) {
    const ImuSample m = imu.Measure(k * 0.005, Eigen::Vector3d(0.01 * k, -0.3, 0.02),
                                    Eigen::Vector3d(0.5, -0.1, 9.81));
    EXPECT_EQ(m.gyro_lsb_rad_s, gyro_lsb);
    for (int i = 0; i < 3; ++i) {
      EXPECT_EQ(ImuCountValue(ImuCount(m.gyro_rad_s[i], gyro_lsb), gyro_lsb), m.gyro_rad_s[i]);
      EXPECT_EQ(ImuCountValue(ImuCount(m.accel_m_s2[i], accel_lsb), accel_lsb), m.accel_m_s2[i]);
    }
  }
  const ImuSample big =
      imu.Measure(6.0, Eigen::Vector3d(100.0, -100.0, 0.0), Eigen::Vector3d(1e3, 0, 0));
  EXPECT_EQ(big.gyro_rad_s.x(), ImuCountValue(32767, gyro_lsb));
  EXPECT_EQ(big.gyro_rad_s.y(), ImuCountValue(-32768, gyro_lsb));
  EXPECT_EQ(big.accel_m_s2.x(), ImuCountValue(32767, accel_lsb));

  ImuSettings gazebo;
  gazebo.gyro_lsb_rad_s = 0.0;
  gazebo.accel_lsb_m_s2 = 0.0;
  ImuModel continuous(gazebo, RandomStream(3, "counts"));
  int off_grid = 0;
  for (int k = 0; k < 100; ++k) {
    const ImuSample m =
        continuous.Measure(k * 0.005, Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 9.81));
    EXPECT_EQ(m.gyro_lsb_rad_s, 0.0f);
    off_grid += ImuCountValue(ImuCount(m.gyro_rad_s.x(), gyro_lsb), gyro_lsb) != m.gyro_rad_s.x();
  }
  EXPECT_GT(off_grid, 90);
}

// The datasheet preset's Gauss-Markov bias stays bounded: its std is the instability at any
// time, and its correlation after one correlation time is exp(-1).
TEST(ImuModel, GaussMarkovBiasIsBoundedWithTheStatedCorrelationTime) {
  ImuSettings s;
  s.bias_model = BiasModel::kGaussMarkov;
  s.gyro_turn_on_bias_sigma = 0.0;
  s.gyro_bias_instability = 1e-4;
  s.gyro_bias_correlation_time_s = 2.0;  // short, so that the test runs many of them
  const double dt = 1.0 / s.rate_hz;
  std::vector<double> start, after_tau, after_long;
  double product = 0.0;
  for (int run = 0; run < 2000; ++run) {
    ImuModel imu(s, RandomStream(run, "gm"));
    start.push_back(imu.GyroBias().x());
    for (int k = 0; k < 400; ++k) imu.Measure(k * dt, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
    after_tau.push_back(imu.GyroBias().x());
    product += start.back() * after_tau.back();
    for (int k = 0; k < 4000; ++k) imu.Measure(k * dt, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
    after_long.push_back(imu.GyroBias().x());
  }
  ExpectStd(start, 1e-4);
  ExpectStd(after_tau, 1e-4);
  ExpectStd(after_long, 1e-4);  // 22 correlation times later: still bounded, unlike a walk
  const double correlation = product / start.size() / (1e-4 * 1e-4);
  EXPECT_NEAR(correlation, std::exp(-1.0), 0.06);
}

// The Follower's body as a closed, finely cut cylinder at its pose.
TriangleMesh BodyCylinder(const Pose3& pose, double radius, double half_height) {
  TriangleMesh m;
  const int n = 720;
  const int top = m.AddVertex(pose.ToWorld({0, 0, half_height}));
  const int bottom = m.AddVertex(pose.ToWorld({0, 0, -half_height}));
  for (int i = 0; i < n; ++i) {
    const double a = 2.0 * M_PI * i / n;
    m.AddVertex(pose.ToWorld({radius * std::cos(a), radius * std::sin(a), half_height}));
    m.AddVertex(pose.ToWorld({radius * std::cos(a), radius * std::sin(a), -half_height}));
  }
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    const int ti = 2 + 2 * i, bi = ti + 1, tj = 2 + 2 * j, bj = tj + 1;
    m.triangles.push_back({ti, bi, bj});
    m.triangles.push_back({ti, bj, tj});
    m.triangles.push_back({top, ti, tj});
    m.triangles.push_back({bottom, bj, bi});
  }
  return m;
}

// The range factor's model (the distance at the transducer's height on the Follower's body)
// against the first echo of a dense fan of rays from the transducer onto that body.
TEST(UltrasonicGeometry, RangeModelMatchesRayCastBody) {
  const RobotCalibration cal;
  const RangeTarget target{cal.body_radius_m, 0.5 * cal.body_height_m};
  struct Case {
    double separation_m, height_m, follower_pitch_rad, leader_yaw_rad;
  };
  const Case cases[] = {{0.6, 0.0, 0.0, 0.0}, {2.9, 0.0, 0.0, 0.3},
                        {1.2, 0.05, 0.08, -0.2}, {0.8, -0.03, -0.05, 0.1}};
  for (const Case& c : cases) {
    Pose3 follower;
    follower.world_q_body = Eigen::AngleAxisd(c.follower_pitch_rad, Eigen::Vector3d::UnitY());
    Pose3 leader;
    leader.world_p_body = {c.separation_m, 0.0, c.height_m};
    leader.world_q_body = Eigen::AngleAxisd(c.leader_yaw_rad, Eigen::Vector3d::UnitZ());
    const RayCaster caster(BodyCylinder(follower, target.radius_m, target.half_height_m));
    const Eigen::Vector3d source = leader.ToWorld(cal.body_p_pan_pivot);
    const Eigen::Vector3d toward = (follower.world_p_body - source).normalized();
    const Eigen::Vector3d u = toward.cross(Eigen::Vector3d::UnitZ()).normalized();
    const Eigen::Vector3d w = u.cross(toward);
    std::vector<Ray> rays;
    const double half = 0.12;  // rad, wider than the body seen from 0.5 m
    const int steps = 400;
    for (int i = 0; i <= steps; ++i) {
      for (int j = 0; j <= steps; ++j) {
        const double a = -half + 2 * half * i / steps, b = -half + 2 * half * j / steps;
        rays.push_back({source, (toward + a * u + b * w).normalized(), 10.0});
      }
    }
    std::vector<double> ranges;
    caster.CastMany(rays, ranges);
    double nearest = 1e9;
    for (double r : ranges) {
      if (r >= 0.0) nearest = std::min(nearest, r);
    }
    std::array<double, 7> l{}, f{};
    auto block = [](const Pose3& p, std::array<double, 7>& b) {
      b = {p.world_p_body.x(), p.world_p_body.y(), p.world_p_body.z(), p.world_q_body.x(),
           p.world_q_body.y(), p.world_q_body.z(), p.world_q_body.w()};
    };
    block(leader, l);
    block(follower, f);
    const double model = PredictedRange(l.data(), f.data(), cal.body_p_pan_pivot, target);
    const double centre = (source - follower.world_p_body).norm() - target.radius_m;
    EXPECT_NEAR(model, nearest, 5e-4) << "separation " << c.separation_m << ", centre-distance model "
                                      << centre << " (off by " << centre - nearest << " m)";
  }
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
