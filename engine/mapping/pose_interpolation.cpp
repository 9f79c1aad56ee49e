#include "mapping/pose_interpolation.h"

#include <algorithm>
#include <stdexcept>

namespace pipeslam {

Pose3 InterpolatePose(const std::vector<StampedPose>& trajectory, double stamp_s) {
  if (trajectory.empty()) throw std::invalid_argument("cannot interpolate an empty trajectory");
  const auto it = std::lower_bound(trajectory.begin(), trajectory.end(), stamp_s,
                                   [](const StampedPose& p, double t) { return p.stamp_s < t; });
  if (it == trajectory.begin()) return trajectory.front().pose;
  if (it == trajectory.end()) return trajectory.back().pose;
  const StampedPose& a = *(it - 1);
  const StampedPose& b = *it;
  const double span = b.stamp_s - a.stamp_s;
  const double u = span > 0.0 ? (stamp_s - a.stamp_s) / span : 1.0;
  Pose3 p;
  p.world_p_body = (1.0 - u) * a.pose.world_p_body + u * b.pose.world_p_body;
  p.world_q_body = a.pose.world_q_body.slerp(u, b.pose.world_q_body);
  return p;
}

}  // namespace pipeslam
