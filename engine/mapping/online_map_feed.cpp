#include "mapping/online_map_feed.h"

#include <vector>

#include "mapping/pose_interpolation.h"

namespace pipeslam {

void OnlineMapFeed::OnWheelTicks(RobotId robot, const WheelTicks& ticks) {
  if (robot != robot_) return;
  const auto estimate = poses_.Estimate(robot_);
  if (!estimate) return;
  StampedPose p = *estimate;
  p.stamp_s = ticks.stamp_s;
  if (!history_.empty() && history_.back().stamp_s >= p.stamp_s) return;
  history_.push_back(p);
  while (history_.size() > 2 && history_.back().stamp_s - history_.front().stamp_s > 5.0) {
    history_.pop_front();
  }
}

void OnlineMapFeed::OnLidar(const LidarScan& scan) {
  if (history_.empty()) return;  // no estimate yet: nothing to place the sweep with
  const std::vector<StampedPose> window(history_.begin(), history_.end());
  map_.AddScan(scan, [&](double t) { return InterpolatePose(window, t); });
}

}  // namespace pipeslam
