#include "estimator_report.h"

#include <gtest/gtest.h>

#include <cmath>

namespace pipeslam {
namespace {

// A robot heading along world +y (yawed 90 deg), its covariance 0.1 m along, 1 m across, 0.2 m
// up in its body frame, its error 0.1 m along and 2 m across (world -x): the NEES per body
// direction is 1 along and 4 across, 0 up; the 3D NEES is (1 + 4 + 0) / 3.
TEST(EstimatorReport, NeesIsReportedPerDirectionOfTheBody) {
  std::vector<StampedPose> truth(3);
  for (int i = 0; i < 3; ++i) truth[i].stamp_s = i;
  const Eigen::Quaterniond yaw(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()));
  const Eigen::Matrix3d R = yaw.toRotationMatrix();
  Eigen::Matrix3d body = Eigen::Vector3d(0.01, 1.0, 0.04).asDiagonal();
  EstimatorStats::CovarianceSample s;
  s.robot = RobotId::kLeader;
  s.estimate.stamp_s = 1.0;
  s.estimate.pose.world_q_body = yaw;
  s.estimate.pose.world_p_body = R * Eigen::Vector3d(0.1, 2.0, 0.0);
  s.position_covariance = R * body * R.transpose();
  EstimatorStats::CovarianceSample other = s;
  other.robot = RobotId::kFollower;  // not this robot's
  const NeesSummary n = OnlineNees({s, other}, RobotId::kLeader, truth);
  ASSERT_EQ(n.samples, 1u);
  EXPECT_NEAR(n.mean, 5.0 / 3.0, 1e-9);
  EXPECT_NEAR(n.along.nees, 1.0, 1e-9);
  EXPECT_NEAR(n.across.nees, 4.0, 1e-9);
  EXPECT_NEAR(n.up.nees, 0.0, 1e-9);
  EXPECT_NEAR(n.across.rms_error_m, 2.0, 1e-9);
  EXPECT_NEAR(n.across.rms_sigma_m, 1.0, 1e-9);
  // No truth near the sample in time: nothing to compare.
  s.estimate.stamp_s = 10.0;
  EXPECT_EQ(OnlineNees({s}, RobotId::kLeader, truth).samples, 0u);
}

}  // namespace
}  // namespace pipeslam
