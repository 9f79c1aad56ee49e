// Feeds the mapped robot's sweeps to a MapBuilder during the mission, with the pose the
// estimator gives live: the estimate is sampled at every wheel tick (50 Hz) and each sweep's
// columns are placed by interpolating those samples, which removes the sweep's motion skew.
// It also integrates the robot's gyro alone and hands each sweep its gyro attitude, the
// rotation guess an IMU gives a LiDAR odometry (LIO-SAM, FAST-LIO2 use it the same way).
#pragma once

#include <Eigen/Geometry>
#include <deque>
#include <optional>
#include <utility>

#include "core/measurement_sink.h"
#include "core/pose_provider.h"
#include "mapping/map_builder.h"

namespace pipeslam {

class OnlineMapFeed final : public MeasurementSink {
 public:
  // Add it to the tee after the estimator, so the estimate includes the same measurement.
  OnlineMapFeed(RobotId robot, const PoseProvider& poses, MapBuilder& map)
      : robot_(robot), poses_(poses), map_(map) {}

  void OnWheelTicks(RobotId robot, const WheelTicks& ticks) override;
  void OnLidar(const LidarScan& scan) override;
  void OnImu(RobotId robot, const ImuSample& sample) override;
  void OnRange(const RangeReading&) override {}
  void OnGps(RobotId, const GpsFix&) override {}
  void OnBroadcast(RobotId, const BroadcastMessage&) override {}
  void OnStage(const StageEvent&) override {}

 private:
  RobotId robot_;
  const PoseProvider& poses_;
  MapBuilder& map_;
  std::deque<StampedPose> history_;  // the last few seconds of estimates
  std::optional<ImuSample> last_imu_;
  Eigen::Quaterniond gyro_attitude_ = Eigen::Quaterniond::Identity();
  std::deque<std::pair<double, Eigen::Quaterniond>> attitudes_;
};

}  // namespace pipeslam
