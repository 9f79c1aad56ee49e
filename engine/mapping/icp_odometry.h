// The LiDAR-only peer: scan-to-map point-to-plane ICP odometry on the Leader's sweeps, with
// the degeneracy analysis of Zhang, Kaess and Singh (ICRA 2016): the eigenvalues of the
// scan-matching problem's J^T J tell which directions the geometry constrains. In a straight
// pipe every normal is perpendicular to the axis, so the information along the axis vanishes
// and the position along the pipe is unobservable; this is the row that shows why pipeslam
// needs a second robot.
//
// The guess for each sweep is the previous position (no motion model: the simulator triggers
// sweeps by the Leader's odometer, so a constant-velocity guess would leak wheel odometry into
// the LiDAR-only method) turned by the gyro's rotation since the previous sweep, as the IMU
// gives it to LIO-SAM or FAST-LIO2.
#pragma once

#include <Eigen/Geometry>
#include <memory>
#include <vector>

#include "core/robot_calibration.h"
#include "core/types.h"

namespace pipeslam {

struct IcpSettings {
  double scan_voxel_m = 0.15;
  double map_voxel_m = 0.15;
  int map_scans = 10;             // the local map: the last registered sweeps
  int max_iterations = 20;
  // A degenerate sweep stops once an iteration lowers the mean squared residual by less than
  // this share of it.
  double relative_cost_change = 1e-3;
  double max_correspondence_m = 0.6;
  int normal_neighbours = 10;
  double max_range_m = 20.0;
};

struct IcpFrame {
  double stamp_s = 0.0;
  Pose3 pose;                     // body pose in the world
  int correspondences = 0;
  int iterations = 0;
  // Eigenvalues of the translation block of J^T J divided by the correspondences (the mean
  // n n^T: 0..1, sums to 1): the smallest, and the information along the body's x axis (the
  // pipe's axis when the robot drives along it). Small = degenerate.
  double translation_eigen_min = 0.0;
  double translation_eigen_max = 0.0;
  double information_along_body_x = 0.0;
  bool degenerate = false;        // translation_eigen_min below the threshold
};

class IcpOdometry {
 public:
  IcpOdometry(const RobotCalibration& calibration, const IcpSettings& settings,
              const StampedPose& initial);
  ~IcpOdometry();
  IcpOdometry(const IcpOdometry&) = delete;
  IcpOdometry& operator=(const IcpOdometry&) = delete;

  // rotation_since_last: the body's rotation from the previous sweep's start (gyro), if known.
  const IcpFrame& AddScan(const LidarScan& scan, const Eigen::Quaterniond* rotation_since_last = nullptr);
  const std::vector<IcpFrame>& Frames() const;
  std::vector<StampedPose> Trajectory() const;
  static constexpr double kDegenerateBelow = 0.02;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pipeslam
