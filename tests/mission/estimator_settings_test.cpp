// The noise presets reach the estimator: its noise model is derived from the world's sensor
// settings, in a live mission and in a replay of its recording.
#include "estimator_settings.h"
#include "estimation/robot_graph.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "mission_plan.h"
#include "mission_runner.h"
#include "replay.h"
#include "world_info.h"
#include "world/world_loader.h"

namespace pipeslam {
namespace {

World RoomWith(const std::string& preset) {
  std::string text = ReadWorldText(LoadWorld("room"));
  text += "\nnoise: " + preset + "\n";
  return LoadWorldText(text, "room+" + preset);
}

TEST(EstimatorSettings, FollowTheNoisePreset) {
  const EstimatorSettings datasheet = EstimatorSettingsFor(RoomWith("datasheet"));
  // The Gauss-Markov bias as a random walk of its short-term density sigma sqrt(2 / tau).
  EXPECT_NEAR(datasheet.imu.gyro_random_walk, 7.0297e-5 * std::sqrt(2.0 / 1000.0), 1e-9);
  EXPECT_NEAR(datasheet.imu.accel_random_walk, 2.4517e-3 * std::sqrt(2.0 / 300.0), 1e-8);
  EXPECT_FALSE(datasheet.use_imu_orientation);
  // The full smoothing's process for it: the datasheet's instability and time, the turn-on's.
  const BiasProcess& process = datasheet.graph.bias_process;
  EXPECT_TRUE(process.Valid());
  EXPECT_DOUBLE_EQ(process.gyro_sigma, 7.0297e-5);
  EXPECT_DOUBLE_EQ(process.gyro_tau_s, 1000.0);
  EXPECT_DOUBLE_EQ(process.accel_sigma, 2.4517e-3);
  EXPECT_DOUBLE_EQ(process.accel_tau_s, 300.0);
  EXPECT_DOUBLE_EQ(process.gyro_turn_on_sigma, 1e-3);
  EXPECT_DOUBLE_EQ(process.accel_turn_on_sigma, 1e-2);
  const EstimatorSettings stress = EstimatorSettingsFor(RoomWith("stress"));
  EXPECT_DOUBLE_EQ(stress.imu.gyro_random_walk, 1.9393e-5);
  EXPECT_FALSE(stress.graph.bias_process.Valid());  // a random walk has no process about a constant
  const EstimatorSettings paper = EstimatorSettingsFor(RoomWith("paper"));
  EXPECT_TRUE(paper.use_imu_orientation);
  EXPECT_NEAR(paper.imu.gyro_noise_density, 2e-4 / std::sqrt(200.0), 1e-9);
  EXPECT_NEAR(paper.graph.prior_accel_bias_sigma, 0.1, 1e-9);
  EXPECT_LT(paper.imu.gyro_random_walk, 1e-7);  // Gazebo's bias does not move
  EXPECT_FALSE(paper.graph.bias_process.Valid());
}

// The start prior states what the survey does (the simulator draws the start from the same
// figures), for the defaults and for a world that overrides them.
TEST(EstimatorSettings, TheStartPriorIsTheSurveys) {
  const World room = LoadWorld("room");
  const EstimatorSettings defaults = EstimatorSettingsFor(room);
  EXPECT_DOUBLE_EQ(defaults.graph.prior_position_sigma_m, room.sensors.survey.position_sigma_m);
  EXPECT_DOUBLE_EQ(defaults.graph.prior_rotation_sigma_rad, room.sensors.survey.rotation_sigma_rad);
  const std::string text = ReadWorldText(room) +
                           "\nsensors: {survey: {position_sigma_m: 0.05, rotation_sigma_rad: 0.01}}\n";
  const EstimatorSettings loose = EstimatorSettingsFor(LoadWorldText(text, "room+survey"));
  EXPECT_DOUBLE_EQ(loose.graph.prior_position_sigma_m, 0.05);
  EXPECT_DOUBLE_EQ(loose.graph.prior_rotation_sigma_rad, 0.01);
}

// The wheels' noise follows the encoder and slip models of the preset: `paper` has no slip on
// straights and nominal tyres, so only the tyres' compliance is left (2e-3 of each 50 Hz
// sample's 6 mm, the two wheels averaged): 1.1e-4 m/sqrt(m); `datasheet` adds its slip
// events (20 a km, 0.6 s at 0.3 m/s, ratio 0.05-0.25): 2.9e-3 m/sqrt(m).
TEST(EstimatorSettings, TheWheelsNoiseFollowsTheSlipAndEncoderModels) {
  const EstimatorSettings paper = EstimatorSettingsFor(RoomWith("paper"));
  EXPECT_NEAR(paper.graph.odometry_sigma_per_sqrt_m, std::sqrt(0.002 * 0.002 * 0.006 / 2.0), 1e-7);
  const EstimatorSettings datasheet = EstimatorSettingsFor(RoomWith("datasheet"));
  const double r2 = (0.05 * 0.05 + 0.05 * 0.25 + 0.25 * 0.25) / 3.0;
  EXPECT_NEAR(datasheet.graph.odometry_sigma_per_sqrt_m,
              std::sqrt(0.002 * 0.002 * 0.006 / 2.0 + 0.02 * r2 / 2.0 * 0.18 * 0.18), 1e-7);
  // A bend's slip (3 % +- 1 % on the outer wheel, half on the inner) in both presets.
  EXPECT_NEAR(paper.graph.odometry_turn_sigma_ratio, 0.75 * 0.04, 1e-12);
  EXPECT_NEAR(datasheet.graph.odometry_turn_sigma_ratio, 0.75 * 0.04, 1e-12);
  // A world that lets its wheels slip more on bends tells the estimator so.
  std::string text = ReadWorldText(LoadWorld("room")) + "\nslip: {bend_slip_mean: 0.1}\n";
  EXPECT_NEAR(EstimatorSettingsFor(LoadWorldText(text, "room+slip")).graph.odometry_turn_sigma_ratio,
              0.75 * 0.11, 1e-12);
}

// A bend's slip is drawn once for the whole bend, so what it puts sideways is the same on each
// link: over a 90 deg bend the links' sideways sigmas must add up as one bias held through it
// (N times a link's share), not as N independent errors (sqrt(N) times). Straight links keep
// their own small sigma.
TEST(EstimatorSettings, ABendsSidewaysErrorAddsUpAsOneBiasOverTheBend) {
  const GraphSettings g = EstimatorSettingsFor(LoadWorld("kunming")).graph;
  const double travel = 0.27, radius = 3.048, turn = travel / radius;
  const int links = static_cast<int>(std::round(0.5 * M_PI * radius / travel));
  const double share = g.odometry_sideways_turn_ratio * travel * turn;  // one link's bias
  double variance = 0.0;
  for (int i = 0; i < links; ++i) {
    const double s = WheelOdometrySigmas(g, travel, turn).sideways_m;
    variance += s * s - g.odometry_sideways_sigma_m * g.odometry_sideways_sigma_m;
  }
  EXPECT_NEAR(std::sqrt(variance), links * share, 0.06 * links * share);
  EXPECT_NEAR(WheelOdometrySigmas(g, travel, 0.0).sideways_m, g.odometry_sideways_sigma_m, 1e-12);
  EXPECT_NEAR(WheelOdometrySigmas(g, travel, 0.0).along_m, g.odometry_sigma_per_sqrt_m * std::sqrt(travel), 1e-12);
}

TEST(EstimatorSettings, PaperPresetsOrientationReachesTheEstimatorLiveAndReplayed) {
  const World world = RoomWith("paper");
  const WorldGeometry geometry = WorldGeometry::Build(world);
  const std::filesystem::path recording =
      std::filesystem::temp_directory_path() / "pipeslam_estimator_settings_test.psrec";
  MissionRequest request;
  request.world = &world;
  request.world_yaml = ReadWorldText(LoadWorld("room")) + "\nnoise: paper\n";
  request.geometry = &geometry;
  request.options.lidar = false;
  request.estimator = EstimatorKind::kFactorGraph;
  request.recording = recording;
  const MissionRun run = RunMission(request);
  ASSERT_EQ(run.stats.status, "completed") << run.stats.mission_time_s << " s, " << run.stats.creep_cycles << " cycles";
  EXPECT_GT(run.estimator.attitude_factors, 100);
  const ReplayResult replayed = ReplayIntoFactorGraph(recording);
  EXPECT_EQ(replayed.estimator.attitude_factors, run.estimator.attitude_factors);
  std::filesystem::remove(recording);
}

// A plan's noise preset goes into the planned world, and so to the estimator; an unknown one
// is refused with the presets named.
TEST(EstimatorSettings, PlannedPresetReachesTheEstimator) {
  const World room = LoadWorld("room");
  const std::string yaml = ReadWorldText(room);
  MissionPlan plan;
  plan.noise = "stress";
  const World planned = LoadWorldText(ApplyPlan(yaml, room, plan), "plan");
  EXPECT_EQ(planned.noise_preset, "stress");
  EXPECT_DOUBLE_EQ(EstimatorSettingsFor(planned).imu.gyro_random_walk, 1.9393e-5);
  plan.noise = "no-gps";
  EXPECT_EQ(LoadWorldText(ApplyPlan(yaml, room, plan), "plan").sensors.gps.reception_radius_m, 0.0);
  plan.noise = "low";
  try {
    ApplyPlan(yaml, room, plan);
    FAIL() << "accepted an unknown preset";
  } catch (const PlanError& e) {
    EXPECT_NE(std::string(e.what()).find("default, datasheet, paper, stress, no-gps"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace pipeslam
