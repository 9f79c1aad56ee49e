// Projects a LiDAR sweep into the world: each column with the body pose at its own firing
// time (pose_at), which undoes the skew of a sweep taken while the robot moves.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <vector>

#include "core/lidar_geometry.h"
#include "core/robot_calibration.h"
#include "core/types.h"

namespace pipeslam {

struct ProjectedScan {
  std::vector<Eigen::Vector3f> points;  // world frame
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  // sensor at mid-sweep, world frame
};

// Returns with max_range_m > 0 kept only within that range. beams: the calibration's beam
// table, if the caller keeps one (projecting many sweeps); built here otherwise.
ProjectedScan ProjectScan(const LidarScan& scan, const RobotCalibration& calibration,
                          const std::function<Pose3(double)>& body_pose_at, double max_range_m,
                          const LidarBeamTable* beams = nullptr);

// The sweep's points in the sensor frame at its start, no motion correction (for scan matching).
std::vector<Eigen::Vector3f> ScanInSensorFrame(const LidarScan& scan,
                                               const RobotCalibration& calibration,
                                               double max_range_m,
                                               const LidarBeamTable* beams = nullptr);

}  // namespace pipeslam
