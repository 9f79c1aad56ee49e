#include "estimation/joint_window.h"

#include <gtest/gtest.h>

#include <memory>
#include <vector>

#include "core/robot_calibration.h"
#include "estimation/factors/range_factor.h"

namespace pipeslam {
namespace {

constexpr double kG = 9.80665;

// One second level along +x, from standing to standing over `step` metres: accelerating for
// the first half, braking for the second (exact IMU samples; step 0 is a standstill).
std::shared_ptr<ImuPreintegration> Step(double step, const ImuNoise& noise) {
  auto pre = std::make_shared<ImuPreintegration>(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), noise);
  const double a = 4.0 * step;  // a (1/2)^2 = step over the two halves
  for (int k = 0; k < 200; ++k) {
    pre->Integrate(Eigen::Vector3d::Zero(), Eigen::Vector3d(k < 100 ? a : -a, 0, kG), 0.005);
  }
  return pre;
}

StampedPose At(double x) {
  StampedPose p;
  p.pose.world_p_body = {x, 0, 0};
  return p;
}

// Two robots creeping along +x in turns, in a straight level pipe, every measurement exact
// (each keyframe a stop):
// the Leader extends `step` x `steps` from the Follower, ranging at each keyframe to the
// Follower's standing keyframe; then the Follower closes up the same way. A robot that starts
// again first closes its standstill (a stationary link), as the estimator does.
struct Creep {
  RobotCalibration cal;
  GraphSettings settings;
  ImuNoise noise;
  std::unique_ptr<RobotGraph> leader, follower;
  double t = 0.0;
  double x[2] = {0.6, 0.0};
  bool walls = false;  // the Leader sees the pipe's axis; the Follower keeps to its line
  int straight = -1;

  Creep() {
    settings.window_keyframes = 1000000;  // RobotGraph's own window is not what is tested
    leader = std::make_unique<RobotGraph>(At(x[0]), settings, noise);
    follower = std::make_unique<RobotGraph>(At(x[1]), settings, noise);
  }
  RobotGraph& Graph(int r) { return r == 0 ? *leader : *follower; }
  // One stage of robot r; after each keyframe, window(r) is called (it may solve).
  template <typename Window>
  void Stage(int r, int steps, double step, Window window) {
    RobotGraph& g = Graph(r);
    RobotGraph& other = Graph(1 - r);
    const double dt = 1.0;
    t += dt;
    g.AddKeyframe(t, Step(0.0, noise), Eigen::Vector3d::Zero(), 0.0, true);
    window(r);
    for (int k = 0; k < steps; ++k) {
      t += dt;
      x[r] += step;
      g.AddKeyframe(t, Step(step, noise), Eigen::Vector3d(step, 0, 0), step, false);
      RangeObservation obs;
      obs.this_is_leader = r == 0;
      obs.reference = other.Last().Pose();
      obs.reference_stamp_s = other.Last().stamp_s;
      const RangeTarget target{cal.body_radius_m, 0.5 * cal.body_height_m};
      const std::array<double, 7> l = {x[0], 0, 0, 0, 0, 0, 1}, f = {x[1], 0, 0, 0, 0, 0, 1};
      obs.range_m = PredictedRange(l.data(), f.data(), cal.body_p_pan_pivot, target);
      g.AddRange(g.Size() - 1, obs, cal.body_p_pan_pivot, target);
      if (walls && r == 0) {
        const Eigen::Vector3d axis = Eigen::Vector3d::UnitX(), point(0, 0, 0.4);
        if (straight < 0) straight = g.AddStraight(g.Size() - 1, axis, point);
        g.AddPipeAxis(g.Size() - 1, straight, axis, point, 1e-3, 1e-3, 3e-3);
      }
      if (walls && r == 1 && straight >= 0) {
        const int anchor = other.Size() - 1;
        g.AddPipeLine(g.Size() - 1, anchor, other.At(anchor).Pose(), straight, other.StraightFrameOf(straight),
                      other.StraightLine(straight), 0.05, 0.01);
      }
      window(r);
    }
  }
  // retire(straight): the Leader left that straight (every `new_straight_every` cycles).
  void Run(int cycles, const std::function<void(int)>& window,
           const std::function<void(int)>& retire = [](int) {}, int new_straight_every = 0) {
    for (int c = 0; c < cycles; ++c) {
      if (new_straight_every > 0 && c > 0 && c % new_straight_every == 0 && straight >= 0) {
        retire(straight);
        straight = -1;
      }
      Stage(0, 6, 0.25, window);
      Stage(1, 6, 0.25, window);
    }
  }
};

// Robot r's newest keyframe: the window's covariance against the whole problem's, to 0.1 %.
// Returns the whole problem's.
Eigen::Matrix<double, 6, 6> ExpectNewestCovarianceIsTheWholeProblems(JointWindow& window, JointWindow& batch,
                                                                     Creep& creep, int r) {
  const int newest = creep.Graph(r).Size() - 1;
  Eigen::Matrix<double, 6, 6> ours, truth;
  EXPECT_TRUE(window.KeyframeCovariance(r, newest, &ours));
  EXPECT_TRUE(batch.KeyframeCovariance(r, newest, &truth));
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(ours(i, i), truth(i, i), 1e-3 * truth(i, i)) << "robot " << r << " direction " << i;
  }
  return truth;
}

