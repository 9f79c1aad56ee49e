// The engine's first estimator: independent wheel + gyro dead reckoning for each robot, fed
// through the MeasurementSink and read through the PoseProvider. It ignores ranges, GPS,
// LiDAR and broadcasts (the factor-graph estimator uses them). Its trajectory is kept at every
// encoder sample, so it can be written as TUM and compared.
#pragma once

#include <map>
#include <vector>

#include "core/measurement_checks.h"
#include "core/measurement_sink.h"
#include "core/pose_provider.h"
#include "core/robot_calibration.h"
#include "odometry/dead_reckoning.h"

namespace pipeslam {

class DeadReckoningEstimator final : public MeasurementSink, public PoseProvider {
 public:
  explicit DeadReckoningEstimator(const RobotCalibration& calibration) : calibration_(calibration) {}

  void AddRobot(RobotId robot, const StampedPose& initial);

  void OnImu(RobotId robot, const ImuSample& sample) override;
  void OnWheelTicks(RobotId robot, const WheelTicks& ticks) override;
  void OnRange(const RangeReading&) override {}
  void OnGps(RobotId, const GpsFix&) override {}
  void OnLidar(const LidarScan&) override {}
  void OnBroadcast(RobotId, const BroadcastMessage&) override {}
  void OnStage(const StageEvent&) override {}

  std::optional<StampedPose> Estimate(RobotId robot) const override;
  const std::vector<StampedPose>& Trajectory(RobotId robot) const;
  const RefusedMeasurements& Refused() const { return refused_; }

 private:
  RefusedMeasurements refused_;
  RobotCalibration calibration_;
  std::map<RobotId, DeadReckoning> robots_;
  std::map<RobotId, std::vector<StampedPose>> trajectories_;
};

}  // namespace pipeslam
