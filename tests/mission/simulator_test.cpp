#include "simulator.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include "eval/tum_io.h"
#include "mission_runner.h"
#include "replay.h"
#include "world/world_loader.h"
#include "world_info.h"

namespace pipeslam {
namespace {

struct Mission {
  World world;
  std::unique_ptr<WorldGeometry> geometry;
  MissionRun run;
};

Mission RunWorld(const std::string& name, MissionKind kind, bool lidar, std::uint64_t seed = 1,
                 std::optional<std::filesystem::path> recording = std::nullopt,
                 EstimatorKind estimator = EstimatorKind::kDeadReckoning) {
  Mission m;
  m.world = LoadWorld(name);
  m.geometry = std::make_unique<WorldGeometry>(WorldGeometry::Build(m.world));
  MissionRequest r;
  r.world = &m.world;
  r.world_yaml = ReadWorldText(m.world);
  r.geometry = m.geometry.get();
  r.options.seed = seed;
  r.options.kind = kind;
  r.options.lidar = lidar;
  r.recording = recording;
  r.estimator = estimator;
  m.run = RunMission(r);
  return m;
}

// Every true pose must keep the robot's body inside the pipe: its top rim corners within the
// inner radius of the centreline nearest to them.
void ExpectInsidePipe(const Mission& m, RobotId id) {
  const RoutePath& path = m.geometry->path;
  const RobotCalibration cal;
  double s_hint = 0.0;
  double worst = 0.0;
  for (const StampedPose& p : m.run.truth.at(id)) {
    s_hint = path.Project(p.pose.world_p_body, s_hint, 5.0);
    const PathPoint at = path.At(s_hint);
    for (double a = 0; a < 2 * M_PI; a += M_PI / 4) {
      const Eigen::Vector3d corner = p.pose.ToWorld(
          {cal.body_radius_m * std::cos(a), cal.body_radius_m * std::sin(a), cal.body_height_m - cal.wheel_radius_m});
      const Eigen::Vector3d off = corner - at.center;
      const double radial = (off - off.dot(at.tangent) * at.tangent).norm();
      worst = std::max(worst, radial);
    }
  }
  EXPECT_LT(worst, 0.5 * m.world.network.pipes.front().inner_diameter_m) << RobotName(id);
}

TEST(Simulator, SimplePipeCreepKeepsDistanceAndLineOfSight) {
  const Mission m = RunWorld("simple-pipe", MissionKind::kCooperative, false);
  const SimulationStats& s = m.run.stats;
  EXPECT_EQ(s.status, "completed");
  EXPECT_GT(s.creep_cycles, 20);
  // The beam keeps its line of sight but for moments at a few bends, where the wall comes
  // between the robots. Over seeds 1-6 (datasheet noise, kunming's 274 000 attempts) that was
  // 0 to 353 attempts, depending on how the creep falls at the tight bends; 244 on seed 1
  // before the tracker took over from readings that agreed with each other, thousands when the
  // pan head aimed where the tracked distance put the Follower. The bound is 1.5e-3.
  EXPECT_LE(s.line_of_sight_lost, 1.5e-3 * s.range_attempts);
  // The coordinator acts on odometry-tracked ranges: the true distance stays near [D_min, D_max].
  // In this world's tight 1.5D bends the Follower can close to body contact (one diameter).
  EXPECT_GT(s.min_separation_m, 2.0 * RobotCalibration{}.body_radius_m - 1e-3);
  EXPECT_LT(s.max_separation_m, s.d_max_cap_m + 0.5);
  EXPECT_LT(s.max_lateral_angle_deg, 30.0);
  for (RobotId id : m.run.robots) {
    EXPECT_NEAR(s.travelled_m[static_cast<int>(id)], m.geometry->path.Length() - 1.4, 1.5);
    ExpectInsidePipe(m, id);
  }
}

// pipes22.stl's network (../shared/cad): a U of 2, 4 and 5 m straights of 0.4 m pipe joined by
// two 1 m bends, where D_max falls to D_min. The Leader used to aim the pan head at where its
// tracked distance put the Follower; a wall echo then confirmed the wrong distance and the
// Follower crept into the Leader (seeds 1, 3, 4). The body now answers when part of it is
// inside the cone, so close up the beam finds it again.
TEST(Simulator, NarrowPipeTightBendsEverySeedCompletes) {
  const auto file = std::filesystem::temp_directory_path() / "pipeslam_narrow_u.yaml";
  std::ofstream(file) << "format: pipeslam-world/1\nname: narrow-u\nkind: pipes\ninner_diameter_m: 0.4\n"
                         "bend_radius_m: 1.0\nnodes:\n  - {id: A, type: opening, at: [0, 0, 0]}\n"
                         "  - {id: K1, type: bend, at: [5, 0, 0]}\n  - {id: K2, type: bend, at: [5, -4, 0]}\n"
                         "  - {id: B, type: opening, at: [3, -4, 0]}\npipes:\n  - [A, K1]\n  - [K1, K2]\n"
                         "  - [K2, B]\nroutes:\n  - {name: main, via: [A, K1, K2, B]}\n";
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    const Mission m = RunWorld(file.string(), MissionKind::kCooperative, false, seed);
    EXPECT_EQ(m.run.stats.status, "completed") << "seed " << seed;
    EXPECT_GT(m.run.stats.min_separation_m, m.world.mission.d_min_m - 0.1) << "seed " << seed;
  }
  std::filesystem::remove(file);
}

TEST(Simulator, KunmingWholeRouteInsideThePipe) {
  const Mission m = RunWorld("kunming", MissionKind::kCooperative, false);
  const SimulationStats& s = m.run.stats;
  ASSERT_EQ(s.status, "completed");
  // The beam keeps its line of sight but for moments at a few bends, where the wall comes
  // between the robots. Over seeds 1-6 (datasheet noise, kunming's 274 000 attempts) that was
  // 0 to 353 attempts, depending on how the creep falls at the tight bends; 244 on seed 1
  // before the tracker took over from readings that agreed with each other, thousands when the
  // pan head aimed where the tracked distance put the Follower. The bound is 1.5e-3.
  EXPECT_LE(s.line_of_sight_lost, 1.5e-3 * s.range_attempts);
  EXPECT_GT(s.min_separation_m, m.world.mission.d_min_m - 0.1);
  for (RobotId id : m.run.robots) ExpectInsidePipe(m, id);
  // GPS is heard only at the two openings of the route (and the robots pass no others).
  EXPECT_GT(s.gps_fixes, 0);
}

TEST(Simulator, BaselineDrivesTheRouteContinuously) {
  const Mission m = RunWorld("simple-pipe", MissionKind::kBaseline, false);
  EXPECT_EQ(m.run.stats.status, "completed");
  EXPECT_EQ(m.run.stats.creep_cycles, 0);
  const double expected = (m.geometry->path.Length() - 1.4) / m.world.mission.mover_speed_m_s;
  EXPECT_NEAR(m.run.stats.mission_time_s, expected + m.world.mission.startup_still_s, 0.15 * expected);
  ExpectInsidePipe(m, RobotId::kBaseline);
}

TEST(Simulator, RoomMissionCompletes) {
  const Mission m = RunWorld("room", MissionKind::kCooperative, true);
  EXPECT_EQ(m.run.stats.status, "completed");
  EXPECT_GT(m.run.stats.lidar_frames, 20);
}

// The estimators are told where the survey put each robot, not where it truly stands: the
// survey's error is drawn per robot with the world's sigmas (the estimator's start prior states
// the same ones), and the same seed draws the same error.
TEST(Simulator, TheSurveyedStartIsTheTruthOffByTheSurveysSigmas) {
  const World world = LoadWorld("simple-pipe");
  const WorldGeometry geometry = WorldGeometry::Build(world);
  double position_sq = 0.0, rotation_sq = 0.0;
  int n = 0;
  for (std::uint64_t seed = 1; seed <= 200; ++seed) {
    SimulationOptions options;
    options.seed = seed;
    options.lidar = false;
    const Simulator sim(world, geometry, options);
    for (RobotId id : sim.Robots()) {
      const Pose3 truth = sim.InitialPose(id).pose, surveyed = sim.SurveyedStart(id).pose;
      const Eigen::Vector3d dp = surveyed.world_p_body - truth.world_p_body;
      const Eigen::AngleAxisd dr(truth.world_q_body.conjugate() * surveyed.world_q_body);
      position_sq += dp.squaredNorm();
      rotation_sq += dr.angle() * dr.angle();
      n += 3;
      EXPECT_EQ(surveyed.world_p_body, sim.SurveyedStart(id).pose.world_p_body);
    }
  }
  // 1200 draws per quantity: the sample sigma is within 6 % of the true one at 3 sigma.
  EXPECT_NEAR(std::sqrt(position_sq / n), world.sensors.survey.position_sigma_m,
              0.06 * world.sensors.survey.position_sigma_m);
  EXPECT_NEAR(std::sqrt(rotation_sq / n), world.sensors.survey.rotation_sigma_rad,
              0.06 * world.sensors.survey.rotation_sigma_rad);
}

// The baseline robot is the Leader's hardware driving alone: a seed's baseline mission starts
// where its Leader starts and draws the same survey error (and the same wheels, biases and
// noise streams), so the two methods are compared on one robot. The Follower draws its own.
TEST(Simulator, TheBaselineIsTheLeadersHardwareOnTheSameStart) {
  const World world = LoadWorld("simple-pipe");
  const WorldGeometry geometry = WorldGeometry::Build(world);
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    SimulationOptions options;
    options.seed = seed;
    options.lidar = false;
    options.kind = MissionKind::kCooperative;
    const Simulator cooperative(world, geometry, options);
    options.kind = MissionKind::kBaseline;
    const Simulator baseline(world, geometry, options);
    const Pose3 leader = cooperative.SurveyedStart(RobotId::kLeader).pose;
    const Pose3 alone = baseline.SurveyedStart(RobotId::kBaseline).pose;
    EXPECT_EQ(cooperative.InitialPose(RobotId::kLeader).pose.world_p_body,
              baseline.InitialPose(RobotId::kBaseline).pose.world_p_body);
    EXPECT_EQ(leader.world_p_body, alone.world_p_body) << "seed " << seed;
    EXPECT_EQ(leader.world_q_body.coeffs(), alone.world_q_body.coeffs()) << "seed " << seed;
    const Pose3 follower = cooperative.SurveyedStart(RobotId::kFollower).pose;
    const Pose3 follower_truth = cooperative.InitialPose(RobotId::kFollower).pose;
    const Pose3 leader_truth = cooperative.InitialPose(RobotId::kLeader).pose;
    EXPECT_GT(((follower.world_p_body - follower_truth.world_p_body) -
               (leader.world_p_body - leader_truth.world_p_body))
                  .norm(),
              1e-6)
        << "seed " << seed;
  }
}

