#include "control/follower_controller.h"

#include <algorithm>
#include <cmath>

namespace pipeslam {

FollowerCommand FollowLeader(const Pose3& world_T_follower, const Eigen::Vector3d& world_p_leader,
                             double distance_m, double d_min_m, double k_p, double k_omega,
                             double v_max_m_s) {
  FollowerCommand c;
  c.distance_m = distance_m;
  c.v_m_s = std::clamp(k_p * (c.distance_m - d_min_m), 0.0, v_max_m_s);  // eq. (4)
  const Eigen::Vector3d in_body = world_T_follower.ToBody(world_p_leader);
  c.bearing_error_rad = std::atan2(in_body.y(), in_body.x());           // gamma - beta
  c.omega_rad_s = k_omega * c.bearing_error_rad;                         // eq. (5)
  return c;
}

Eigen::Vector2d WheelSpeeds(double v_m_s, double omega_rad_s, double track_width_m) {
  return {v_m_s - 0.5 * track_width_m * omega_rad_s, v_m_s + 0.5 * track_width_m * omega_rad_s};
}

}  // namespace pipeslam
