// One robot's factor graph over keyframes (paper, section 2.3; Fig. 10): a prior on the first
// keyframe (the surveyed start), IMU pre-integration and wheel odometry factors between
// consecutive keyframes, a standstill factor across a stop (a reference robot adds no drift
// while it stands), ultrasonic range factors to the other robot's pose while this robot is the
// mover, and GPS priors near the openings. The graph keeps its measurements, so it can be
// solved over a sliding window (online) or whole (smoothing) at any time.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/types.h"

namespace ceres {
class Problem;
class Manifold;
}  // namespace ceres
#include "estimation/straight_line.h"
#include "estimation/range_target.h"
#include "estimation/imu_preintegration.h"

namespace pipeslam {

struct GraphSettings {
  double prior_position_sigma_m = 0.01;
  double prior_rotation_sigma_rad = 0.002;
  double prior_velocity_sigma_m_s = 0.01;
  double prior_gyro_bias_sigma = 1e-3;
  double prior_accel_bias_sigma = 1e-2;
  // The wheels' noise (mission/estimator_settings.cpp derives it from the encoder and slip models).
  // Along the body axis: a density on a straight; on a bend (the link turns more than
  // odometry_turn_rad_per_m per metre of travel) the outer wheel slips and the sigma grows by
  // odometry_turn_sigma_ratio of the link's travel.
  double odometry_sigma_per_sqrt_m = 0.01;
  double odometry_turn_rad_per_m = 0.1;
  double odometry_turn_sigma_ratio = 0.0;
  // What a bend puts sideways holds over the whole bend: a turning link's share is counted once
  // for each link of a bend of this angle (the estimator does not know the network's bends).
  double odometry_nominal_bend_rad = M_PI / 2.0;
  // Sideways and vertically a differential drive does not move: a small constant, and on a
  // turning link odometry_sideways_turn_ratio of its travel times its turn (rad).
  double odometry_sideways_sigma_m = 0.005;
  double odometry_sideways_turn_ratio = 0.0;
  double odometry_scale_sigma = 0.0014;      // the tyres' radius tolerance, two wheels averaged
  // The wall factor's offset rows (the axis's position across it). Off by default: a straight
  // that runs through a junction where the grade changes is one line landmark for two pipes,
  // and the rows pull the robot onto that averaged line (the README has the measurements).
  // Without them a straight observes its direction only, its line's position across the axis
  // held where its first sweep put it.
  bool wall_offset = false;
  // The biases' process, when it is a Gauss-Markov one about a turn-on constant: the full
  // smoothing then carries the biases by it, the constant one state of the whole mission
  // (factors/bias_process_factor.h). The window keeps the pre-integration's random walk,
  // which over its few seconds has the same spectrum.
  BiasProcess bias_process;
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
  // Full smoothing runs to convergence: a fix at the far end has to bend the whole chain, and
  // the iterations that do so each lower the cost by little once the fixes are met.
  // (robot_graph_test's 2 km chain with a fix at each end shows what an early stop leaves.)
  int max_iterations_full = 50;
  double full_function_tolerance = 1e-10;
  double full_parameter_tolerance = 1e-10;
  // ... but it is converged once an accepted step moves no keyframe by more than this, or a
  // step is refused after one that moved none by ten times it. The relative tolerances alone
  // keep going through a tail where the cost changes in its seventh digit, each step moving a
  // few keyframes by millimetres and shrinking by a third, and each a linear solve of the whole
  // mission.
  double full_converged_step_m = 1e-3;
  int full_threads = 2;  // residuals and Jacobians in parallel
  // The full smoothings' linear solves by our block Cholesky (block_levenberg_marquardt.h)
  // rather than by Ceres with CHOLMOD.
  // (kunming seed 1's cooperative smoothing 13.7 -> 6.2 s, the same ten iterations; the README
  // has the figures.) `pipeslam bench estimator --full-solver ceres` gives Ceres' for comparison.
  bool full_block_cholesky = true;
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
  // Where this (the moving) robot was at the reading, in its keyframe's body frame: at the
  // keyframe itself, or its wheels' displacement and its gyro's rotation since (a reading
  // between two keyframes).
  Eigen::Vector3d mover_p = Eigen::Vector3d::Zero();
  Eigen::Quaterniond mover_q = Eigen::Quaterniond::Identity();
};

struct SolveReport {
  bool usable = true;
  std::optional<Eigen::Matrix3d> newest_position_covariance;  // SolveWindow(true) only
  bool degenerate = false;
  std::string message;
  int iterations = 0;
  double final_cost = 0.0;
  double seconds = 0.0;
  // The solving thread's own CPU time over the same span: unlike `seconds`, not stretched
  // while other threads hold the cores.
  double thread_cpu_seconds = 0.0;
  // Where the solve's time went (Ceres' summary): the preprocessor (ordering, the symbolic
  // factorisation), evaluating residuals and Jacobians, and the linear solves.
  double preprocessor_s = 0.0, residual_s = 0.0, jacobian_s = 0.0, linear_solver_s = 0.0;
};

// The wheel odometry factor's sigmas for a link of this travel and turn (1-sigma, metres):
// along the body axis, and sideways / vertically.
struct WheelSigmas {
  double along_m = 0.0, sideways_m = 0.0;
};
WheelSigmas WheelOdometrySigmas(const GraphSettings& settings, double travel_m, double turn_rad);

class RobotGraph {
 public:
  RobotGraph(const StampedPose& initial, const GraphSettings& settings,
             const ImuNoise& noise);