std::string Bytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

TEST(Simulator, SameSeedSameBytesAndReplayMatchesLive) {
  const auto dir = std::filesystem::temp_directory_path() / "pipeslam_determinism";
  std::filesystem::remove_all(dir);
  const Mission a = RunWorld("simple-pipe", MissionKind::kCooperative, true, 42, dir / "a.psrec");
  const Mission b = RunWorld("simple-pipe", MissionKind::kCooperative, true, 42, dir / "b.psrec");
  const Mission c = RunWorld("simple-pipe", MissionKind::kCooperative, true, 43, dir / "c.psrec");
  const std::string bytes_a = Bytes(dir / "a.psrec");
  EXPECT_GT(bytes_a.size(), 1000000u);
  EXPECT_EQ(bytes_a, Bytes(dir / "b.psrec"));
  EXPECT_NE(bytes_a, Bytes(dir / "c.psrec"));

  // Replay without the simulator: the estimator sees the same measurements, gives the same poses.
  const ReplayResult replay = ReplayIntoDeadReckoning(dir / "a.psrec");
  for (RobotId id : a.run.robots) {
    const auto& live = a.run.dead_reckoning.at(id);
    const auto& again = replay.estimates.at(id);
    ASSERT_EQ(live.size(), again.size());
    for (std::size_t i = 0; i < live.size(); ++i) {
      ASSERT_EQ(live[i].stamp_s, again[i].stamp_s);
      ASSERT_EQ(live[i].pose.world_p_body, again[i].pose.world_p_body) << i;
    }
    ASSERT_EQ(replay.truth.at(id).size(), a.run.truth.at(id).size());
  }
  std::filesystem::remove_all(dir);
}

TEST(Simulator, FactorGraphReplayGivesTheLiveEstimate) {
  const auto dir = std::filesystem::temp_directory_path() / "pipeslam_graph_replay";
  std::filesystem::remove_all(dir);
  const Mission m = RunWorld("simple-pipe", MissionKind::kCooperative, false, 1, dir / "live.psrec",
                             EstimatorKind::kFactorGraph);
  const MissionRun& live = m.run;
  EXPECT_EQ(live.stats.status, "completed");
  EXPECT_EQ(live.estimator.failed_solves, 0);
  EXPECT_GT(live.estimator.range_factors, 100);
  const ReplayResult replay = ReplayIntoFactorGraph(dir / "live.psrec");
  for (RobotId id : live.robots) {
    const auto& a = live.smoothed.at(id);
    const auto& b = replay.estimates.at(id);
    ASSERT_EQ(a.size(), b.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
      ASSERT_EQ(a[i].stamp_s, b[i].stamp_s);
      ASSERT_LT((a[i].pose.world_p_body - b[i].pose.world_p_body).norm(), 1e-9) << i;
    }
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace pipeslam
