// The Follower's following law, eq. (4)-(5): speed proportional to how far it is outside the
// Leader's following domain (radius D_min), turn rate proportional to its bearing error to the
// Leader. distance_m is the distance the Follower keeps to the Leader (CreepCoordinator: the
// ranges carried by its odometry); the bearing is taken from the *estimated* pose to the
// target point, in the Follower's own floor plane, which equals gamma - beta of eq. (5) on a
// level floor.
#pragma once

#include "core/types.h"

namespace pipeslam {

struct FollowerCommand {
  double v_m_s = 0.0;
  double omega_rad_s = 0.0;
  double distance_m = 0.0;
  double bearing_error_rad = 0.0;
};

FollowerCommand FollowLeader(const Pose3& world_T_follower, const Eigen::Vector3d& world_p_leader,
                             double distance_m, double d_min_m, double k_p, double k_omega,
                             double v_max_m_s);

// Differential-drive wheel surface speeds for (v, omega).
Eigen::Vector2d WheelSpeeds(double v_m_s, double omega_rad_s, double track_width_m);

}  // namespace pipeslam
