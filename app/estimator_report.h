// The factor-graph estimator's statistics as report.json and the benchmark write them.
#pragma once

#include <nlohmann/json.hpp>

#include "estimation/cooperative_estimator.h"

namespace pipeslam {

nlohmann::json EstimatorStatsJson(const EstimatorStats& stats);
// The online window's NEES for one robot against its truth (report.json's "online_nees").
nlohmann::json NeesJson(const std::vector<EstimatorStats::CovarianceSample>& samples, RobotId robot,
                        const std::vector<StampedPose>& truth);

}  // namespace pipeslam