  // A new keyframe after `pre` and the wheel displacement measured in the previous keyframe's
  // body frame. stationary: the robot stood still over the whole interval.
  void AddKeyframe(double stamp_s, std::shared_ptr<const ImuPreintegration> pre,
                   const Eigen::Vector3d& displacement_in_previous, double travel_m,
                   bool stationary);
  bool AddRange(int keyframe, const RangeObservation& range, const Eigen::Vector3d& body_p_pivot,
                const RangeTarget& target);
  // body_p_antenna: where the antenna was, in this keyframe's body frame, when the fix was taken
  // (the mounting lever less the travel since); extra_sigma_m: that travel's uncertainty.
  void AddGps(int keyframe, const GpsFix& fix, const Eigen::Vector3d& body_p_antenna,
              double extra_sigma_m = 0.0);
  // An orientation reported by the IMU (the `paper` preset's Gazebo IMU).
  void AddAttitude(int keyframe, const Eigen::Quaterniond& world_q_body, double sigma_rad);
  // A straight pipe's axis as a line landmark (factors/pipe_axis_factor.h), first seen by the
  // sweep at this keyframe (its axis and a point on it, in the body frame): placed in the
  // world from the keyframe's estimate. Returns the straight's id; the opening sweep still
  // needs AddPipeAxis.
  int AddStraight(int keyframe, const Eigen::Vector3d& axis, const Eigen::Vector3d& point);
  // The straight's axis seen by the sweep at this keyframe (axis and point in its body frame);
  // sigma_dir_up_rad for the direction's vertical row (<= 0: nothing).
  void AddPipeAxis(int keyframe, int straight, const Eigen::Vector3d& axis,
                   const Eigen::Vector3d& point, double sigma_dir_rad, double sigma_dir_up_rad,
                   double sigma_off_m);
  // This robot on the invert line of another graph's straight: through that graph's keyframe
  // `anchor` (held at anchor_pose in the window, free in the joint smoothing) along the
  // straight's line (held at `line` in the window, the other graph's landmark jointly).
  void AddPipeLine(int keyframe, int anchor, const Pose3& anchor_pose, int straight,
                   const StraightFrame& frame, const std::array<double, 4>& line,
                   double sigma_across_m, double sigma_up_m);
  const StraightFrame& StraightFrameOf(int straight) const { return straights_[straight].frame; }
  const std::array<double, 4>& StraightLine(int straight) const { return straights_[straight].line; }
  // The straight's direction and a point on its axis, in the world, at the current estimate.
  std::pair<Eigen::Vector3d, Eigen::Vector3d> StraightInWorld(int straight) const;

