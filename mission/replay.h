// Replays a recording into the engine's estimator, with no simulator involved: the initial
// poses come from the recording's metadata, every measurement from its records.
#pragma once

#include <filesystem>
#include <functional>
#include <map>
#include <vector>

#include "core/types.h"
#include "estimation/cooperative_estimator.h"

namespace pipeslam {

struct ReplayResult {
  std::map<RobotId, std::vector<StampedPose>> estimates;
  std::map<RobotId, std::vector<StampedPose>> truth;
  long records = 0;
  EstimatorStats estimator;        // factor graph; dead reckoning fills only `refused`
};

// The start pose each robot of a recording was given (its metadata's "initial_poses").
std::map<RobotId, StampedPose> RecordedInitialPoses(const std::filesystem::path& recording);

ReplayResult ReplayIntoDeadReckoning(const std::filesystem::path& recording);
// The same into the factor-graph estimator (default settings); estimates are the smoothed
// keyframe trajectories.
// adjust: changes the settings derived from the recorded world before the replay (ablations).
ReplayResult ReplayIntoFactorGraph(const std::filesystem::path& recording,
                                   const std::function<void(EstimatorSettings&)>& adjust = {});

}  // namespace pipeslam
