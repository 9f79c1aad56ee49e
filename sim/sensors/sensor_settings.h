// Sensor noise and rates. Every default names the device it was taken from; where the
// datasheet gives no figure the value is marked as our assumption. A world file may override
// any of them under `sensors:` / `slip:`.
#pragma once

namespace pipeslam {

// How an IMU's in-run bias moves (see noise_presets.h for which preset uses which).
enum class BiasModel {
  kGaussMarkov,  // first-order Gauss-Markov: bounded, steady-state sigma = the instability
  kRandomWalk,   // unbounded random walk (Kalibr's model, fitted on minutes of data)
  kConstant,     // the turn-on bias only (Gazebo's IMU sensor)
};

// Analog Devices ADIS16448. White noise as calibrated for the EuRoC MAV dataset (Kalibr imu0
// config; the datasheet's ARW, 0.66 deg/sqrt(h) = 1.92e-4 rad/s/sqrt(Hz), is within 12 %).
// The defaults are the `datasheet` preset.
struct ImuSettings {
  double rate_hz = 200.0;
  double gyro_noise_density = 1.6968e-4;   // rad/s/sqrt(Hz)
  double accel_noise_density = 2.0e-3;     // m/s^2/sqrt(Hz)
  BiasModel bias_model = BiasModel::kGaussMarkov;
  // Gauss-Markov: the datasheet's in-run bias stability (gyro 14.5 deg/h, accelerometer
  // 0.25 mg) as the steady-state sigma; the correlation times are those of the RotorS / UUV
  // Simulator ADIS16448 model (the datasheet gives none).
  double gyro_bias_instability = 7.0297e-5;    // rad/s (14.5 deg/h)
  double accel_bias_instability = 2.4517e-3;   // m/s^2 (0.25 mg)
  double gyro_bias_correlation_time_s = 1000.0;
  double accel_bias_correlation_time_s = 300.0;
  // Random walk (the `stress` preset): EuRoC's Kalibr densities.
  double gyro_random_walk = 1.9393e-5;     // rad/s^2/sqrt(Hz)
  double accel_random_walk = 3.0e-3;       // m/s^3/sqrt(Hz)
  double gyro_turn_on_bias_sigma = 1e-3;   // rad/s (assumption, the Kalibr file's init sigma)
  double accel_turn_on_bias_sigma = 1e-2;  // m/s^2 (assumption)
  // The output registers' resolution (16 bits, two's complement): gyro 25 LSB per deg/s,
  // accelerometer 1200 LSB per g (the datasheet's sensitivities; Analog Devices' ADIS16448
  // drivers scale by 0.04 deg/s and 0.833 mg). 0 = a continuous output (Gazebo's, `paper`).
  double gyro_lsb_rad_s = 0.04 * 3.14159265358979323846 / 180.0;  // 6.98e-4
  double accel_lsb_m_s2 = 9.80665 / 1200.0;                       // 8.17e-3
  // Gazebo's IMU plugin reports the link's true orientation beside the rates (`paper`).
  bool reports_orientation = false;
  double orientation_sigma_rad = 0.0;      // noise added to that orientation, per axis
};

// Maxon ENC 16 EASY class optical encoder (1024 CPT, x4 quadrature) on each wheel shaft.
struct WheelEncoderSettings {
  double rate_hz = 50.0;
  double travel_noise_ratio = 0.002;       // per-sample tyre compliance, 1 sigma (assumption)
  double wheel_radius_tolerance = 0.002;   // true radius = nominal * (1 + N(0, tol)) per wheel
};

// Wheel slip: the wheel turns, the robot does not move as far (encoders over-report travel).
// The paper simulates slip "at corners and walls" without figures; these are our assumptions.
struct SlipSettings {
  double bend_slip_mean = 0.03;            // slip ratio while on a bend, outer wheel
  double bend_slip_sigma = 0.01;
  double straight_events_per_km = 20.0;    // random slip events on straights
  double straight_event_duration_s = 0.6;
  double straight_event_max_ratio = 0.25;  // ratio uniform in [0.05, max]
};

// MaxBotix HRLV-MaxSonar-EZ class: 0.30-5.00 m, 1 mm resolution, 10 Hz; datasheet: affected
// readings are typically off by less than 5 mm, taken here as 1 sigma.
struct UltrasonicSettings {
  double rate_hz = 10.0;
  double min_range_m = 0.30;
  double max_range_m = 5.0;
  double sigma_m = 0.005;
  double cone_half_angle_deg = 10.0;       // assumption (narrow beam)
  double outlier_probability = 0.01;       // echo from elsewhere (assumption)
  double dropout_probability = 0.02;       // no echo (assumption)
  double pan_rate_rad_s = 3.0;             // pan servo slew limit (assumption)
};

// u-blox ZED-F9P RTK: 0.01 m + 1 ppm CEP horizontal; sigma = CEP / 1.1774.
struct GpsSettings {
  double rate_hz = 1.0;
  double sigma_horizontal_m = 0.0085;
  double sigma_vertical_m = 0.015;         // assumption: vertical ~1.7x horizontal
  double reception_radius_m = 2.5;         // fixes only within this distance of an opening
};

// Broadcast link between the robots (ESP-NOW/Wi-Fi class; figures are our assumptions).
struct BroadcastSettings {
  double pose_rate_hz = 10.0;
  double latency_min_s = 0.010;
  double latency_mean_extra_s = 0.015;     // exponential part
  double loss_probability = 0.05;
};

// Velodyne VLP-16: 16 channels over +-15 deg (2 deg apart), 0.2 deg azimuth at 10 Hz
// (1800 columns), range accuracy +-3 cm typical (taken as 1 sigma), up to 100 m,
// distances reported in 2 mm units.
struct LidarSettings {
  bool enabled = true;
  int channels = 16;
  double fov_low_deg = -15.0;
  double fov_high_deg = 15.0;
  int columns = 1800;
  double sweep_period_s = 0.1;
  double sigma_m = 0.03;
  double min_range_m = 0.3;                // assumption: nearer returns are dropped
  double max_range_m = 100.0;
  double frame_spacing_m = 0.5;            // one sweep per this much Leader travel
};

// The operator's survey of each robot's start pose at the entry opening (total-station class;
// figures are our assumption). The simulator draws each robot's surveyed start from these,
// independently per robot, and the estimator's start prior states the same figures.
struct SurveySettings {
  double position_sigma_m = 0.01;          // per axis
  double rotation_sigma_rad = 0.002;       // per axis (roll, pitch, yaw)
};

struct SensorSettings {
  ImuSettings imu;
  WheelEncoderSettings encoder;
  UltrasonicSettings ultrasonic;
  GpsSettings gps;
  BroadcastSettings broadcast;
  LidarSettings lidar;
  SurveySettings survey;
};

}  // namespace pipeslam
