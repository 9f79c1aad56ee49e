// The factor-graph estimator's statistics as report.json and the benchmark write them.
#pragma once

#include <nlohmann/json.hpp>

#include "estimation/cooperative_estimator.h"

namespace pipeslam {

nlohmann::json EstimatorStatsJson(const EstimatorStats& stats);

}  // namespace pipeslam
