// Named noise conditions for a mission. A world picks one with `noise: NAME` (default
// `datasheet`); its `sensors:` and `slip:` keys then override single figures. The estimator's
// noise model is derived from the same settings (mission/estimator_settings.h), so a preset moves
// the simulator and the estimator together. Each preset is derived from its source below and
// is never tuned to make a result come out.
//
// datasheet (default): the devices' datasheets over hours of running.
//   IMU ADIS16448: white noise as now (EuRoC's Kalibr densities, within 12 % of the datasheet's
//   ARW); the in-run bias is a first-order Gauss-Markov process whose steady-state sigma is the
//   datasheet's in-run bias stability (gyro 14.5 deg/h = 7.03e-5 rad/s, accelerometer 0.25 mg)
//   with the correlation times of the RotorS / UUV Simulator ADIS16448 model (gyro 1000 s,
//   accelerometer 300 s); turn-on bias 1e-3 rad/s and 1e-2 m/s^2 (assumption). Encoders,
//   wheel-radius tolerance, slip, ultrasonic, GPS, link and LiDAR as in sensor_settings.h.
// paper: the paper's Gazebo conditions (section 3: "some Gaussian noise" on the sensors, wheel
//   slip at turns and walls). Gazebo's IMU plugin (libgazebo_ros_imu_sensor) reports the link's
//   true orientation and adds Gaussian noise to the rates; the noise figures are Gazebo's
//   documented IMU example, per sample at the update rate: gyro 2e-4 rad/s, accelerometer
//   1.7e-2 m/s^2 (as densities at 200 Hz: 1.41e-5 rad/s/sqrt(Hz), 1.20e-3 m/s^2/sqrt(Hz)),
//   a constant bias of 7.5e-6 rad/s and 0.1 m/s^2 (its bias_mean), no in-run bias motion.
//   Gazebo's wheels are their nominal size (no radius tolerance); slip only on bends (no slip
//   events on straights); encoder, ultrasonic, GPS, link and LiDAR noise as datasheet.
// stress: the bias as an unbounded random walk with EuRoC's Kalibr densities (gyro 1.94e-5
//   rad/s^2/sqrt(Hz), accelerometer 3e-3 m/s^3/sqrt(Hz)). Kalibr fits these on sequences of
//   minutes; over a 7.7 h mission they drive the gyro bias to hundreds of deg/h.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "sensors/sensor_settings.h"

namespace pipeslam {

enum class NoisePreset { kDatasheet, kPaper, kStress };

const std::vector<std::string>& NoisePresetNames();  // datasheet, paper, stress
std::optional<NoisePreset> ParseNoisePreset(const std::string& name);
const char* NoisePresetName(NoisePreset preset);

// The preset's figures, replacing those in sensors and slip.
void ApplyNoisePreset(NoisePreset preset, SensorSettings& sensors, SlipSettings& slip);

}  // namespace pipeslam
