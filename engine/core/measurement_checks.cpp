#include "core/measurement_checks.h"

#include <cmath>
#include <cstdio>

namespace pipeslam {
namespace {

template <typename V>
bool Finite(const V& v) {
  return v.allFinite();
}

bool Stamp(double t) { return std::isfinite(t) && t >= 0.0 && t < 1e9; }

}  // namespace

std::optional<std::string> InvalidImu(const ImuSample& s, const MeasurementLimits& limits) {
  if (!Stamp(s.stamp_s)) return "stamp is not a time";
  if (!Finite(s.gyro_rad_s)) return "gyro is not finite";
  if (!Finite(s.accel_m_s2)) return "accelerometer is not finite";
  if (s.gyro_rad_s.cast<double>().norm() > limits.gyro_rad_s) return "gyro beyond 100 rad/s";
  if (s.accel_m_s2.cast<double>().norm() > limits.accel_m_s2) return "accelerometer beyond 2000 m/s^2";
  if (s.has_orientation) {
    const Eigen::Vector4f q = s.world_q_body.coeffs();
    if (!Finite(q) || std::abs(q.norm() - 1.0f) > 1e-2f) return "orientation is not a unit quaternion";
  }
  return std::nullopt;
}

std::optional<std::string> InvalidTicks(const WheelTicks& t) {
  if (!Stamp(t.stamp_s)) return "stamp is not a time";
  return std::nullopt;
}

std::optional<std::string> InvalidRange(const RangeReading& r, const MeasurementLimits& limits) {
  if (!Stamp(r.stamp_s)) return "stamp is not a time";
  if (!std::isfinite(r.range_m) || r.range_m < 0.0f || r.range_m > limits.range_m) return "range is not a distance";
  if (!std::isfinite(r.pan_rad) || std::abs(r.pan_rad) > 10.0f) return "pan angle is not an angle";
  return std::nullopt;
}

std::optional<std::string> InvalidGps(const GpsFix& f, const MeasurementLimits& limits) {
  if (!Stamp(f.stamp_s)) return "stamp is not a time";
  if (!Finite(f.world_p_antenna) || f.world_p_antenna.norm() > limits.position_m) return "position is not finite or absurdly far";
  for (const float s : {f.sigma_horizontal_m, f.sigma_vertical_m}) {
    if (!std::isfinite(s) || s <= 0.0f || s > limits.sigma_m) return "sigma is not a positive distance";
  }
  return std::nullopt;
}

std::optional<std::string> InvalidLidar(const LidarScan& s) {
  if (!Stamp(s.stamp_s)) return "stamp is not a time";
  if (!std::isfinite(s.column_period_s) || s.column_period_s < 0.0 || s.column_period_s > 1.0) return "column period is not a time";
  if (s.channels <= 0 || s.columns <= 0 || s.channels > 1024 || s.columns > 100000 ||
      static_cast<std::size_t>(s.channels) * static_cast<std::size_t>(s.columns) != s.range_2mm.size()) {
    return "channels x columns is not the number of ranges";
  }
  return std::nullopt;
}

std::optional<std::string> InvalidBroadcast(const BroadcastMessage& m, const MeasurementLimits& limits) {
  if (!Stamp(m.sent_s) || !Stamp(m.received_s)) return "stamp is not a time";
  if (static_cast<int>(m.from) >= kRobotCount) return "sender is not a robot";
  if (!Finite(m.pose.world_p_body) || m.pose.world_p_body.norm() > limits.position_m) return "pose is not finite";
  const Eigen::Vector4d q = m.pose.world_q_body.coeffs();
  if (!Finite(q) || std::abs(q.norm() - 1.0) > 1e-2) return "pose's rotation is not a unit quaternion";
  if (!std::isfinite(m.range_m)) return "relayed range is not finite";
  return std::nullopt;
}

bool RefusedMeasurements::Refuse(const std::optional<std::string>& why, const char* what, double stamp_s) {
  if (!why) return false;
  ++count;
  if (first.size() < 5) {
    char stamp[48];
    std::snprintf(stamp, sizeof(stamp), "%.3f", stamp_s);
    first.push_back(std::string(what) + " at t = " + stamp + " s refused: " + *why);
  }
  return true;
}

}  // namespace pipeslam
