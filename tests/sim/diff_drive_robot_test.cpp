// The robot's true motion is what its wheels did (no slip here): on a room's floor also where
// it leaves the route, across a corner's centre of curvature, where route coordinates are
// singular.
#include "robot/diff_drive_robot.h"

#include <gtest/gtest.h>

#include <cmath>

#include "world/world_loader.h"

namespace pipeslam {
namespace {

// The room's route, its first corner (radius 0.8 m at waypoint (10.8, 1.5)) has its centre of
// curvature at (10.0, 2.3). A robot before the corner turns 45 deg left and drives straight
// through that centre, as the Follower does when it steers at a Leader past the corner.
TEST(DiffDriveRobot, OnAFloorItMovesAsItsWheelsTurnAcrossACornersCentre) {
  const World room = LoadWorld("room");
  const RoutePath path = RoutePath::FromWorld(room);
  const RobotCalibration nominal;
  const double start_s = path.Project(Eigen::Vector3d(9.2, 1.5, 0.0), 8.0, 3.0);
  DiffDriveRobot robot(nominal, nominal.wheel_radius_m, nominal.wheel_radius_m, 10.0, 100.0, start_s);
  const double dt = 0.02;
  // Turn on the spot by 45 deg (pi/4 at 0.5 rad/s), then drive 2 m at 0.3 m/s.
  robot.Command(0.0, 0.5);
  for (int i = 0; i < static_cast<int>(std::lround(M_PI / 4 / 0.5 / dt)); ++i) robot.Step(path, dt, 0.0, 0.0);
  robot.Command(0.0, 0.0);
  for (int i = 0; i < 10; ++i) robot.Step(path, dt, 0.0, 0.0);
  const Pose3 before = robot.TruePose(path);
  const double wheels_before = 0.5 * (robot.State().wheel_left_rad + robot.State().wheel_right_rad);
  robot.Command(0.3, 0.0);
  double closest = 1e9;
  for (int i = 0; i < 300; ++i) {
    robot.Step(path, dt, 0.0, 0.0);
    closest = std::min(closest, (robot.TruePose(path).world_p_body.head<2>() - Eigen::Vector2d(10.0, 2.3)).norm());
  }
  robot.Command(0.0, 0.0);
  for (int i = 0; i < 50; ++i) robot.Step(path, dt, 0.0, 0.0);
  const Pose3 after = robot.TruePose(path);
  const double wheels = 0.5 * (robot.State().wheel_left_rad + robot.State().wheel_right_rad) - wheels_before;
  EXPECT_LT(closest, 0.05) << "the robot did not pass the corner's centre";
  const Eigen::Vector3d moved = after.world_p_body - before.world_p_body;
  // Straight on, by what the wheels turned, at its heading (the rotation is the one it had).
  EXPECT_NEAR(moved.norm(), wheels * nominal.wheel_radius_m, 1e-6);
  EXPECT_NEAR((before.world_q_body.conjugate() * moved).normalized().x(), 1.0, 1e-9);
  EXPECT_NEAR(before.world_q_body.angularDistance(after.world_q_body), 0.0, 1e-9);
}

// The Follower cannot drive through the Leader anywhere on a floor.
TEST(DiffDriveRobot, OnAFloorItStopsAtAnotherRobotsBody) {
  const RoutePath path = RoutePath::FromWorld(LoadWorld("room"));
  const RobotCalibration nominal;
  DiffDriveRobot robot(nominal, nominal.wheel_radius_m, nominal.wheel_radius_m, 10.0, 100.0, 1.0);
  const Eigen::Vector3d ahead = robot.TruePose(path).world_p_body + Eigen::Vector3d(0.5, 0.0, 0.0);
  const Eigen::Vector3d other(ahead.x(), ahead.y(), 0.0);
  robot.Command(0.3, 0.0);
  for (int i = 0; i < 200; ++i) {
    robot.Step(path, 0.02, 0.0, 0.0);
    robot.KeepAwayFrom(path, other, 0.15);
  }
  EXPECT_NEAR((robot.FloorPoint(path) - other).norm(), 0.15, 1e-9);
}

}  // namespace
}  // namespace pipeslam
