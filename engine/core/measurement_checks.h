// The engine's door: what a measurement must be before an estimator takes it. A sensor driver,
// a damaged recording or a fuzzer may hand over NaN, infinity or magnitudes no robot in a pipe
// can produce; one such value inside a factor graph makes Ceres abort. Each check returns why a
// measurement is refused, or nothing when it may pass. The bounds are far outside anything the
// sensors report (an ADIS16448 saturates at 17.5 rad/s and 18 g), so they refuse only garbage.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "core/types.h"

namespace pipeslam {

struct MeasurementLimits {
  double gyro_rad_s = 100.0;
  double accel_m_s2 = 2000.0;
  double range_m = 1000.0;
  double position_m = 1e7;   // 10 000 km from the mission's origin
  double sigma_m = 1e4;
};

std::optional<std::string> InvalidImu(const ImuSample& s, const MeasurementLimits& limits = {});
std::optional<std::string> InvalidTicks(const WheelTicks& t);
std::optional<std::string> InvalidRange(const RangeReading& r, const MeasurementLimits& limits = {});
std::optional<std::string> InvalidGps(const GpsFix& f, const MeasurementLimits& limits = {});
std::optional<std::string> InvalidLidar(const LidarScan& s);
std::optional<std::string> InvalidBroadcast(const BroadcastMessage& m, const MeasurementLimits& limits = {});

// Counts what was refused and keeps the first few reasons, for the run's report.
struct RefusedMeasurements {
  long count = 0;
  std::vector<std::string> first;
  // True when `why` is set (the measurement is refused); records it.
  bool Refuse(const std::optional<std::string>& why, const char* what, double stamp_s);
};

}  // namespace pipeslam
