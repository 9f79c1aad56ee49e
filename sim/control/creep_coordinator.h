// The period-creep cooperation of the paper's section 2.2, as the stage machine the two robots'
// software runs. The Leader decides the stage: it extends away from the standing Follower until
// their tracked distance reaches D_max (the limit where the Follower stands, less what braking
// needs), then announces the contraction; the Follower closes up to D_min by eq. (4) and reports
// its arrival, after which the Leader extends again (a creep cycle) or, at the exit, ends. Each
// mover keeps the distance by a SeparationTracker: anchored by the ultrasonic range, carried by
// its own odometry. What the robots hear of each other, the line-of-sight limit and the exit
// test are the caller's (the simulator's); this class holds no pose and no time of its own.
#pragma once

#include <functional>
#include <optional>

#include "control/separation_tracker.h"
#include "core/types.h"
#include "world/world.h"

namespace pipeslam {

class CreepCoordinator {
 public:
  // The Follower counts as arrived within this of D_min.
  static constexpr double kArrivalTolerance = 0.05;

  explicit CreepCoordinator(const MissionSettings& mission);

  CreepStage Stage() const { return stage_; }
  // The Leader's tracked centre distance to the Follower (what it sends with its pose).
  double Separation() const { return separation_; }

  // The stage to enter at time_s while the robots stand at the start: the first extension, once
  // they have stood still for startup_still_s (the IMUs at rest, the entry's GPS heard). Nothing
  // before that or after the start.
  std::optional<CreepStage> StartupEnds(double time_s) const;

  // The stage changes at time_s. An extension re-anchors the Leader's tracker at its odometer.
  // True when this completes a creep cycle (a contraction followed by an extension).
  bool Enter(CreepStage stage, double time_s, double leader_odometer_m);

  // The Follower's last pose message as the Leader heard it.
  struct FollowerReport {
    double sent_s = 0.0;
    CreepStage stage = CreepStage::kStartup;
  };
  struct LeaderInput {
    double time_s = 0.0;
    std::optional<double> ranged;  // the ultrasonic centre distance, if a reading is fresh
    double odometer_m = 0.0;       // the Leader's odometer
    // The extension limit where the Follower stands (ExtensionLimit::DMax); read only while
    // extending.
    std::function<double()> d_max_m;
    // Whether the Leader is at the exit; asked only when the rule needs it (the test may end a
    // search for the exit's GPS fix).
    std::function<bool()> at_exit;
    std::optional<FollowerReport> follower;
  };
  struct LeaderDecision {
    double speed_m_s = 0.0;
    std::optional<CreepStage> next;  // the stage to enter, if it changes
  };
  // One control tick of the Leader.
  LeaderDecision Leader(const LeaderInput& in);

  struct FollowerInput {
    bool heard_contract = false;    // the Leader's last message announced the contraction
    std::optional<double> relayed;  // the relayed range, if a reading is fresh
    double leader_sent_m = 0.0;     // the distance the Leader sent with that message
    double odometer_m = 0.0;        // the Follower's odometer
  };
  struct FollowerDecision {
    bool contracting = false;
    double separation_m = 0.0;  // the Follower's tracked distance to the Leader
  };
  // One control tick of the Follower: whether it closes up, and the distance it keeps.
  FollowerDecision Follower(const FollowerInput& in);
  // What the Follower broadcasts: "contract" while it closes up, "extend" once it is at D_min
  // or idle.
  CreepStage FollowerReportedStage() const;

 private:
  MissionSettings mission_;
  CreepStage stage_ = CreepStage::kStartup;
  double stage_since_s_ = 0.0;
  double separation_;  // the Leader's
  SeparationTracker leader_tracker_, follower_tracker_;
  bool follower_contracting_ = false;
  bool follower_arrived_ = false;
};

}  // namespace pipeslam
