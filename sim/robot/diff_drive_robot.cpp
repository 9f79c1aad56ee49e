#include "robot/diff_drive_robot.h"

#include <algorithm>
#include <cmath>

namespace pipeslam {
namespace {

double Approach(double value, double target, double max_step) {
  return value + std::clamp(target - value, -max_step, max_step);
}

}  // namespace

DiffDriveRobot::DiffDriveRobot(const RobotCalibration& nominal, double true_wheel_radius_left_m,
                               double true_wheel_radius_right_m, double max_accel_m_s2,
                               double max_yaw_accel_rad_s2, double start_s_m)
    : nominal_(nominal),
      radius_left_m_(true_wheel_radius_left_m),
      radius_right_m_(true_wheel_radius_right_m),
      max_accel_(max_accel_m_s2),
      max_yaw_accel_(max_yaw_accel_rad_s2) {
  state_.s_m = start_s_m;
}

void DiffDriveRobot::Command(double v_m_s, double omega_rad_s) {
  v_cmd_ = v_m_s;
  omega_cmd_ = omega_rad_s;
}

void DiffDriveRobot::Step(const RoutePath& path, double dt, double slip_left, double slip_right) {
  v_ = Approach(v_, v_cmd_, max_accel_ * dt);
  omega_ = Approach(omega_, omega_cmd_, max_yaw_accel_ * dt);
  const double half_track = 0.5 * nominal_.track_width_m;
  v_left_ = v_ - omega_ * half_track;
  v_right_ = v_ + omega_ * half_track;
  // The motor controller turns each wheel at the rate the nominal radius asks for.
  const double rate_left = v_left_ / nominal_.wheel_radius_m;
  const double rate_right = v_right_ / nominal_.wheel_radius_m;
  state_.wheel_left_rad += rate_left * dt;
  state_.wheel_right_rad += rate_right * dt;
  const double ground_left = rate_left * radius_left_m_ * (1.0 - slip_left);
  const double ground_right = rate_right * radius_right_m_ * (1.0 - slip_right);
  const double v = 0.5 * (ground_left + ground_right);
  const double omega = (ground_right - ground_left) / nominal_.track_width_m;
  if (path.Flat()) {
    StepOnFlatFloor(path, v, omega, dt);
    return;
  }

  const PathPoint here = path.At(state_.s_m);
  const double denom = std::max(0.2, 1.0 - here.kappa_g * state_.lateral_m);
  const double floor_rate = v * std::cos(state_.heading_rad) / denom;
  state_.s_m = std::clamp(state_.s_m + floor_rate / here.floor_scale * dt, 0.0, path.Length());
  state_.lateral_m += v * std::sin(state_.heading_rad) * dt;
  state_.heading_rad += (omega - here.kappa_g * floor_rate) * dt;
  state_.ground_travel_m += std::abs(v) * dt;
}

void DiffDriveRobot::StepOnFlatFloor(const RoutePath& path, double v, double omega, double dt) {
  if (!world_state_) {
    const FloorContact f = path.Floor(state_.s_m, state_.lateral_m);
    floor_point_ = f.point;
    up_ = f.normal;
    forward_ = std::cos(state_.heading_rad) * f.forward + std::sin(state_.heading_rad) * f.lateral;
    world_state_ = true;
  }
  // The travel along the heading halfway through the step's turn (exact for a constant turn
  // rate up to the arc's chord).
  const double turn = omega * dt;
  floor_point_ += v * dt * (Eigen::AngleAxisd(0.5 * turn, up_) * forward_);
  forward_ = (Eigen::AngleAxisd(turn, up_) * forward_).normalized();
  state_.ground_travel_m += std::abs(v) * dt;
  RouteCoordinatesFromWorld(path);
}

void DiffDriveRobot::RouteCoordinatesFromWorld(const RoutePath& path) {
  state_.s_m = path.Project(floor_point_, state_.s_m, 1.0);
  const FloorContact g = path.Floor(state_.s_m, 0.0);
  state_.lateral_m = (floor_point_ - g.point).dot(g.lateral);
  state_.heading_rad = std::atan2(forward_.dot(g.lateral), forward_.dot(g.forward));
}

void DiffDriveRobot::LimitChainage(double s_max_m) {
  if (state_.s_m > s_max_m) state_.s_m = s_max_m;
}

void DiffDriveRobot::KeepAwayFrom(const RoutePath& path, const Eigen::Vector3d& floor_point,
                                  double min_distance_m) {
  if (!world_state_) return;
  const Eigen::Vector3d away = floor_point_ - floor_point;
  const double d = away.norm();
  if (d >= min_distance_m || d < 1e-9) return;
  floor_point_ = floor_point + away * (min_distance_m / d);
  RouteCoordinatesFromWorld(path);
}

Eigen::Vector3d DiffDriveRobot::FloorPoint(const RoutePath& path) const {
  if (world_state_) return floor_point_;
  return path.Floor(state_.s_m, state_.lateral_m).point;
}

Pose3 DiffDriveRobot::TruePose(const RoutePath& path) const {
  if (world_state_) {
    Eigen::Matrix3d r;
    r.col(0) = forward_;
    r.col(1) = up_.cross(forward_);
    r.col(2) = up_;
    Pose3 pose;
    pose.world_p_body = floor_point_ + nominal_.wheel_radius_m * up_;
    pose.world_q_body = Eigen::Quaterniond(r).normalized();
    return pose;
  }
  const FloorContact f = path.Floor(state_.s_m, state_.lateral_m);
  const double c = std::cos(state_.heading_rad), s = std::sin(state_.heading_rad);
  const Eigen::Vector3d x = (c * f.forward + s * f.lateral).normalized();
  const Eigen::Vector3d z = (f.normal - f.normal.dot(x) * x).normalized();
  Eigen::Matrix3d r;
  r.col(0) = x;
  r.col(1) = z.cross(x);
  r.col(2) = z;
  Pose3 pose;
  pose.world_p_body = f.point + nominal_.wheel_radius_m * z;
  pose.world_q_body = Eigen::Quaterniond(r).normalized();
  return pose;
}

}  // namespace pipeslam
