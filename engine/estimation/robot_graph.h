// One robot's factor graph over keyframes (paper, section 2.3; Fig. 10): a prior on the first
// keyframe (the surveyed start), IMU pre-integration and wheel odometry factors between
// consecutive keyframes, a standstill factor across a stop (a reference robot adds no drift
// while it stands), ultrasonic range factors to the other robot's pose while this robot is the
// mover, and GPS priors near the openings. The graph keeps its measurements, so it can be
// solved over a sliding window (online) or whole (smoothing) at any time.
#pragma once

#include <Eigen/Core>
#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/types.h"

namespace ceres {
class Problem;
class Manifold;
}  // namespace ceres
#include "estimation/imu_preintegration.h"

namespace pipeslam {

struct GraphSettings {
  double prior_position_sigma_m = 0.01;
  double prior_rotation_sigma_rad = 0.002;
  double prior_velocity_sigma_m_s = 0.01;
  double prior_gyro_bias_sigma = 1e-3;
  double prior_accel_bias_sigma = 1e-2;
  double odometry_sigma_per_sqrt_m = 0.01;   // along the body axis (the slip-free model)
  double odometry_sideways_sigma_m = 0.005;  // a differential drive does not move sideways
  double standstill_sigma_m = 1e-4;
  double standstill_rotation_sigma_rad = 1e-4;
  double range_sigma_m = 0.005;              // ultrasonic (HRLV datasheet)
  double reference_sigma_m = 0.01;           // the reference robot's pose, along the beam
  double range_loss_scale = 3.0;             // Cauchy loss, in units of sigma
  double range_gate_m = 0.3;                 // against the last range plus the mover's travel
  // Against the two robots' pose estimates. Off by default: once the estimates have drifted
  // apart, such a gate rejects the very ranges that would pull them together (seen on kunming).
  double range_gate_absolute_m = 1e9;
  int window_keyframes = 10;
  int max_iterations_window = 4;
  int max_iterations_full = 50;
  // Full smoothing stops when an iteration lowers the cost by less than this share: on kunming
  // the cost falls 1700x in the first iteration and 2 % over iterations 12-50, which move the
  // Leader's APE by 0.1 % (36.90 m after 15, 36.87 m after 50) for 70 s more.
  double full_function_tolerance = 1e-3;
  int full_threads = 2;  // Jacobians in parallel (the linear solve is CHOLMOD's, one thread)
};

struct Keyframe {
  double stamp_s = 0.0;
  std::array<double, 7> pose{};        // p (3), q (x y z w)
  std::array<double, 9> speed_bias{};  // v (3), bg (3), ba (3)
  Pose3 Pose() const;
  void SetPose(const Pose3& p);
};

struct RangeObservation {
  double range_m = 0.0;
  Pose3 reference;            // the other robot's estimate as it was broadcast, held constant
  double reference_stamp_s = 0.0;  // when the reference sent it (for joint smoothing)
  bool this_is_leader = true; // the pan pivot is on the Leader
};

struct SolveReport {
  bool usable = true;
  bool degenerate = false;
  std::string message;
  int iterations = 0;
  double final_cost = 0.0;
  double seconds = 0.0;
};

class RobotGraph {
 public:
  RobotGraph(const StampedPose& initial, const GraphSettings& settings,
             const ImuNoise& noise);

  // A new keyframe after `pre` and the wheel displacement measured in the previous keyframe's
  // body frame. stationary: the robot stood still over the whole interval.
  void AddKeyframe(double stamp_s, std::shared_ptr<const ImuPreintegration> pre,
                   const Eigen::Vector3d& displacement_in_previous, double travel_m,
                   bool stationary);
  void AddRange(int keyframe, const RangeObservation& range, const Eigen::Vector3d& body_p_pivot,
                double target_radius_m);
  void AddGps(int keyframe, const GpsFix& fix, const Eigen::Vector3d& body_p_antenna);

  SolveReport SolveWindow();
  SolveReport SolveAll();
  // Both robots' graphs in one problem: range factors join the mover's keyframe and the
  // reference robot's keyframe standing at that time, both free (mission-end smoothing).
  static SolveReport SolveJointly(RobotGraph& leader, RobotGraph& follower);

  int Size() const { return static_cast<int>(keyframes_.size()); }
  const Keyframe& At(int i) const { return keyframes_[i]; }
  const Keyframe& Last() const { return keyframes_.back(); }
  int RangeCount() const { return static_cast<int>(ranges_.size()); }
  long MarginalisationFallbacks() const { return marginal_fallbacks_; }
  int RangesGated() const { return ranges_gated_; }

 private:
  struct Link {
    std::shared_ptr<const ImuPreintegration> pre;
    Eigen::Vector3d displacement;
    double travel_m = 0.0;
    bool stationary = false;
  };
  struct RangeRecord {
    int keyframe;
    RangeObservation obs;
    Eigen::Vector3d pivot;
    double target_radius;
    std::array<double, 7> reference_block;
  };
  struct GpsRecord {
    int keyframe;
    GpsFix fix;
    Eigen::Vector3d lever;
  };
  SolveReport Solve(int first, int max_iterations, bool full = false);
  // The prior that marginalising keyframes < k leaves on keyframe k (see marginal_prior_factor.h),
  // from the prior on k - 1 and the factors at k - 1.
  void UpdateMarginal(int k);
  void ReanchorMarginal();
  // Adds keyframes [first, end) and their factors; ranges against constant references only if
  // constant_ranges. Returns false (with the report filled) for a degenerate graph.
  bool AddToProblem(ceres::Problem& problem, int first, ceres::Manifold* manifold,
                    bool constant_ranges, SolveReport* report);
  int KeyframeAtOrBefore(double stamp_s) const;
  void AddStartPrior(ceres::Problem& problem, Keyframe& k0) const;
  void AddMarginalPrior(ceres::Problem& problem, Keyframe& k) const;
  struct Link;
  void AddLink(ceres::Problem& problem, const Link& link, Keyframe& a, Keyframe& b) const;

  GraphSettings settings_;
  ImuNoise noise_;
  std::array<double, 7> prior_pose_{};
  std::array<double, 9> prior_speed_bias_{};
  std::vector<Keyframe> keyframes_;
  std::vector<Link> links_;  // links_[k] joins keyframe k and k + 1
  std::vector<RangeRecord> ranges_;
  std::vector<GpsRecord> gps_;
  int ranges_gated_ = 0;
  struct MarginalPrior {
    int keyframe = -1;
    std::array<double, 7> pose{};
    std::array<double, 9> speed_bias{};
    Eigen::Matrix<double, 15, 15> sqrt_information = Eigen::Matrix<double, 15, 15>::Zero();
  };
  MarginalPrior marginal_;
  long marginal_fallbacks_ = 0;  // windows that had to hold their oldest keyframe fixed
};

}  // namespace pipeslam
