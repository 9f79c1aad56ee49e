#include "odometry/dead_reckoning_estimator.h"

#include <stdexcept>

namespace pipeslam {

void DeadReckoningEstimator::AddRobot(RobotId robot, const StampedPose& initial) {
  robots_.erase(robot);
  robots_.emplace(robot, DeadReckoning(calibration_, initial));
  trajectories_[robot] = {initial};
}

void DeadReckoningEstimator::OnImu(RobotId robot, const ImuSample& sample) {
  if (refused_.Refuse(InvalidImu(sample), "IMU sample", sample.stamp_s)) return;
  const auto it = robots_.find(robot);
  if (it != robots_.end()) it->second.AddImu(sample);
}

void DeadReckoningEstimator::OnWheelTicks(RobotId robot, const WheelTicks& ticks) {
  if (refused_.Refuse(InvalidTicks(ticks), "wheel ticks", ticks.stamp_s)) return;
  const auto it = robots_.find(robot);
  if (it == robots_.end()) return;
  it->second.AddWheelTicks(ticks);
  StampedPose p = it->second.Current();
  p.stamp_s = ticks.stamp_s;
  trajectories_[robot].push_back(p);
}

std::optional<StampedPose> DeadReckoningEstimator::Estimate(RobotId robot) const {
  const auto it = robots_.find(robot);
  if (it == robots_.end()) return std::nullopt;
  return it->second.Current();
}

const std::vector<StampedPose>& DeadReckoningEstimator::Trajectory(RobotId robot) const {
  const auto it = trajectories_.find(robot);
  if (it == trajectories_.end()) throw std::invalid_argument("no trajectory for robot");
  return it->second;
}

}  // namespace pipeslam
