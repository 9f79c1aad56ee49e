// Nominal robot geometry and sensor mounting that the estimator is allowed to know (the
// robot's spec sheet). The simulator's true values may differ (manufacturing tolerance).
#pragma once

#include <Eigen/Core>
#include <cmath>

#include "core/lidar_geometry.h"

namespace pipeslam {

struct RobotCalibration {
  // Paper, section 3.1: body cylinder 150 mm diameter, 70 mm high; tyres 70 mm x 30 mm.
  double body_radius_m = 0.075;
  double body_height_m = 0.070;
  double wheel_radius_m = 0.035;
  double wheel_width_m = 0.030;
  double track_width_m = 0.120;        // wheel centre to wheel centre
  // Maxon ENC 16 EASY class encoder: 1024 counts/turn, x4 quadrature, on the wheel shaft.
  double ticks_per_wheel_rev = 4096.0;
  // Sensor mounting in the body frame (origin at the axle centre, z up).
  Eigen::Vector3d body_p_imu{0.0, 0.0, 0.02};
  Eigen::Vector3d body_p_pan_pivot{-0.065, 0.0, 0.03};  // Leader: ultrasonic pan head, at the back
  Eigen::Vector3d body_p_lidar{0.0, 0.0, 0.075};         // Leader: VLP-16 on top of the body
  Eigen::Vector3d body_p_gps{0.0, 0.0, 0.04};
  LidarIntrinsics lidar;  // the VLP-16's spec sheet

  // One encoder tick's travel at the nominal tyre radius.
  double MetresPerTick() const { return 2.0 * M_PI * wheel_radius_m / ticks_per_wheel_rev; }
};

}  // namespace pipeslam
