#include "sensors/noise_presets.h"

#include <cmath>

namespace pipeslam {

const std::vector<std::string>& NoisePresetNames() {
  static const std::vector<std::string> names = {"datasheet", "paper", "stress"};
  return names;
}

std::optional<NoisePreset> ParseNoisePreset(const std::string& name) {
  if (name == "datasheet") return NoisePreset::kDatasheet;
  if (name == "paper") return NoisePreset::kPaper;
  if (name == "stress") return NoisePreset::kStress;
  return std::nullopt;
}

const char* NoisePresetName(NoisePreset preset) {
  switch (preset) {
    case NoisePreset::kDatasheet: return "datasheet";
    case NoisePreset::kPaper: return "paper";
    case NoisePreset::kStress: return "stress";
  }
  return "datasheet";
}

void ApplyNoisePreset(NoisePreset preset, SensorSettings& sensors, SlipSettings& slip) {
  // Every preset starts from the datasheet defaults of sensor_settings.h.
  sensors = SensorSettings{};
  slip = SlipSettings{};
  ImuSettings& imu = sensors.imu;
  switch (preset) {
    case NoisePreset::kDatasheet:
      break;
    case NoisePreset::kPaper: {
      // Gazebo's per-sample standard deviations turned into densities at our rate.
      const double sqrt_dt = std::sqrt(1.0 / imu.rate_hz);
      imu.gyro_noise_density = 2e-4 * sqrt_dt;
      imu.accel_noise_density = 1.7e-2 * sqrt_dt;
      imu.bias_model = BiasModel::kConstant;
      imu.gyro_turn_on_bias_sigma = 7.5e-6;
      imu.accel_turn_on_bias_sigma = 0.1;
      imu.reports_orientation = true;
      imu.orientation_sigma_rad = 0.0;
      imu.gyro_lsb_rad_s = 0.0;  // Gazebo publishes doubles
      imu.accel_lsb_m_s2 = 0.0;
      sensors.encoder.wheel_radius_tolerance = 0.0;
      slip.straight_events_per_km = 0.0;
      break;
    }
    case NoisePreset::kStress:
      imu.bias_model = BiasModel::kRandomWalk;
      break;
  }
}

}  // namespace pipeslam
