#include <gtest/gtest.h>

#include <cmath>

#include "control/extension_limit.h"
#include "control/follower_controller.h"
#include "control/pan_head.h"
#include "control/separation_tracker.h"
#include "geometry/world_geometry.h"
#include "world/world_loader.h"

namespace pipeslam {
namespace {

constexpr double kDeg = M_PI / 180.0;

Pose3 Planar(double x, double y, double yaw) {
  Pose3 p;
  p.world_p_body = {x, y, 0.0};
  p.world_q_body = Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()));
  return p;
}

// eq. (1)-(3) by hand: Leader at the origin facing +x, pivot at the body origin. {U} has x_U
// along body +y and y_U along body -x.
TEST(PanHead, Equations1To3HandComputed) {
  const Pose3 leader = Planar(0, 0, 0);
  const Eigen::Vector3d pivot = Eigen::Vector3d::Zero();
  // Straight behind: U = (0, 2) -> alpha = 90 deg -> theta = 0.
  Eigen::Vector2d u = FollowerInPanFrame(leader, pivot, {-2, 0, 0});
  EXPECT_NEAR(u.x(), 0.0, 1e-12);
  EXPECT_NEAR(u.y(), 2.0, 1e-12);
  EXPECT_NEAR(PanAngle(u), 0.0, 1e-12);
  // Behind and to the left (body +y): U = (1, 1) -> alpha = 45 -> theta = +45 (clockwise).
  u = FollowerInPanFrame(leader, pivot, {-1, 1, 0});
  EXPECT_NEAR(PanAngle(u), 45 * kDeg, 1e-12);
  // Behind and to the right: U = (-1, 1) -> alpha = 135 -> theta = -45.
  EXPECT_NEAR(PanAngle(FollowerInPanFrame(leader, pivot, {-1, -1, 0})), -45 * kDeg, 1e-12);
  // alpha < 0 branch: U = (1, -1) -> alpha = -45 -> theta = 45 - 90 = -45.
  EXPECT_NEAR(PanAngle(Eigen::Vector2d(1, -1)), -45 * kDeg, 1e-12);
  // A rotated, translated Leader: eq. (1) is a rigid transform.
  const Pose3 turned = Planar(5, 3, 90 * kDeg);  // facing +y; behind it is -y
  EXPECT_NEAR(PanAngle(FollowerInPanFrame(turned, pivot, {5, 1, 0})), 0.0, 1e-12);
  // The head direction points back at the Follower for alpha >= 0.
  for (double deg : {0.0, 30.0, -60.0}) {
    const Eigen::Vector3d d = PanDirectionInBody(deg * kDeg);
    const Eigen::Vector2d in_u(d.y(), -d.x());
    EXPECT_NEAR(PanAngle(in_u), deg * kDeg, 1e-12) << deg;
  }
}

TEST(PanHead, ServoSlewsAtItsRate) {
  PanHead head(2.0);
  head.Command(1.0);
  head.Step(0.1);
  EXPECT_NEAR(head.Angle(), 0.2, 1e-12);
  for (int i = 0; i < 10; ++i) head.Step(0.1);
  EXPECT_NEAR(head.Angle(), 1.0, 1e-12);
}

// eq. (4)-(5) by hand on a level floor, where the body-frame bearing equals gamma - beta.
TEST(FollowerController, Equations4And5HandComputed) {
  const Pose3 follower = Planar(1, 1, 30 * kDeg);
  const Eigen::Vector3d leader(4, 5, 0);  // 3-4-5 triangle: distance 5, gamma = atan2(4, 3)
  const double distance = (leader - follower.world_p_body).norm();
  const FollowerCommand c = FollowLeader(follower, leader, distance, 0.6, 0.5, 2.0, 10.0);
  EXPECT_NEAR(c.distance_m, 5.0, 1e-12);
  EXPECT_NEAR(c.v_m_s, 0.5 * (5.0 - 0.6), 1e-12);
  const double gamma = std::atan2(4.0, 3.0);
  EXPECT_NEAR(c.bearing_error_rad, gamma - 30 * kDeg, 1e-12);
  EXPECT_NEAR(c.omega_rad_s, 2.0 * (gamma - 30 * kDeg), 1e-12);
  // Inside the following domain: no motion; speed saturates far away.
  EXPECT_DOUBLE_EQ(FollowLeader(follower, {1.3, 1.2, 0}, 0.36, 0.6, 0.5, 2.0, 10.0).v_m_s, 0.0);
  EXPECT_DOUBLE_EQ(FollowLeader(follower, {100, 1, 0}, 99.0, 0.6, 0.5, 2.0, 0.4).v_m_s, 0.4);
  // The speed follows the distance the Follower keeps, not the estimated pose's: eq. (4) once.
  EXPECT_NEAR(FollowLeader(follower, leader, 2.0, 0.6, 0.5, 2.0, 10.0).v_m_s, 0.5 * (2.0 - 0.6),
              1e-12);
  const Eigen::Vector2d w = WheelSpeeds(0.3, 1.0, 0.12);
  EXPECT_NEAR(w.x(), 0.24, 1e-12);
  EXPECT_NEAR(w.y(), 0.36, 1e-12);
}

