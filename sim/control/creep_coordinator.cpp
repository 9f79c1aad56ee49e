#include "control/creep_coordinator.h"

#include <algorithm>

namespace pipeslam {

CreepCoordinator::CreepCoordinator(const MissionSettings& mission)
    : mission_(mission), separation_(mission.d_min_m) {}

std::optional<CreepStage> CreepCoordinator::StartupEnds(double time_s) const {
  if (stage_ != CreepStage::kStartup || time_s < mission_.startup_still_s) return std::nullopt;
  return CreepStage::kExtend;
}

bool CreepCoordinator::Enter(CreepStage stage, double time_s, double leader_odometer_m) {
  const bool cycle = stage == CreepStage::kExtend && stage_ == CreepStage::kContract;
  stage_since_s_ = time_s;
  if (stage == CreepStage::kExtend) leader_tracker_.Reset(separation_, leader_odometer_m, +1);
  stage_ = stage;
  return cycle;
}

CreepCoordinator::LeaderDecision CreepCoordinator::Leader(const LeaderInput& in) {
  LeaderDecision d;
  const MissionSettings& m = mission_;
  switch (stage_) {
    case CreepStage::kStartup:
    case CreepStage::kDone:
      break;
    case CreepStage::kExtend: {
      separation_ = leader_tracker_.Update(in.ranged, in.odometer_m);
      // Stop early enough that braking cannot carry the beam past the line-of-sight limit.
      const double braking = m.mover_speed_m_s * m.mover_speed_m_s / (2.0 * m.max_accel_m_s2) +
                             m.mover_speed_m_s / m.control_rate_hz + 0.05;
      const double d_max = std::max(m.d_min_m + 0.1, in.d_max_m() - braking);
      if (separation_ >= d_max || in.at_exit()) {
        d.next = CreepStage::kContract;
      } else {
        d.speed_m_s = m.mover_speed_m_s;
      }
      break;
    }
    case CreepStage::kContract: {
      if (in.ranged && *in.ranged <= separation_ + 0.3) separation_ = *in.ranged;
      // The Follower reports its arrival at D_min by its stage byte reading "extend", in a
      // message sent since this stage began.
      const bool arrived = in.follower && in.time_s - in.follower->sent_s < 0.5 &&
                           in.follower->sent_s > stage_since_s_ + 0.2 &&
                           in.follower->stage == CreepStage::kExtend;
      if (arrived) d.next = in.at_exit() ? CreepStage::kDone : CreepStage::kExtend;
      break;
    }
  }
  return d;
}

CreepCoordinator::FollowerDecision CreepCoordinator::Follower(const FollowerInput& in) {
  FollowerDecision d;
  d.contracting = in.heard_contract;
  if (in.heard_contract && !follower_contracting_) {
    // The distance at the stage change: the relayed range, else what the Leader sent with its
    // pose (its tracked distance).
    follower_tracker_.Reset(in.relayed.value_or(in.leader_sent_m), in.odometer_m, -1);
  }
  follower_contracting_ = in.heard_contract;
  if (!in.heard_contract) {
    follower_arrived_ = false;
    return d;
  }
  d.separation_m = follower_tracker_.Update(in.relayed, in.odometer_m);
  follower_arrived_ = d.separation_m <= mission_.d_min_m + kArrivalTolerance;
  return d;
}

CreepStage CreepCoordinator::FollowerReportedStage() const {
  return follower_contracting_ && !follower_arrived_ ? CreepStage::kContract : CreepStage::kExtend;
}

}  // namespace pipeslam
