#include "sensors/ultrasonic_sensor.h"

#include <algorithm>
#include <cmath>

#include "control/pan_head.h"

namespace pipeslam {

UltrasonicSensor::UltrasonicSensor(const UltrasonicSettings& settings,
                                   const RobotCalibration& robot, RandomStream rng)
    : settings_(settings), robot_(robot), rng_(std::move(rng)) {}

UltrasonicResult UltrasonicSensor::Measure(double stamp_s, const Pose3& world_T_leader,
                                           double pan_rad, const Pose3& world_T_follower,
                                           const RayCaster& caster) {
  UltrasonicResult r;
  const Eigen::Vector3d source = world_T_leader.ToWorld(robot_.body_p_pan_pivot);
  const Eigen::Vector3d beam = world_T_leader.world_q_body * PanDirectionInBody(pan_rad);
  // Nearest point of the Follower's body cylinder facing the transducer.
  const Eigen::Vector3d centre = world_T_follower.world_p_body;
  const Eigen::Vector3d axis = world_T_follower.world_q_body * Eigen::Vector3d::UnitZ();
  Eigen::Vector3d to_source = source - centre;
  Eigen::Vector3d across = to_source - to_source.dot(axis) * axis;
  const double half_height = 0.5 * robot_.body_height_m;
  const double along = std::clamp(to_source.dot(axis), -half_height, half_height);
  const Eigen::Vector3d echo_point =
      centre + along * axis + robot_.body_radius_m * across.normalized();
  const Eigen::Vector3d to_echo = echo_point - source;
  r.true_range_m = to_echo.norm();
  // The body answers when any of it is inside the cone: the angle to its axis less the angle
  // its radius subtends (close up a small aiming error still finds it).
  const Eigen::Vector3d to_axis = centre + along * axis - source;
  const double subtended = std::asin(std::min(1.0, robot_.body_radius_m / std::max(to_axis.norm(), 1e-6)));
  r.follower_in_cone =
      std::acos(std::clamp(to_axis.normalized().dot(beam), -1.0, 1.0)) - subtended <=
      settings_.cone_half_angle_deg * M_PI / 180.0;
  r.line_of_sight = !caster.Blocked(source, echo_point);

  double range = 0.0;
  if (r.follower_in_cone && r.line_of_sight) {
    range = r.true_range_m;
    r.source = EchoSource::kFollower;
  } else {
    // The beam's first wall answers instead.
    const Eigen::Vector3d dir = r.follower_in_cone ? to_echo.normalized() : beam;
    const auto hit = caster.Cast({source, dir, settings_.max_range_m});
    if (!hit) {
      r.source = EchoSource::kNothing;
      return r;
    }
    range = *hit;
    r.source = EchoSource::kWall;
  }
  if (rng_.Chance(settings_.dropout_probability)) {
    r.source = EchoSource::kDropout;
    return r;
  }
  if (rng_.Chance(settings_.outlier_probability)) {
    range = rng_.Uniform(settings_.min_range_m, std::max(settings_.min_range_m, range));
    r.source = EchoSource::kOutlier;
  } else {
    range += rng_.Normal(settings_.sigma_m);
  }
  if (range > settings_.max_range_m) {
    r.source = EchoSource::kNothing;
    return r;
  }
  range = std::max(range, settings_.min_range_m);  // nearer targets read as the minimum
  RangeReading reading;
  reading.stamp_s = stamp_s;
  reading.range_m = static_cast<float>(std::round(range * 1000.0) / 1000.0);  // 1 mm resolution
  reading.pan_rad = static_cast<float>(pan_rad);
  r.reading = reading;
  return r;
}

}  // namespace pipeslam
