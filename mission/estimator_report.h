// The factor-graph estimator's statistics as report.json and the benchmark write them.
#pragma once

#include <nlohmann/json.hpp>
#include <vector>

#include "estimation/cooperative_estimator.h"
#include "eval/trajectory_metrics.h"
#include "report_sections.h"

namespace pipeslam {

// An estimate against its truth, as report.json's "methods" hold it: APE (no alignment) and RPE
// over 1 m, or "error" when the two cannot be compared (no common stamps).
nlohmann::json TrajectoryErrorJson(const std::vector<StampedPose>& truth,
                                   const std::vector<StampedPose>& estimate);
nlohmann::json EstimatorStatsJson(const EstimatorStats& stats);
// The online window's solve time per keyframe, ms; 0 without solves: its wall time
// ("window_solve_ms") and the estimator thread's CPU time in it ("window_solve_cpu_ms"). With
// the two missions, the LiDAR-only peer and the maps' threads on two cores, a solve's wall time
// also holds the time other threads held its core.
struct SolveTimes {
  double median = 0.0, p99 = 0.0, max = 0.0;
};
SolveTimes WindowSolveTimes(const EstimatorStats& stats);
SolveTimes WindowSolveCpuTimes(const EstimatorStats& stats);
// The online window's NEES for one robot against its truth (report.json's "online_nees").
NeesSummary OnlineNees(const std::vector<EstimatorStats::CovarianceSample>& samples, RobotId robot,
                       const std::vector<StampedPose>& truth);

// How many independent draws a series of normalised errors (each e / sigma) is worth: n over
// the integrated autocorrelation 1 + 2 sum rho_k, the sum taken while rho_k stays positive
// (Geyer's initial positive sequence, by single lags). In [1, n]; 0 for an empty series. A
// heading error a straight keeps for 2 km is one draw, however many keyframes sample it.
double EffectiveSamples(const std::vector<double>& normalised);

}  // namespace pipeslam
