// The pose at any time from a stamped trajectory: linear in position, slerp in rotation,
// clamped to the first and last pose outside the trajectory's time span.
#pragma once

#include <vector>

#include "core/types.h"

namespace pipeslam {

// trajectory sorted by stamp, not empty.
Pose3 InterpolatePose(const std::vector<StampedPose>& trajectory, double stamp_s);

}  // namespace pipeslam
