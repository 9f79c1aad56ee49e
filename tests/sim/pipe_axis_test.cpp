// The wall factor's measurement: the pipe axis fitted to simulated VLP-16 sweeps in a straight
// pipe, against the known geometry; and that it refuses what is not one straight pipe.
#include <gtest/gtest.h>

#include <cmath>

#include "core/robot_calibration.h"
#include "estimation/pipe_axis_fit.h"
#include "geometry/world_geometry.h"
#include "sensors/lidar_sensor.h"
#include "world/world_loader.h"

namespace pipeslam {
namespace {

World Straight(double diameter_m, double length_m) {
  return LoadWorldText(
      "format: pipeslam-world/1\nname: t\nkind: pipes\ninner_diameter_m: " + std::to_string(diameter_m) +
          "\nnodes:\n  - {id: A, type: opening, at: [0, 0, 0]}\n"
          "  - {id: B, type: bend, at: [" + std::to_string(length_m) + ", 0, 0], radius_m: 3.0}\n"
          "  - {id: C, type: opening, at: [" + std::to_string(length_m) + ", 40, 0]}\n"
          "pipes:\n  - [A, B]\n  - [B, C]\nroutes:\n  - {name: r, via: [A, B, C]}\n",
      "straight.yaml");
}

TEST(PipeAxisFit, FindsTheAxisOfAStraightPipeInTheBodyFrame) {
  const RobotCalibration cal;
  for (double diameter : {0.6, 1.016}) {
    const World w = Straight(diameter, 60.0);
    const WorldGeometry g = WorldGeometry::Build(w);
    LidarSettings ls;
    LidarSensor lidar(ls, cal, RandomStream(3, "lidar"));
    for (double lateral : {0.0, 0.04}) {
      // On the floor at chainage 20 m, a little up the wall, turned 0.05 rad off the axis.
      Pose3 pose = PoseOnFloor(g.path.Floor(20.0, lateral), cal.wheel_radius_m);
      pose.world_q_body = pose.world_q_body * Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitZ());
      const LidarScan scan = lidar.Sweep(0.0, [&](double) { return pose; }, *g.caster);
      const PipeAxisFitResult fit = FitPipeAxis(scan, LidarBeamTable(cal.lidar), cal);
      ASSERT_TRUE(fit.axis) << fit.refused;
      // The true axis: world x through (y, z) = (0, 0).
      const Eigen::Vector3d true_axis = pose.world_q_body.conjugate() * Eigen::Vector3d::UnitX();
      const double angle = std::acos(std::min(1.0, fit.axis->body_axis.dot(true_axis)));
      EXPECT_LT(angle, 5e-4) << "diameter " << diameter << " lateral " << lateral;
      const Eigen::Vector3d world_point = pose.ToWorld(fit.axis->body_axis_point);
      EXPECT_NEAR(world_point.y(), 0.0, 3e-3) << "diameter " << diameter << " lateral " << lateral;
      EXPECT_NEAR(world_point.z(), 0.0, 3e-3) << "diameter " << diameter << " lateral " << lateral;
      EXPECT_NEAR(fit.axis->radius_m, 0.5 * diameter, 5e-3);
      EXPECT_LT(fit.axis->direction_sigma_rad, 5e-4);
      EXPECT_LT(fit.axis->offset_sigma_m, 2e-3);
    }
  }
}

TEST(PipeAxisFit, RefusesASweepInABend) {
  const RobotCalibration cal;
  const World w = Straight(1.016, 30.0);
  const WorldGeometry g = WorldGeometry::Build(w);
  LidarSettings ls;
  LidarSensor lidar(ls, cal, RandomStream(4, "lidar"));
  // In the middle of the 90 degree bend (radius 3 m: its arc starts 3 m before B).
  const double s = 30.0 - 3.0 + 0.25 * M_PI * 3.0;
  const Pose3 pose = PoseOnFloor(g.path.Floor(s, 0.0), cal.wheel_radius_m);
  const LidarScan scan = lidar.Sweep(0.0, [&](double) { return pose; }, *g.caster);
  const PipeAxisFitResult fit = FitPipeAxis(scan, LidarBeamTable(cal.lidar), cal);
  EXPECT_FALSE(fit.axis);
}

// One VLP-16 sweep from a standing pose.
LidarScan SweepFrom(const WorldGeometry& g, const RobotCalibration& cal, int seed,
                    const Pose3& pose) {
  LidarSensor lidar(LidarSettings{}, cal, RandomStream(seed, "lidar"));
  return lidar.Sweep(
      0.0, [&](double) { return pose; }, *g.caster);
}

// Either half of a sweep in a straight pipe sees the same axis as the whole sweep, less precisely
// (about 0.9 mrad against 0.4: half the points; and the range noise tilts either half's pitch,
// some 0.7 mrad, the two halves' tilts opposite and cancelling in the whole sweep).
TEST(PipeAxisFit, EachHalfOfASweepInAStraightPipeFindsTheAxis) {
  const RobotCalibration cal;
  const World w = Straight(0.6, 60.0);
  const WorldGeometry g = WorldGeometry::Build(w);
  Pose3 pose = PoseOnFloor(g.path.Floor(20.0, 0.02), cal.wheel_radius_m);
  pose.world_q_body = pose.world_q_body * Eigen::AngleAxisd(-0.03, Eigen::Vector3d::UnitZ());
  const LidarScan scan = SweepFrom(g, cal, 5, pose);
  const Eigen::Vector3d true_axis = pose.world_q_body.conjugate() * Eigen::Vector3d::UnitX();
  for (const PipeAxisPart part : {PipeAxisPart::kAhead, PipeAxisPart::kBehind}) {
    const PipeAxisFitResult fit = FitPipeAxis(scan, LidarBeamTable(cal.lidar), cal, {}, part);
    ASSERT_TRUE(fit.axis) << fit.refused;
    EXPECT_LT(std::acos(std::min(1.0, fit.axis->body_axis.dot(true_axis))), 2e-3);
    const Eigen::Vector3d world_point = pose.ToWorld(fit.axis->body_axis_point);
    EXPECT_NEAR(world_point.y(), 0.0, 3e-3);
    EXPECT_NEAR(world_point.z(), 0.0, 3e-3);
    EXPECT_LT(fit.axis->direction_sigma_rad, 1e-3);
  }
}

// Approaching a bend the whole sweep is refused but the half behind is one straight pipe; past
// it, the half ahead is, along the new pipe. (The half with the bend in view may pass the fit's
// own tests: a gentle bend bends its axis without raising its rms much. The estimator takes a
// half only where whole sweeps saw its wall straight.)
TEST(PipeAxisFit, NearABendTheHalfAwayFromItSeesItsStraightsAxis) {
  const RobotCalibration cal;
  // The arc (radius 3 m) from chainage 27 to 31.71 m.
  const World w = Straight(0.6, 30.0);
  const WorldGeometry g = WorldGeometry::Build(w);
  const LidarBeamTable beams(cal.lidar);
  struct Case {
    double chainage_m;
    PipeAxisPart accepted;
    Eigen::Vector3d world_axis;
  };
  const double arc_end = 27.0 + 0.5 * M_PI * 3.0;
  for (const Case& c : {Case{25.5, PipeAxisPart::kBehind, Eigen::Vector3d::UnitX()},
                        Case{arc_end + 1.0, PipeAxisPart::kAhead, Eigen::Vector3d::UnitY()}}) {
    const Pose3 pose = PoseOnFloor(g.path.Floor(c.chainage_m, 0.0), cal.wheel_radius_m);
    const LidarScan scan = SweepFrom(g, cal, 6, pose);
    EXPECT_FALSE(FitPipeAxis(scan, beams, cal).axis) << "whole sweep at " << c.chainage_m << " m";
    const PipeAxisFitResult fit = FitPipeAxis(scan, beams, cal, {}, c.accepted);
    ASSERT_TRUE(fit.axis) << c.chainage_m << " m: " << fit.refused;
    const Eigen::Vector3d true_axis = pose.world_q_body.conjugate() * c.world_axis;
    EXPECT_LT(std::acos(std::min(1.0, fit.axis->body_axis.dot(true_axis))), 2e-3) << c.chainage_m;
  }
}

}  // namespace
}  // namespace pipeslam
