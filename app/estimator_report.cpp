#include "estimator_report.h"

#include <algorithm>

namespace pipeslam {

nlohmann::json EstimatorStatsJson(const EstimatorStats& stats) {
  std::vector<double> ms = stats.window_solve_ms;
  std::sort(ms.begin(), ms.end());
  const auto pct = [&](double p) {
    return ms.empty() ? 0.0 : ms[std::min(ms.size() - 1, static_cast<std::size_t>(p * ms.size()))];
  };
  nlohmann::json scale = nlohmann::json::object();
  for (const auto& [id, k] : stats.odometry_scale_error) scale[RobotName(id)] = k;
  return {{"keyframes", stats.keyframes},
          {"odometry_scale_error", scale},
          {"window_solves", stats.window_solves},
          {"failed_solves", stats.failed_solves},
          {"degenerate_solves", stats.degenerate_solves},
          {"range_factors", stats.range_factors},
          {"ranges_gated", stats.ranges_gated},
          {"ranges_inconsistent", stats.ranges_inconsistent},
          {"marginalisation_fallbacks", stats.marginalisation_fallbacks},
          {"gps_factors", stats.gps_factors},
          {"gps_fixes_dropped", stats.gps_fixes_dropped},
          {"gate_recoveries", stats.gate_recoveries},
          {"attitude_factors", stats.attitude_factors},
          {"wall",
           {{"sweeps", stats.axis_sweeps}, {"refused", stats.axis_refused},
            {"axis_factors", stats.axis_factors}, {"straights", stats.axis_straights},
            {"follower_line_factors", stats.line_factors}, {"refusals", stats.axis_refusals}}},
          {"standstill_links", stats.standstill_links},
          {"standstill_rotation_rms_rad", stats.standstill_rotation_rms_rad},
          {"window_solve_ms",
           {{"median", pct(0.5)}, {"p99", pct(0.99)}, {"max", ms.empty() ? 0.0 : ms.back()}}},
          {"full_smoothings", stats.full_smoothings},
          {"full_smoothing_s", stats.full_smoothing_s},
          {"final_smoothing_s", stats.final_smoothing_s},
          {"final_smoothing",
           {{"iterations", stats.final_smoothing.iterations},
            {"preprocessor_s", stats.final_smoothing.preprocessor_s},
            {"residual_s", stats.final_smoothing.residual_s},
            {"jacobian_s", stats.final_smoothing.jacobian_s},
            {"linear_solver_s", stats.final_smoothing.linear_solver_s}}},
          {"problems", stats.problems},
          {"measurements_refused", stats.refused.count},
          {"refusals", stats.refused.first}};
}

}  // namespace pipeslam
