// The pipe's axis as one LiDAR sweep sees it, in the robot's body frame: a cylinder fitted to
// the sweep's wall points (robust Gauss-Newton over axis direction, axis position across the
// axis, and radius). In a straight pipe a sweep observes the axis direction (2 dof) and the
// sensor's offset from the axis (2 dof); it cannot observe the position along the axis or the
// roll about it (Zhang, Kaess and Singh's degenerate directions), and the fit has no
// parameters for them: the axis point is the one nearest the body origin. A sweep that does
// not look like one straight cylinder (a bend, a junction, a room) is refused with the reason.
// Not modelled: the robot's motion during the 0.1 s sweep (3 cm along the axis, which the fit
// does not see), ovality and deposits (they show as residual).
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>

#include "core/robot_calibration.h"
#include "core/types.h"

namespace pipeslam {

struct PipeAxisFitSettings {
  int column_step = 6;            // every n-th column of the 1800 (300 per channel)
  double max_range_m = 6.0;       // beyond, a beam grazes the wall and a bend may be in view
  double range_sigma_m = 0.03;    // the VLP-16's range noise (its datasheet's +-3 cm)
  double huber_m = 0.06;          // 2 sigma of it
  double max_rms_m = 0.05;        // a fit whose inlier RMS is larger is not one straight pipe
  double min_inlier_share = 0.9;  // within 3 Huber widths of the cylinder
  int min_points = 200;
  double min_radius_m = 0.15, max_radius_m = 3.0;
  int iterations = 10;
  // The halves ahead of and behind the sensor, fitted alone, must agree this well (each half
  // sees its axis to about 1 mrad and 2 mm in a straight pipe).
  double max_half_angle_rad = 4e-3;
  double max_half_offset_m = 0.01;
};

struct PipeAxisObservation {
  Eigen::Vector3d body_axis = Eigen::Vector3d::UnitX();  // unit, pointing forward (x > 0)
  Eigen::Vector3d body_axis_point = Eigen::Vector3d::Zero();  // on the axis, nearest the origin
  double radius_m = 0.0;
  double rms_m = 0.0;
  int points = 0;
  // 1-sigma of the axis direction (rad) and of the axis point across the axis (m), from the
  // fit's information matrix.
  double direction_sigma_rad = 0.0;
  double offset_sigma_m = 0.0;
};

struct PipeAxisFitResult {
  std::optional<PipeAxisObservation> axis;
  std::string refused;  // why there is no axis
};

// Which of the sweep's wall points the fit takes: all within max_range_m, or only those ahead of
// (body x >= 0) or behind the body origin. Near a bend or a junction the whole sweep is not one
// straight pipe, but the half that looks back along the straight the robot is leaving, or ahead
// along the one it has entered, may still be. A half passes the same radius, rms and inlier
// tests as the whole sweep but not the ahead-behind agreement (its own pieces are too short to
// see their axes to a few mrad): whether the wall in it was straight is for the caller to know
// from the sweeps around it (cooperative_estimator.cpp). A half sees the axis's yaw without bias
// but its pitch tilted by the range noise, some 0.7 mrad, up ahead and down behind (the two
// cancel in a whole sweep): the estimator takes a half's yaw only.
enum class PipeAxisPart { kWhole, kAhead, kBehind };

// beams: the beam table of the scan's layout (core/lidar_geometry.h), built once by the caller.
PipeAxisFitResult FitPipeAxis(const LidarScan& scan, const LidarBeamTable& beams,
                              const RobotCalibration& robot,
                              const PipeAxisFitSettings& settings = {},
                              PipeAxisPart part = PipeAxisPart::kWhole);

}  // namespace pipeslam