TEST(SeparationTracker, OdometryCarriesAndRangesAnchor) {
  SeparationTracker t;
  t.Reset(0.6, 10.0, +1);
  EXPECT_NEAR(t.Update(std::nullopt, 11.0), 1.6, 1e-12);
  EXPECT_NEAR(t.Update(1.55, 11.0), 1.55, 1e-12);       // consistent range re-anchors
  EXPECT_NEAR(t.Update(0.4, 11.0), 1.55, 1e-12);        // wall echo: refused
  EXPECT_NEAR(t.Update(std::nullopt, 11.5), 2.05, 1e-12);
  t.Reset(2.0, 0.0, -1);
  EXPECT_NEAR(t.Update(2.2, 0.1), 1.9, 1e-12);          // against the direction: refused
  EXPECT_NEAR(t.Update(1.85, 0.1), 1.85, 1e-12);
}

// The wheels slipped 0.5 m early in the stage: the prediction runs ahead of the true distance
// and refuses every true range. Five that agree with each other (by the travel between them)
// take over; one echo among them does not.
TEST(SeparationTracker, ReadingsThatAgreeTakeOverFromADriftedPrediction) {
  SeparationTracker t;
  t.Reset(0.6, 0.0, +1);
  double odometer = 0.5;  // over-reported: the Leader did not move
  double truth = 0.6;
  for (int k = 0; k < SeparationTracker::kRecoveryReadings - 1; ++k) {
    odometer += 0.03;
    truth += 0.03;
    EXPECT_NEAR(t.Update(truth, odometer), 0.6 + odometer, 1e-9) << k;  // refused: 0.5 m off
  }
  odometer += 0.03;
  truth += 0.03;
  EXPECT_NEAR(t.Update(truth, odometer), truth, 1e-9);  // the fifth agreeing reading
  EXPECT_NEAR(t.Update(std::nullopt, odometer + 0.1), truth + 0.1, 1e-9);
  // An echo in a row of true readings breaks the agreement: no take-over on it.
  SeparationTracker u;
  u.Reset(0.6, 0.0, +1);
  const double readings[] = {0.63, 0.66, 2.50, 0.72, 0.75};
  double o = 0.5;
  for (double r : readings) {
    o += 0.03;
    EXPECT_NEAR(u.Update(r, o), 0.6 + o, 1e-9);
  }
}

World Bent(double radius) {
  return LoadWorldText(
      "format: pipeslam-world/1\nname: t\nkind: pipes\ninner_diameter_m: 1.016\n"
      "nodes:\n  - {id: A, type: opening, at: [0, 0, 0]}\n"
      "  - {id: B, type: bend, at: [30, 0, 0], radius_m: " + std::to_string(radius) + "}\n"
      "  - {id: C, type: opening, at: [30, 30, 0]}\n"
      "pipes:\n  - [A, B]\n  - [B, C]\nroutes:\n  - {name: r, via: [A, B, C]}\n",
      "bent.yaml");
}

TEST(ExtensionLimit, CapOnStraightsShrinksInBends) {
  const World w = Bent(3.048);
  const WorldGeometry g = WorldGeometry::Build(w);
  ExtensionLimitSettings s;
  s.d_cap_m = 3.0;
  const ExtensionLimit limit(g.path, *g.caster, RobotCalibration{}, s);
  EXPECT_NEAR(limit.DMax(10.0), 3.0, 0.06);
  // Follower at the start of the arc: the Leader would be around the corner.
  const double arc_start = 30.0 - 3.048;
  const double in_bend = limit.DMax(arc_start + 0.5);
  EXPECT_LT(in_bend, 2.6);
  EXPECT_GT(in_bend, s.d_min_m);
  // Analytic bound for both ends on the arc's invert: the chord's sagitta must stay within the
  // floor's half-width at the beam height h: chord <= 2 sqrt(2 R w - w^2).
  const double r = 0.508, h = 0.035;
  const double w_half = std::sqrt(r * r - (r - h) * (r - h));
  const double bound = 2.0 * std::sqrt(2 * 3.048 * w_half - w_half * w_half);
  EXPECT_LT(limit.DMax(arc_start + 1.0), bound + 0.3);
  // The uncertainty window makes the limit conservative near the bend.
  EXPECT_LE(limit.DMax(arc_start - 2.0, 3.0), in_bend + 1e-12);
}

}  // namespace
}  // namespace pipeslam