// Marginalising is exact for a linear problem at its linearisation point: with every
// measurement exact the estimate stays on the truth, so a window that marginalises the two
// robots jointly must claim the newest keyframe's uncertainty that the whole problem gives.
TEST(JointWindow, CovarianceOfTheNewestKeyframeIsTheWholeProblems) {
  Creep windowed, whole;
  JointWindow window({windowed.leader.get(), windowed.follower.get()}, 4, 2);
  JointWindow batch({whole.leader.get(), whole.follower.get()}, 1000000, 1000000);
  windowed.Run(6, [&](int r) { ASSERT_TRUE(window.Solve(r).usable); });
  whole.Run(6, [](int) {});
  ASSERT_TRUE(batch.Solve(1).usable);
  ASSERT_GT(window.FirstActive(0), 20);  // most of the mission has been marginalised
  ASSERT_EQ(batch.FirstActive(0), 0);
  EXPECT_GT(window.PriorKeyframes(), 1);  // the prior spans both robots

  for (int r = 0; r < 2; ++r) {
    const Eigen::Matrix<double, 6, 6> truth = ExpectNewestCovarianceIsTheWholeProblems(window, batch, windowed, r);
    // Along the pipe the uncertainty has grown over the creep cycles: the robots' chainage is
    // a chain of ranges and wheel travel from the start.
    EXPECT_GT(std::sqrt(truth(0, 0)), 0.011);
  }
}

// When the roles change, the robot that stops keeps only its newest keyframe: the six before
// it leave the window in one Schur complement (their chain eliminated oldest first), and the
// claimed uncertainty must still be the whole problem's.
TEST(JointWindow, KeyframesLeavingTogetherAreMarginalisedExactly) {
  Creep windowed, whole;
  windowed.walls = whole.walls = true;
  JointWindow window({windowed.leader.get(), windowed.follower.get()}, 7, 1);
  JointWindow batch({whole.leader.get(), whole.follower.get()}, 1000000, 1000000);
  windowed.Run(5, [&](int r) { ASSERT_TRUE(window.Solve(r).usable); });
  whole.Run(5, [](int) {});
  ASSERT_TRUE(batch.Solve(1).usable);
  ASSERT_GT(window.FirstActive(0), 20);
  EXPECT_EQ(window.MarginalisationFallbacks(), 0);
  for (int r = 0; r < 2; ++r) {
    ExpectNewestCovarianceIsTheWholeProblems(window, batch, windowed, r);
  }
}

// The straights' lines are states too: the heading the wall gives is only as good as the line's
// own estimate, which a window that held old lines constant would forget. Three straights, two
// of them retired (marginalised out of the prior once no factor in the window uses them).
TEST(JointWindow, LinesStayStatesUntilRetiredAndTheCovarianceIsStillTheWholeProblems) {
  Creep windowed, whole;
  windowed.walls = whole.walls = true;
  JointWindow window({windowed.leader.get(), windowed.follower.get()}, 4, 2);
  JointWindow batch({whole.leader.get(), whole.follower.get()}, 1000000, 1000000);
  windowed.Run(6, [&](int r) { ASSERT_TRUE(window.Solve(r).usable); },
               [&](int s) { window.RetireStraight(0, s); }, 2);
  whole.Run(6, [](int) {}, [](int) {}, 2);
  ASSERT_TRUE(batch.Solve(1).usable);
  // The current straight is in the prior; the retired ones are gone from it.
  EXPECT_EQ(window.PriorLines(), 1);
  for (int r = 0; r < 2; ++r) {
    ExpectNewestCovarianceIsTheWholeProblems(window, batch, windowed, r);
  }
}

// The defect the joint window removes: each robot's own window takes the other's broadcast
// pose as exact, so every range reads as a fix of a few millimetres and the uncertainty along
// the pipe never grows.
TEST(JointWindow, EachRobotsOwnWindowClaimsLessThanTheWholeProblem) {
  Creep own, whole;
  own.settings.window_keyframes = 4;
  own.leader = std::make_unique<RobotGraph>(At(0.6), own.settings, own.noise);
  own.follower = std::make_unique<RobotGraph>(At(0.0), own.settings, own.noise);
  std::optional<Eigen::Matrix3d> claimed;
  own.Run(6, [&](int r) {
    const SolveReport s = own.Graph(r).SolveWindow(true);
    ASSERT_TRUE(s.usable);
    if (r == 1) claimed = s.newest_position_covariance;
  });
  whole.Run(6, [](int) {});
  JointWindow batch({whole.leader.get(), whole.follower.get()}, 1000000, 1000000);
  ASSERT_TRUE(batch.Solve(1).usable);
  Eigen::Matrix<double, 6, 6> truth;
  ASSERT_TRUE(batch.KeyframeCovariance(1, whole.follower->Size() - 1, &truth));
  ASSERT_TRUE(claimed);
  EXPECT_LT((*claimed)(0, 0), 0.5 * truth(0, 0));
}

}  // namespace
}  // namespace pipeslam
