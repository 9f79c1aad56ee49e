#include "core/types.h"

#include <algorithm>
#include <cmath>

namespace pipeslam {

const char* RobotName(RobotId id) {
  switch (id) {
    case RobotId::kLeader: return "leader";
    case RobotId::kFollower: return "follower";
    case RobotId::kBaseline: return "baseline";
  }
  return "unknown";
}

std::int16_t ImuCount(double value, float lsb) {
  const double count = std::nearbyint(value / static_cast<double>(lsb));
  return static_cast<std::int16_t>(std::clamp(count, -32768.0, 32767.0));
}

const char* CreepStageName(CreepStage stage) {
  switch (stage) {
    case CreepStage::kStartup: return "startup";
    case CreepStage::kExtend: return "extend";
    case CreepStage::kContract: return "contract";
    case CreepStage::kDone: return "done";
  }
  return "unknown";
}

Pose3 InterpolateBetween(const StampedPose& a, const StampedPose& b, double stamp_s) {
  const double span = b.stamp_s - a.stamp_s;
  const double u = span > 0.0 ? (stamp_s - a.stamp_s) / span : 1.0;
  Pose3 p;
  p.world_p_body = (1.0 - u) * a.pose.world_p_body + u * b.pose.world_p_body;
  p.world_q_body = a.pose.world_q_body.slerp(u, b.pose.world_q_body);
  return p;
}

Eigen::Isometry3d Pose3::Matrix() const {
  Eigen::Isometry3d m = Eigen::Isometry3d::Identity();
  m.linear() = world_q_body.toRotationMatrix();
  m.translation() = world_p_body;
  return m;
}

Eigen::Vector3d Pose3::ToWorld(const Eigen::Vector3d& body_p) const {
  return world_q_body * body_p + world_p_body;
}

Eigen::Vector3d Pose3::ToBody(const Eigen::Vector3d& world_p) const {
  return world_q_body.conjugate() * (world_p - world_p_body);
}

}  // namespace pipeslam