  // with_covariance: also the newest keyframe's position covariance in the window (for NEES).
  SolveReport SolveWindow(bool with_covariance = false);
  // Every keyframe, after BendTowardsFixes. A solution whose wheels' scale error is beyond
  // kScaleBasinSigmas of its prior is a wrong basin: solved again from the same start with the
  // scale held first, then freed (the report's message says so; report.json lists it under
  // the estimator's "problems").
  SolveReport SolveAll();
  static constexpr double kScaleBasinSigmas = 20.0;
  // A dead-reckoned chain that reaches a fix hundreds of metres off, its heading drifted, is a
  // problem Levenberg-Marquardt often ends in the wrong basin of (the wheels' scale far off, the
  // path folded). This first turns the chain after its first fix about the vertical, by an
  // angle growing linearly in time (what a constant gyro bias leaves), so that the bearing from
  // the first fix to the last one is met. Nothing is done within 1 m of the last fix, or when
  // the bend would not bring the estimate nearer to it. Returns the last angle applied (rad).
  double BendTowardsFixes();
  // Both robots' graphs in one problem: range factors join the mover's keyframe and the
  // reference robot's keyframe standing at that time, both free (mission-end smoothing).
  static SolveReport SolveJointly(RobotGraph& leader, RobotGraph& follower);

  int Size() const { return static_cast<int>(keyframes_.size()); }
  const Keyframe& At(int i) const { return keyframes_[i]; }
  const Keyframe& Last() const { return keyframes_.back(); }
  int RangeCount() const { return static_cast<int>(ranges_.size()); }
  long MarginalisationFallbacks() const { return marginal_fallbacks_; }
  int RangesGated() const { return ranges_gated_; }
  double OdometryScaleError() const { return odometry_scale_[0]; }
  // The full smoothing's turn-on biases [gyro (rad/s), accel (m/s^2)]; zero before one ran or
  // when the biases' process is not known.
  const std::array<double, 6>& TurnOnBias() const { return turn_on_bias_; }
  bool TurnOnBiasEstimated() const { return turn_on_bias_estimated_; }
  // The IMU's rotation residual Log(dR(bg_i)^T R_i^T R_j) over every standstill link, at the
  // current estimate: what the gyro integrated while the wheels say the robot stood.
  std::vector<double> StandstillRotationResiduals() const;
  // The window prior's information matrix (S^T S) on keyframe MarginalKeyframe(), in the
  // tangent [p, full-angle rotation (left), v, bg, ba]; -1 when there is none.
  int MarginalKeyframe() const { return marginal_.keyframe; }
  Eigen::Matrix<double, 15, 15> MarginalInformation() const;

