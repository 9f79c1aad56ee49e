// A differential-drive robot of the paper's size driving on the floor of a route (the pipe
// invert, or a room floor). The true state lives in route coordinates: chainage s, lateral arc
// length y on the floor from the invert, heading psi relative to the route. Wheels are driven
// at commanded speeds (acceleration-limited); wheel slip makes the ground travel shorter than
// the wheel's turning, which is what the encoders count.
//
// On a flat floor (a room) the robot moves freely, and may pass over the centre of a corner's
// arc, where route coordinates are singular: there the true state is the floor point and the
// heading in the world, integrated exactly, and (s, y, psi) follow from it by projection.
//
// Not modelled: sideways sliding on the pipe wall (the robots' lateral excursions stay small),
// the sag of a wide wheel base on a curved floor (3.5 mm at r = 0.5 m), suspension.
#pragma once

#include "core/robot_calibration.h"
#include "core/types.h"
#include "geometry/route_path.h"

namespace pipeslam {

struct RobotState {
  double s_m = 0.0;
  double lateral_m = 0.0;
  double heading_rad = 0.0;      // relative to the route tangent, left positive
  double wheel_left_rad = 0.0;   // wheel shaft angles (what the encoders measure)
  double wheel_right_rad = 0.0;
  double ground_travel_m = 0.0;  // true distance driven
};

class DiffDriveRobot {
 public:
  DiffDriveRobot(const RobotCalibration& nominal, double true_wheel_radius_left_m,
                 double true_wheel_radius_right_m, double max_accel_m_s2,
                 double max_yaw_accel_rad_s2, double start_s_m);

  void Command(double v_m_s, double omega_rad_s);
  // Advances by dt with slip ratios (0 = none) on the left and right wheel.
  void Step(const RoutePath& path, double dt, double slip_left, double slip_right);

  // Contact with the robot ahead (or the pipe's end): the body cannot pass this chainage; the
  // wheels keep turning if commanded, so the encoders count travel that did not happen.
  void LimitChainage(double s_max_m);
  // The same on a flat floor, where the robots need not be on the route: the body cannot come
  // nearer than min_distance_m to a point (the other robot's floor point).
  void KeepAwayFrom(const RoutePath& path, const Eigen::Vector3d& floor_point, double min_distance_m);
  Eigen::Vector3d FloorPoint(const RoutePath& path) const;

  const RobotState& State() const { return state_; }
  Pose3 TruePose(const RoutePath& path) const;
  bool Moving() const { return std::abs(v_left_) + std::abs(v_right_) > 1e-6; }
  const RobotCalibration& Nominal() const { return nominal_; }

 private:
  RobotCalibration nominal_;
  double radius_left_m_, radius_right_m_;
  double max_accel_, max_yaw_accel_;
  double v_cmd_ = 0.0, omega_cmd_ = 0.0;
  double v_ = 0.0, omega_ = 0.0;          // rate-limited command actually applied
  double v_left_ = 0.0, v_right_ = 0.0;
  RobotState state_;
  // Flat floors: the world state (see above), set from the route coordinates at the first step.
  bool world_state_ = false;
  Eigen::Vector3d floor_point_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d forward_ = Eigen::Vector3d::UnitX();  // the body's x, in the floor plane
  Eigen::Vector3d up_ = Eigen::Vector3d::UnitZ();
  void StepOnFlatFloor(const RoutePath& path, double v, double omega, double dt);
  void RouteCoordinatesFromWorld(const RoutePath& path);
};

}  // namespace pipeslam
