#include "control/creep_coordinator.h"

#include <gtest/gtest.h>

namespace pipeslam {
namespace {

// The settings' defaults: D_min 0.6 m, 0.3 m/s, 0.5 m/s^2, 20 Hz. The Leader stops its
// extension this much short of D_max: v^2 / 2a + v / rate + 5 cm.
constexpr double kBraking = 0.3 * 0.3 / (2.0 * 0.5) + 0.3 / 20.0 + 0.05;

CreepCoordinator::LeaderInput Tick(double time_s, double odometer_m, double d_max_m,
                                   bool* asked_exit = nullptr, bool at_exit = false) {
  CreepCoordinator::LeaderInput in;
  in.time_s = time_s;
  in.odometer_m = odometer_m;
  in.d_max_m = [d_max_m] { return d_max_m; };
  in.at_exit = [asked_exit, at_exit] {
    if (asked_exit) *asked_exit = true;
    return at_exit;
  };
  return in;
}

// One extension by hand: the Leader drives while the distance it carries by odometry from D_min
// stays under D_max less braking, then announces the contraction.
TEST(CreepCoordinator, TheFirstExtensionFollowsTheStandAtTheStartAndOnlyThen) {
  MissionSettings m;
  m.startup_still_s = 3.0;
  CreepCoordinator creep(m);
  EXPECT_FALSE(creep.StartupEnds(0.0));
  EXPECT_FALSE(creep.StartupEnds(2.99));
  ASSERT_TRUE(creep.StartupEnds(3.0));
  EXPECT_EQ(*creep.StartupEnds(3.0), CreepStage::kExtend);
  creep.Enter(CreepStage::kExtend, 3.0, 0.0);
  EXPECT_FALSE(creep.StartupEnds(10.0));  // started: the rule is spent
  creep.Enter(CreepStage::kContract, 20.0, 1.0);
  EXPECT_FALSE(creep.StartupEnds(30.0));
}

TEST(CreepCoordinator, TheLeaderExtendsToDMaxLessBrakingThenAnnouncesTheContraction) {
  const MissionSettings m;
  CreepCoordinator creep(m);
  EXPECT_EQ(creep.Stage(), CreepStage::kStartup);
  EXPECT_EQ(creep.Leader(Tick(1.0, 0.0, 3.0)).speed_m_s, 0.0);  // standing still at first
  EXPECT_FALSE(creep.Enter(CreepStage::kExtend, 2.0, 10.0));    // no cycle completed yet
  double odometer = 10.0, t = 2.0;
  int ticks = 0;
  for (;; ++ticks) {
    const auto d = creep.Leader(Tick(t, odometer, 3.0));
    if (d.next) {
      EXPECT_EQ(*d.next, CreepStage::kContract);
      EXPECT_EQ(d.speed_m_s, 0.0);
      break;
    }
    EXPECT_EQ(d.speed_m_s, m.mover_speed_m_s);
    odometer += 0.01;
    t += 0.05;
    ASSERT_LT(ticks, 1000);
  }
  // The odometry carried the distance from D_min: 0.6 + travel.
  EXPECT_NEAR(creep.Separation(), 3.0 - kBraking, 0.0101);
  EXPECT_GE(creep.Separation(), 3.0 - kBraking);
}

// Where the line of sight is short (a bend), D_max less braking still leaves the Follower room:
// the Leader extends at least 10 cm beyond D_min.
TEST(CreepCoordinator, InABendTheExtensionIsAtLeastTenCentimetres) {
  CreepCoordinator creep(MissionSettings{});
  creep.Enter(CreepStage::kExtend, 0.0, 0.0);
  EXPECT_EQ(creep.Leader(Tick(0.1, 0.09, 0.3)).speed_m_s, 0.3);  // 0.69 m < 0.6 + 0.1
  const auto d = creep.Leader(Tick(0.2, 0.11, 0.3));             // 0.71 m
  ASSERT_TRUE(d.next);
  EXPECT_EQ(*d.next, CreepStage::kContract);
}

// The exit is asked only when the distance would not end the extension anyway, and the exit ends
// it.
TEST(CreepCoordinator, AtTheExitTheExtensionEnds) {
  CreepCoordinator creep(MissionSettings{});
  creep.Enter(CreepStage::kExtend, 0.0, 0.0);
  bool asked = false;
  EXPECT_TRUE(creep.Leader(Tick(0.1, 3.0, 3.0, &asked, true)).next);
  EXPECT_FALSE(asked);  // 3.6 m is beyond D_max: the exit was not asked
  CreepCoordinator fresh(MissionSettings{});
  fresh.Enter(CreepStage::kExtend, 0.0, 0.0);
  const auto d = fresh.Leader(Tick(0.1, 0.5, 3.0, &asked, true));  // 1.1 m: short of D_max
  EXPECT_TRUE(asked);
  ASSERT_TRUE(d.next);
  EXPECT_EQ(*d.next, CreepStage::kContract);
}

// The contraction by hand: the Follower closes up from the relayed range by its odometry and
// reports "extend" once within 5 cm of D_min; the Leader takes a report sent since the stage
// began (not an old one) and extends again, which completes a creep cycle; at the exit it ends.
TEST(CreepCoordinator, TheFollowerClosesToDMinAndItsReportStartsTheNextCycle) {
  const MissionSettings m;
  CreepCoordinator creep(m);
  creep.Enter(CreepStage::kExtend, 0.0, 0.0);
  creep.Enter(CreepStage::kContract, 10.0, 2.2);
  // A report from before the stage began reads "extend" too: it must not count.
  CreepCoordinator::LeaderInput old = Tick(10.1, 2.2, 3.0);
  old.follower = CreepCoordinator::FollowerReport{10.05, CreepStage::kExtend};
  EXPECT_FALSE(creep.Leader(old).next);

  CreepCoordinator::FollowerInput heard;
  heard.heard_contract = true;
  heard.relayed = 2.8;
  heard.leader_sent_m = 2.79;
  heard.odometer_m = 5.0;
  auto f = creep.Follower(heard);
  EXPECT_TRUE(f.contracting);
  EXPECT_DOUBLE_EQ(f.separation_m, 2.8);  // anchored on the relayed range
  EXPECT_EQ(creep.FollowerReportedStage(), CreepStage::kContract);
  heard.relayed.reset();
  heard.odometer_m = 5.0 + 2.8 - 0.6 - 0.04;  // odometry carries it to 4 cm outside D_min
  f = creep.Follower(heard);
  EXPECT_NEAR(f.separation_m, 0.64, 1e-9);
  EXPECT_EQ(creep.FollowerReportedStage(), CreepStage::kExtend);  // arrived

  CreepCoordinator::LeaderInput in = Tick(20.0, 2.2, 3.0);
  in.follower = CreepCoordinator::FollowerReport{19.9, CreepStage::kExtend};
  auto d = creep.Leader(in);
  ASSERT_TRUE(d.next);
  EXPECT_EQ(*d.next, CreepStage::kExtend);
  EXPECT_TRUE(creep.Enter(CreepStage::kExtend, 20.0, 2.2));  // a creep cycle

  // Heard "extend" from the Leader: the Follower stands and reports "extend".
  heard.heard_contract = false;
  EXPECT_FALSE(creep.Follower(heard).contracting);
  EXPECT_EQ(creep.FollowerReportedStage(), CreepStage::kExtend);

  // The next contraction ends at the exit.
  creep.Enter(CreepStage::kContract, 30.0, 4.0);
  CreepCoordinator::LeaderInput last = Tick(40.0, 4.0, 3.0, nullptr, true);
  last.follower = CreepCoordinator::FollowerReport{39.8, CreepStage::kExtend};
  d = creep.Leader(last);
  ASSERT_TRUE(d.next);
  EXPECT_EQ(*d.next, CreepStage::kDone);
}

// A new contraction anchors on what the Leader sent when no relayed range is fresh; during the
// contraction the Leader takes a range that is not beyond its distance by more than 30 cm.
TEST(CreepCoordinator, WithoutARelayedRangeTheFollowerStartsFromTheLeadersDistance) {
  CreepCoordinator creep(MissionSettings{});
  creep.Enter(CreepStage::kExtend, 0.0, 0.0);
  creep.Leader(Tick(0.1, 1.0, 3.0));  // the Leader tracks 1.6 m
  creep.Enter(CreepStage::kContract, 1.0, 1.0);
  CreepCoordinator::LeaderInput in = Tick(1.1, 1.0, 3.0);
  in.ranged = 2.5;  // a wall echo far beyond the distance: ignored
  creep.Leader(in);
  EXPECT_NEAR(creep.Separation(), 1.6, 1e-12);
  in.ranged = 1.2;  // the Follower closing in
  creep.Leader(in);
  EXPECT_NEAR(creep.Separation(), 1.2, 1e-12);

  CreepCoordinator::FollowerInput heard;
  heard.heard_contract = true;
  heard.leader_sent_m = 1.6;
  heard.odometer_m = 0.0;
  EXPECT_DOUBLE_EQ(creep.Follower(heard).separation_m, 1.6);
}

}  // namespace
}  // namespace pipeslam