 private:
  friend class JointWindow;  // the cooperative window over both robots' graphs
  struct Link {
    std::shared_ptr<const ImuPreintegration> pre;
    Eigen::Vector3d displacement;
    double travel_m = 0.0;
    bool stationary = false;
  };
  struct RangeRecord {
    int keyframe;
    RangeObservation obs;
    // The factor's pivot and Follower centre (factors/range_factor.h), the mover's lever in them.
    Eigen::Vector3d pivot, centre;
    RangeTarget target;
    std::array<double, 7> reference_block;
    // Its range factor (robust: Cauchy) between the measuring robot's pose `self` and the
    // reference's `other`, in the factor's (Leader, Follower) order. Either block may be held
    // constant by the caller.
    void AddTo(ceres::Problem& problem, double* self, double* other, double sigma_m,
               double loss_scale) const;
  };
  struct GpsRecord {
    int keyframe;
    GpsFix fix;
    Eigen::Vector3d lever;
    double extra_sigma_m;
  };
  struct StraightRecord {
    int first_keyframe;  // the sweep that opened it
    StraightFrame frame;
    std::array<double, 4> line{};  // the parameter block (pipe_axis_factor.h)
  };
  struct AxisRecord {
    int keyframe, straight;
    Eigen::Vector3d axis, point;
    double sigma_dir, sigma_dir_up, sigma_off;
  };
  struct LineRecord {
    int keyframe, anchor, straight;  // the anchor and the straight are the other graph's
    std::array<double, 7> anchor_block;
    StraightFrame frame;
    std::array<double, 4> line_block;
    double sigma_across, sigma_up;
  };
  struct AttitudeRecord {
    int keyframe;
    Eigen::Quaterniond world_q_body;
    double sigma_rad;
  };
  SolveReport Solve(int first, int max_iterations, bool full = false, bool with_covariance = false,
                    const std::function<bool()>& abandon = {});
  // The prior that marginalising keyframes < k leaves on keyframe k (see marginal_prior_factor.h),
  // from the prior on k - 1 and the factors at k - 1.
  void UpdateMarginal(int k);
  // The measurements that sit on keyframe k alone (ranges against constant references, GPS,
  // attitude). manifold: the pose manifold the problem's blocks use.
  // first: the oldest keyframe the problem may change (older anchors are held constant).
  // with_ranges: also the factors against the other robot's poses held constant.
  void AddUnaryFactors(ceres::Problem& problem, int k, Keyframe& kf, ceres::Manifold* manifold,
                       bool with_ranges, int first);
  struct Unary {  // indices into the record lists of the factors on one keyframe
    std::vector<int> ranges, gps, attitudes, axes, lines;
  };
  Unary& UnaryAt(int keyframe);
  // Holds the odometry scale error constant, or frees it with its prior.
  void HoldOrEstimateOdometryScale(ceres::Problem& problem, bool estimate) const;
  // Adds keyframes [first, end) and their factors; ranges against constant references only if
  // constant_ranges. Returns false (with the report filled) for a degenerate graph.
  // full: a whole-mission smoothing (the biases by their process, when it is known).
  bool AddToProblem(ceres::Problem& problem, int first, ceres::Manifold* manifold,
                    bool constant_ranges, SolveReport* report, bool full = false);
  bool BiasByProcess(bool full, int first) const {
    return full && first == 0 && settings_.bias_process.Valid();
  }
  int KeyframeAtOrBefore(double stamp_s) const;
  void AddStartPrior(ceres::Problem& problem, Keyframe& k0, bool bias_by_process = false) const;
  void AddMarginalPrior(ceres::Problem& problem, Keyframe& k) const;
  struct Link;
  void AddLink(ceres::Problem& problem, const Link& link, Keyframe& a, Keyframe& b,
               bool bias_by_process = false) const;
  // The lines' values, to put back after a failed solve (SolveChecked does the keyframes).
  std::vector<std::array<double, 4>> StraightLines() const;
  void RestoreStraightLines(const std::vector<std::array<double, 4>>& lines);
  // The straight's line as a parameter block (its position held when wall_offset is off).
  double* AddStraightBlock(ceres::Problem& problem, int straight);

  GraphSettings settings_;
  ImuNoise noise_;
  std::array<double, 7> prior_pose_{};
  std::array<double, 9> prior_speed_bias_{};
  std::vector<Keyframe> keyframes_;
  std::vector<Link> links_;  // links_[k] joins keyframe k and k + 1
  std::vector<RangeRecord> ranges_;
  std::vector<GpsRecord> gps_;
  std::vector<AttitudeRecord> attitudes_;
  std::vector<StraightRecord> straights_;
  std::vector<AxisRecord> axes_;
  std::vector<LineRecord> lines_;
  int ranges_gated_ = 0;
  struct MarginalPrior {
    int keyframe = -1;
    std::array<double, 7> pose{};
    std::array<double, 9> speed_bias{};
    Eigen::Matrix<double, 15, 15> sqrt_information = Eigen::Matrix<double, 15, 15>::Zero();
    Eigen::Matrix<double, 15, 1> offset = Eigen::Matrix<double, 15, 1>::Zero();
  };
  MarginalPrior marginal_;
  // The wheels' scale error k (wheel_odometry_factor.h): constant in the window, estimated by
  // the full smoothing. Mutable: problems built by const members point at it.
  mutable std::array<double, 1> odometry_scale_ = {0.0};
  // The IMU's turn-on biases [gyro, accel] (settings_.bias_process): estimated by the full
  // smoothing only. Mutable as the scale.
  mutable std::array<double, 6> turn_on_bias_{};
  bool turn_on_bias_estimated_ = false;
  std::vector<Unary> unary_;  // per keyframe
  bool estimate_scale_ = true;  // SolveAll's first pass holds it
  long marginal_fallbacks_ = 0;  // windows that had to hold their oldest keyframe fixed
};

}  // namespace pipeslam
