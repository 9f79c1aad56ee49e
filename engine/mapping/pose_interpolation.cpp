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
  return InterpolateBetween(*(it - 1), *it, stamp_s);
}

}  // namespace pipeslam
