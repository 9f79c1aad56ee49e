// Mapping against the simulator's geometry: projection with the true poses reproduces the true
// wall within the LiDAR's noise, the OctoMap marks a known pipe free inside and occupied at the
// wall, the route's wall samples lie on the wall, and the ICP peer's degeneracy factor is small
// along a straight pipe's axis and large in the room.
#include <gtest/gtest.h>

#include <cmath>

#include "eval/map_quality.h"
#include "geometry/route_wall.h"
#include "geometry/world_geometry.h"
#include "core/lidar_geometry.h"
#include "mapping/icp_odometry.h"
#include "mapping/icp_peer_worker.h"
#include "mapping/map_builder.h"
#include "mapping/scan_projection.h"
#include "sensors/lidar_sensor.h"
#include "world/world_loader.h"

namespace pipeslam {
namespace {

World Straight(int length_m = 40) {
  return LoadWorldText(
      "format: pipeslam-world/1\nname: t\nkind: pipes\ninner_diameter_m: 1.0\n"
      "nodes:\n  - {id: A, type: opening, at: [0, 0, 0]}\n  - {id: B, type: opening, at: [" +
          std::to_string(length_m) + ", 0, 0]}\n"
      "pipes:\n  - [A, B]\nroutes:\n  - {name: r, via: [A, B]}\n",
      "straight.yaml");
}

Pose3 OnFloor(const WorldGeometry& g, double s) {
  return PoseOnFloor(g.path.Floor(s, 0.0), RobotCalibration{}.wheel_radius_m);
}

const TriangleMesh& Truth(const WorldGeometry& g) { return g.mesh; }

TEST(Mapping, BeamTableIsTheBeamDirection) {
  const LidarIntrinsics lidar;
  const LidarBeamTable table(lidar);
  for (int ch = 0; ch < lidar.channels; ++ch) {
    for (int c = 0; c < lidar.columns; c += 7) {
      ASSERT_LT((table.At(ch, c) - LidarBeamDirection(lidar, ch, c)).norm(), 1e-15) << ch << " " << c;
    }
  }
}

TEST(Mapping, ProjectionWithTruePosesLiesOnTheTrueWallWithinTheNoise) {
  const WorldGeometry g = WorldGeometry::Build(Straight());
  LidarSensor lidar(LidarSettings{}, RobotCalibration{}, RandomStream(3, "lidar"));
  const SurfaceDistance truth(Truth(g));
  double sum2 = 0.0;
  long n = 0, beyond_4_sigma = 0;
  for (double s = 10.0; s <= 30.0; s += 5.0) {
    const Pose3 pose = OnFloor(g, s);
    const auto at = [&](double) { return pose; };
    const LidarScan scan = lidar.Sweep(0.0, at, *g.caster);
    // Far beams graze the wall, where range noise is no longer normal to it: stay within 8 m.
    for (const auto& p : ProjectScan(scan, RobotCalibration{}, at, 8.0).points) {
      const double d = truth.Distance(p.cast<double>());
      sum2 += d * d;
      beyond_4_sigma += d > 0.12;
      ++n;
    }
  }
  ASSERT_GT(n, 50000);
  // A range error e along a beam meeting the wall at incidence i is e cos(i) off the wall, so
  // the wall distance RMSE is below sigma = 3 cm, and not by much (steep beams dominate).
  const double rmse = std::sqrt(sum2 / n);
  EXPECT_LT(rmse, 0.030);
  EXPECT_GT(rmse, 0.012);
  EXPECT_LT(static_cast<double>(beyond_4_sigma) / n, 1e-3);
}

TEST(Mapping, OctomapFreeInsideAKnownPipeOccupiedAtItsWall) {
  const WorldGeometry g = WorldGeometry::Build(Straight());
  LidarSensor lidar(LidarSettings{}, RobotCalibration{}, RandomStream(4, "lidar"));
  MapSettings settings;
  settings.octomap_every_n_scans = 1;
  settings.octomap_while_running = true;  // the tree of these poses, without a rebuild
  MapBuilder map(RobotCalibration{}, settings);
  for (double s = 5.0; s <= 35.0; s += 0.5) {
    const Pose3 pose = OnFloor(g, s);
    const auto at = [&](double) { return pose; };
    map.AddScan(lidar.Sweep(0.0, at, *g.caster), at);
  }
  // The pipe's axis is the x axis, radius 0.5, floor (invert) at z = -0.5.
  int free_axis = 0, occupied_wall = 0, unknown_outside = 0, samples = 0;
  for (double x = 12.0; x <= 28.0; x += 0.5, ++samples) {
    free_axis += map.Occupancy({x, 0.0, 0.0}) == 0;
    // Cells straddling the wall: centre just inside, at 0.45-0.5 m from the axis.
    const int side = map.Occupancy({x, 0.47, 0.05});
    occupied_wall += side == 1;
    unknown_outside += map.Occupancy({x, 0.0, 0.9}) == -1;
  }
  EXPECT_EQ(free_axis, samples);
  EXPECT_GE(occupied_wall, samples * 9 / 10);
  EXPECT_EQ(unknown_outside, samples);
}

TEST(Mapping, RouteWallSamplesLieOnTheWall) {
  const WorldGeometry g = WorldGeometry::Build(Straight());
  const auto wall = SampleRouteWall(g, 0.1);
  ASSERT_GT(wall.size(), 400u * 30u);
  for (const auto& p : wall) ASSERT_NEAR(p.tail<2>().norm(), 0.5, 0.002);
}

// Sweeps every 0.5 m along a world's route, with the exact rotation between them as the gyro.
std::vector<IcpFrame> IcpAlong(const WorldGeometry& g, double from, double to) {
  LidarSensor lidar(LidarSettings{}, RobotCalibration{}, RandomStream(5, "lidar"));
  std::vector<IcpFrame> frames;
  const Pose3 first = OnFloor(g, from);
  IcpOdometry icp(RobotCalibration{}, IcpSettings{}, {0.0, first});
  Pose3 previous = first;
  for (double s = from; s <= to; s += 0.5) {
    const Pose3 pose = OnFloor(g, s);
    const LidarScan scan = lidar.Sweep(s, [&](double) { return pose; }, *g.caster);
    const Eigen::Quaterniond turn = previous.world_q_body.inverse() * pose.world_q_body;
    frames.push_back(icp.AddScan(scan, &turn));
    previous = pose;
  }
  return frames;
}

TEST(IcpOdometry, DegenerateAlongAStraightPipeNotInTheRoom) {
  // Far from both openings: within the LiDAR's 20 m the pipe has no end to match against.
  const WorldGeometry pipe = WorldGeometry::Build(Straight(100));
  const WorldGeometry room = WorldGeometry::Build(LoadWorld("room"));
  const auto in_pipe = IcpAlong(pipe, 40.0, 50.0);
  const auto in_room = IcpAlong(room, 2.0, 8.0);
  double pipe_axis = 0.0, room_min = 1.0;
  for (std::size_t i = 1; i < in_pipe.size(); ++i) {
    EXPECT_TRUE(in_pipe[i].degenerate);
    pipe_axis = std::max(pipe_axis, in_pipe[i].information_along_body_x);
  }
  for (std::size_t i = 1; i < in_room.size(); ++i) {
    EXPECT_FALSE(in_room[i].degenerate);
    room_min = std::min(room_min, in_room[i].translation_eigen_min);
  }
  EXPECT_LT(pipe_axis, 0.01);
  EXPECT_GT(room_min, 0.05);
  // In the room the matching recovers the 0.5 m steps; in the pipe it cannot see them.
  const double room_travel = (in_room.back().pose.world_p_body - in_room.front().pose.world_p_body).norm();
  const double pipe_travel = (in_pipe.back().pose.world_p_body - in_pipe.front().pose.world_p_body).norm();
  EXPECT_NEAR(room_travel, 6.0, 0.3);
  EXPECT_LT(pipe_travel, 3.0);
}

// The peer fed sweep by sweep while a mission runs gives the same frames as registering the
// sweeps one after another: the worker keeps their order and turns the gyro attitudes into the
// rotation since the previous sweep as IcpOdometry expects.
TEST(IcpPeerWorker, RegistersThePushedSweepsAsTheOdometryWouldInOrder) {
  const WorldGeometry room = WorldGeometry::Build(LoadWorld("room"));
  LidarSensor lidar(LidarSettings{}, RobotCalibration{}, RandomStream(5, "lidar"));
  const Pose3 first = OnFloor(room, 2.0);
  IcpOdometry direct(RobotCalibration{}, IcpSettings{}, {0.0, first});
  IcpPeerWorker worker(RobotCalibration{}, IcpSettings{}, {0.0, first});
  Pose3 previous = first;
  for (double s = 2.0; s <= 8.0; s += 0.5) {
    const Pose3 pose = OnFloor(room, s);
    const LidarScan scan = lidar.Sweep(s, [&](double) { return pose; }, *room.caster);
    const Eigen::Quaterniond turn = previous.world_q_body.inverse() * pose.world_q_body;
    direct.AddScan(scan, s == 2.0 ? nullptr : &turn);
    worker.Push(scan, pose.world_q_body);  // the gyro's attitude, here exact
    previous = pose;
  }
  const IcpOdometry& fed = worker.Finish();
  ASSERT_EQ(fed.Frames().size(), direct.Frames().size());
  EXPECT_EQ(worker.Sweeps(), direct.Frames().size());
  for (std::size_t i = 0; i < fed.Frames().size(); ++i) {
    EXPECT_LT((fed.Frames()[i].pose.world_p_body - direct.Frames()[i].pose.world_p_body).norm(), 1e-6) << i;
    EXPECT_LT(fed.Frames()[i].pose.world_q_body.angularDistance(direct.Frames()[i].pose.world_q_body), 1e-6) << i;
  }
  // The room's matching recovers its 0.5 m steps (not a worker that dropped sweeps).
  EXPECT_NEAR((fed.Frames().back().pose.world_p_body - fed.Frames().front().pose.world_p_body).norm(), 6.0, 0.3);
}

TEST(IcpPeerWorker, ACancelledPeerStopsAndKeepsWhatItRegistered) {
  const WorldGeometry room = WorldGeometry::Build(LoadWorld("room"));
  LidarSensor lidar(LidarSettings{}, RobotCalibration{}, RandomStream(5, "lidar"));
  const Pose3 pose = OnFloor(room, 2.0);
  IcpPeerWorker worker(RobotCalibration{}, IcpSettings{}, {0.0, pose});
  const LidarScan scan = lidar.Sweep(2.0, [&](double) { return pose; }, *room.caster);
  for (int i = 0; i < 50; ++i) worker.Push(scan, pose.world_q_body);
  worker.Cancel();
  worker.Push(scan, pose.world_q_body);  // refused once cancelled
  const IcpOdometry& icp = worker.Finish();
  EXPECT_LT(icp.Frames().size(), 50u);
  EXPECT_EQ(icp.Frames().size(), worker.Sweeps());
}

}  // namespace
}  // namespace pipeslam
