#include "estimator_report.h"

#include <algorithm>
#include <cmath>

namespace pipeslam {

nlohmann::json TrajectoryErrorJson(const std::vector<StampedPose>& truth,
                                   const std::vector<StampedPose>& estimate) {
  nlohmann::json j;
  try {
    // The truth is thinned (TruthThinner): the reference is it at the estimate's own stamps.
    const std::vector<StampedPose> reference = TruthAtStamps(truth, estimate);
    const ApeResult ape = ComputeApe(reference, estimate, Alignment::kNone);
    j["ape"] = StatisticsJson(ape.stats);
    j["rpe"] = StatisticsJson(ComputeRpe(reference, estimate, 1.0).stats);
    j["rpe"]["delta_m"] = 1.0;
  } catch (const std::invalid_argument& e) {
    j["error"] = e.what();
  }
  return j;
}

namespace {

SolveTimes Percentiles(std::vector<double> ms) {
  if (ms.empty()) return {};
  std::sort(ms.begin(), ms.end());
  const auto pct = [&](double p) {
    return ms[std::min(ms.size() - 1, static_cast<std::size_t>(p * ms.size()))];
  };
  return {pct(0.5), pct(0.99), ms.back()};
}

nlohmann::json ToJson(const SolveTimes& t) {
  return {{"median", t.median}, {"p99", t.p99}, {"max", t.max}};
}

}  // namespace

SolveTimes WindowSolveTimes(const EstimatorStats& stats) {
  return Percentiles(stats.window_solve_ms);
}
SolveTimes WindowSolveCpuTimes(const EstimatorStats& stats) {
  return Percentiles(stats.window_solve_cpu_ms);
}

nlohmann::json EstimatorStatsJson(const EstimatorStats& stats) {
  nlohmann::json scale = nlohmann::json::object();
  for (const auto& [id, k] : stats.odometry_scale_error) scale[RobotName(id)] = k;
  nlohmann::json turn_on = nlohmann::json::object();
  for (const auto& [id, b] : stats.turn_on_bias) {
    turn_on[RobotName(id)] = {{"gyro_rad_s", {b[0], b[1], b[2]}},
                              {"accel_m_s2", {b[3], b[4], b[5]}}};
  }
  return {{"keyframes", stats.keyframes},
          {"odometry_scale_error", scale},
          {"turn_on_bias", turn_on},
          {"window_solves", stats.window_solves},
          {"failed_solves", stats.failed_solves},
          {"degenerate_solves", stats.degenerate_solves},
          {"range_factors", stats.range_factors},
          {"range_factors_between_keyframes", stats.range_factors_between_keyframes},
          {"ranges_reference_moving", stats.ranges_reference_moving},
          {"ranges_gated", stats.ranges_gated},
          {"ranges_inconsistent", stats.ranges_inconsistent},
          {"marginalisation_fallbacks", stats.marginalisation_fallbacks},
          {"window_factors_dropped", stats.window_factors_dropped},
          {"gps_factors", stats.gps_factors},
          {"gps_fixes_dropped", stats.gps_fixes_dropped},
          {"gate_recoveries", stats.gate_recoveries},
          {"attitude_factors", stats.attitude_factors},
          {"wall",
           {{"sweeps", stats.axis_sweeps},
            {"refused", stats.axis_refused},
            {"axis_factors", stats.axis_factors},
            {"axis_factors_from_half_sweeps", stats.axis_half_sweeps},
            {"longest_gap_m", stats.axis_longest_gap_m},
            {"straights", stats.axis_straights},
            {"follower_line_factors", stats.line_factors},
            {"refusals", stats.axis_refusals}}},
          {"standstill_links", stats.standstill_links},
          {"standstill_rotation_rms_rad", stats.standstill_rotation_rms_rad},
          {"window_solve_ms", ToJson(WindowSolveTimes(stats))},
          {"window_solve_cpu_ms", ToJson(WindowSolveCpuTimes(stats))},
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

double EffectiveSamples(const std::vector<double>& z) {
  const std::size_t n = z.size();
  if (n == 0) return 0.0;
  double c0 = 0.0;
  for (double v : z) c0 += v * v;
  if (!(c0 > 0.0)) return static_cast<double>(n);
  // About zero, not the series' own mean: a consistent estimator's errors have mean zero,
  // and an offset held over the whole run is exactly the correlation to count.
  double tau = 1.0;
  for (std::size_t k = 1; k < n; ++k) {
    double ck = 0.0;
    for (std::size_t t = 0; t + k < n; ++t) ck += z[t] * z[t + k];
    const double rho = ck / c0;
    if (!(rho > 0.0)) break;
    tau += 2.0 * rho;
  }
  return std::clamp(static_cast<double>(n) / tau, 1.0, static_cast<double>(n));
}

// The online window's normalised estimation error squared, position only: e^T P^-1 e / 3 at
// each sampled keyframe (1 for a consistent estimator), against the truth at its stamp.
NeesSummary OnlineNees(const std::vector<EstimatorStats::CovarianceSample>& samples, RobotId robot,
                       const std::vector<StampedPose>& truth) {
  std::vector<double> values;
  std::vector<double> normalised[3];
  Eigen::Vector3d axis_sum = Eigen::Vector3d::Zero(), error_sq = Eigen::Vector3d::Zero(),
                  variance = Eigen::Vector3d::Zero();
  for (const auto& s : samples) {
    if (s.robot != robot) continue;
    const std::optional<Pose3> at = TruthAt(truth, s.estimate.stamp_s);
    if (!at) continue;
    const Eigen::Vector3d e = s.estimate.pose.world_p_body - at->world_p_body;
    const Eigen::LDLT<Eigen::Matrix3d> ldlt(s.position_covariance);
    if (ldlt.info() != Eigen::Success) continue;
    values.push_back(e.dot(ldlt.solve(e)) / 3.0);
    // Per direction of the robot's body (along, across, up): which one is overconfident.
    const Eigen::Matrix3d R = s.estimate.pose.world_q_body.toRotationMatrix();
    const Eigen::Vector3d e_body = R.transpose() * e;
    const Eigen::Matrix3d P_body = R.transpose() * s.position_covariance * R;
    for (int i = 0; i < 3; ++i) {
      axis_sum[i] += e_body[i] * e_body[i] / P_body(i, i);
      normalised[i].push_back(e_body[i] / std::sqrt(P_body(i, i)));
      error_sq[i] += e_body[i] * e_body[i];
      variance[i] += P_body(i, i);
    }
  }
  NeesSummary out;
  if (values.empty()) return out;
  std::sort(values.begin(), values.end());
  double sum = 0.0;
  for (double v : values) sum += v;
  out.samples = values.size();
  out.mean = sum / values.size();
  out.median = values[values.size() / 2];
  NeesSummary::Direction* directions[] = {&out.along, &out.across, &out.up};
  const double n = static_cast<double>(values.size());
  for (int i = 0; i < 3; ++i) {
    *directions[i] = {axis_sum[i] / n, std::sqrt(error_sq[i] / n), std::sqrt(variance[i] / n)};
    out.effective_samples += EffectiveSamples(normalised[i]) / 3.0;
  }
  return out;
}

}  // namespace pipeslam
