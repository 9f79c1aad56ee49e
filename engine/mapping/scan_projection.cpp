#include "mapping/scan_projection.h"

#include <optional>
#include <stdexcept>
#include <string>

namespace pipeslam {
namespace {

void CheckLayout(const LidarScan& scan, const LidarIntrinsics& lidar) {
  if (scan.channels != lidar.channels || scan.columns != lidar.columns ||
      scan.range_2mm.size() != static_cast<std::size_t>(scan.channels) * scan.columns) {
    throw std::invalid_argument("LiDAR scan at " + std::to_string(scan.stamp_s) + " s has " +
                                std::to_string(scan.channels) + "x" + std::to_string(scan.columns) +
                                " beams, the calibration " + std::to_string(lidar.channels) + "x" +
                                std::to_string(lidar.columns));
  }
}

}  // namespace

ProjectedScan ProjectScan(const LidarScan& scan, const RobotCalibration& calibration,
                          const std::function<Pose3(double)>& body_pose_at, double max_range_m,
                          const LidarBeamTable* beams) {
  CheckLayout(scan, calibration.lidar);
  ProjectedScan out;
  out.points.reserve(scan.range_2mm.size());
  std::optional<LidarBeamTable> own;
  if (!beams) beams = &own.emplace(calibration.lidar);
  const Pose3 mid = body_pose_at(scan.stamp_s + 0.5 * scan.columns * scan.column_period_s);
  out.origin = mid.ToWorld(calibration.body_p_lidar);
  for (int c = 0; c < scan.columns; ++c) {
    const Pose3 pose = body_pose_at(scan.stamp_s + c * scan.column_period_s);
    const Eigen::Matrix3d R = pose.world_q_body.toRotationMatrix();
    const Eigen::Vector3d o = pose.ToWorld(calibration.body_p_lidar);
    for (int ch = 0; ch < scan.channels; ++ch) {
      const std::uint16_t raw = scan.range_2mm[static_cast<std::size_t>(ch) * scan.columns + c];
      if (raw == 0) continue;
      const double r = raw * 0.002;
      if (max_range_m > 0.0 && r > max_range_m) continue;
      out.points.push_back((o + R * (r * beams->At(ch, c))).cast<float>());
    }
  }
  return out;
}

std::vector<Eigen::Vector3f> ScanInSensorFrame(const LidarScan& scan,
                                               const RobotCalibration& calibration,
                                               double max_range_m,
                                               const LidarBeamTable* beams) {
  CheckLayout(scan, calibration.lidar);
  std::optional<LidarBeamTable> own;
  if (!beams) beams = &own.emplace(calibration.lidar);
  std::vector<Eigen::Vector3f> out;
  out.reserve(scan.range_2mm.size());
  for (int c = 0; c < scan.columns; ++c) {
    for (int ch = 0; ch < scan.channels; ++ch) {
      const std::uint16_t raw = scan.range_2mm[static_cast<std::size_t>(ch) * scan.columns + c];
      if (raw == 0) continue;
      const double r = raw * 0.002;
      if (max_range_m > 0.0 && r > max_range_m) continue;
      out.push_back((r * beams->At(ch, c)).cast<float>());
    }
  }
  return out;
}

}  // namespace pipeslam
