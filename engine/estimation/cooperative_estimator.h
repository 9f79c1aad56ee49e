// The cooperative estimator (paper, section 2.3): one factor graph per robot, fed through the
// MeasurementSink. Keyframes follow the wheel odometry (the paper's master frequency): every
// keyframe_spacing_m of travel, on the ultrasonic clock so ranges fall on keyframes, and at
// each stop. The mover of the current creep stage gets a range factor per keyframe against the
// reference robot's pose as the link delivered it; the reference, standing, gets a standstill
// link. Each new keyframe is solved over a sliding window (online, for the controllers); the
// whole trajectory (both robots in one problem) is smoothed after a GPS fix and at the end.
//
// With `cooperative = false` the same graphs take no ranges: the paper's IMU + Odom baseline.
//
// Online window: the keyframes that leave the window are marginalised into a Gaussian prior
// on the window's oldest keyframe (exact for this chain-shaped graph, up to linearisation);
// the full smoothing afterwards uses every measurement.
#pragma once

#include <array>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <vector>

#include "core/measurement_checks.h"
#include "core/measurement_sink.h"
#include "core/pose_provider.h"
#include "core/robot_calibration.h"
#include "estimation/pipe_axis_fit.h"
#include "estimation/robot_graph.h"

namespace pipeslam {

struct EstimatorSettings {
  GraphSettings graph;
  ImuNoise imu;
  double keyframe_spacing_m = 0.25;
  // Every range reading of the mover's motion, not only those at its keyframes' stamps: a
  // reading between two keyframes joins the one before it, its lever the wheels' displacement
  // and the gyro's rotation since (factors/range_factor.h). The datasheet's noise is per
  // reading; the ranges' clock (10 Hz) gives some nine readings a keyframe at creep speed
  // (kunming seed 1: 232 162 range factors against 23 637 at the keyframes alone).
  bool ranges_between_keyframes = true;
  double still_after_s = 0.3;
  bool cooperative = true;
  bool smooth_after_gps = true;
  bool use_imu_orientation = false;  // attitude priors from an IMU that reports orientation
  // Fixes heard after the robot has driven this far are not used (the ablation's "as the paper
  // had it" run: the mission then ended on the raw odometer, short of the exit's reception).
  double gps_max_travel_m = 1e18;
  // A GPS fix is attached to the next keyframe if the robot drove less than this since it.
  double gps_attach_travel_m = 0.5;
  double gps_travel_sigma_ratio = 0.01;  // the odometry's uncertainty over that travel
  // The range gate re-anchors on readings that agree with each other when the one it is
  // anchored on was never confirmed (an outlier opened the stage).
  int gate_recovery_readings = 2;
  // Heading and lateral position from the pipe wall (factors/pipe_axis_factor.h): the Leader's
  // sweeps tied to the straight they are in, the Follower to the same straights' lines. Off:
  // the paper's design (no laser matching).
  bool wall_factor = true;
  PipeAxisFitSettings axis_fit;
  double axis_new_straight_rad = 0.01;   // a sweep's axis this far from the straight's opens a new one
  // Refused sweeps over more travel than this end the straight, however parallel the pipe
  // beyond: the fit did not see one straight pipe there (a junction), and the node's pipes
  // become straights of their own. One line through both holds the robot's pitch to their mean
  // slope where the grade changes at the node; two lines lose the heading's tie across it,
  // which the gyro must carry over the refused stretch. Off (infinite) by default: see the
  // README for what each costs on simple-pipe and kunming.
  double axis_gap_new_straight_m = std::numeric_limits<double>::infinity();
  double axis_sigma_inflation = 2.0;     // on the fit's own sigmas (unmodelled: motion, ovality)
  double axis_min_direction_sigma_rad = 2e-4, axis_min_offset_sigma_m = 3e-3;
  // Where a bend or a junction refuses the whole sweep, the half of it that looks along
  // straight pipe still ties the Leader to its straight (pipe_axis_fit.h: PipeAxisPart), so the
  // gyro alone carries the heading over the bend itself rather than over max_range_m each side.
  bool axis_half_sweeps = true;
  // The Follower is on the Leader's straight once the Leader has driven this far in it (the
  // creep's D_max cap plus a margin).
  double line_after_leader_travel_m = 3.5;
  double line_sigma_across_m = 0.05, line_sigma_up_m = 0.01;
  // The online window over both robots at once (estimation/joint_window.h): the standing
  // reference a state of the mover's window rather than a constant, the wheels' scale errors
  // estimated. Off: each robot's own window against the other's broadcast pose.
  bool joint_window = true;
  int standing_window_keyframes = 2;  // the standing robot's newest keyframes in it
  int nees_every = 50;  // keyframes per robot between covariance samples (0: none)
};

struct EstimatorStats {
  long keyframes = 0;
  long window_solves = 0;
  long failed_solves = 0;
  long degenerate_solves = 0;
  long range_factors = 0;
  long range_factors_between_keyframes = 0;  // of them, readings taken between two keyframes
  long ranges_reference_moving = 0;  // readings not used: the reference had not come to rest
  long ranges_gated = 0;        // disagreed with the last range plus the mover's travel
  long gate_recoveries = 0;     // the gate re-anchored after an unconfirmed (outlier) anchor
  long ranges_inconsistent = 0; // the two robots' estimates could not explain them
  long marginalisation_fallbacks = 0;
  // Ranges and pipe lines that reached the joint window after their keyframe had left it.
  long window_factors_dropped = 0;
  long gps_factors = 0;
  long gps_fixes_dropped = 0;   // taken too far (in travel) from any keyframe
  long attitude_factors = 0;
  long axis_sweeps = 0;          // Leader sweeps the pipe axis fit was tried on
  long axis_refused = 0;         // not one straight pipe (bends, junctions, rooms)
  long axis_factors = 0;
  long axis_half_sweeps = 0;  // of them, from half a sweep next to a bend or a junction
  // The Leader's longest travel between two wall factors after the first: how far the gyro
  // alone carried the heading (at the entry, over bends, junctions, openings).
  double axis_longest_gap_m = 0.0;
  long axis_straights = 0;       // straights opened
  long line_factors = 0;         // Follower keyframes on a straight's line
  std::map<RobotId, double> odometry_scale_error;  // k per robot after the final smoothing
  // The IMU's turn-on biases [gyro (rad/s), accel (m/s^2)] per robot after the final
  // smoothing, where it carried the biases by their process (GraphSettings::bias_process).
  std::map<RobotId, std::array<double, 6>> turn_on_bias;
  std::vector<std::string> axis_refusals;  // first few reasons
  // The online window's own uncertainty, sampled every nees_every keyframes of each robot: the
  // newest keyframe's estimate and position covariance (the evaluation pairs them with truth).
  struct CovarianceSample {
    RobotId robot;
    StampedPose estimate;
    Eigen::Matrix3d position_covariance;
  };
  std::vector<CovarianceSample> covariance_samples;
  // The gyro's rotation over standstills at the final estimate (what the wheels say was none).
  double standstill_rotation_rms_rad = 0.0;
  long standstill_links = 0;
  std::vector<double> window_solve_ms;      // wall time of each window solve
  std::vector<double> window_solve_cpu_ms;  // the estimator thread's CPU time in it
  long full_smoothings = 0;
  double full_smoothing_s = 0.0;   // all of them, the mission-end one included
  double final_smoothing_s = 0.0;  // the mission-end one
  SolveReport final_smoothing;     // its solve: iterations and where the time went
  std::vector<std::string> problems;  // first few failure messages (and wrong basins re-solved)
  RefusedMeasurements refused;        // at the door: NaN, infinity, impossible magnitudes
};

class JointWindow;

class CooperativeEstimator final : public MeasurementSink, public PoseProvider {
 public:
  CooperativeEstimator(const RobotCalibration& calibration, const EstimatorSettings& settings);
  ~CooperativeEstimator() override;
  void AddRobot(RobotId robot, const StampedPose& initial);

  void OnImu(RobotId robot, const ImuSample& sample) override;
  void OnWheelTicks(RobotId robot, const WheelTicks& ticks) override;
  void OnRange(const RangeReading& reading) override;
  void OnGps(RobotId robot, const GpsFix& fix) override;
  void OnLidar(const LidarScan& scan) override;
  void OnBroadcast(RobotId to, const BroadcastMessage& message) override;
  void OnStage(const StageEvent& event) override;

  std::optional<StampedPose> Estimate(RobotId robot) const override;

  // Full smoothing of every robot's whole trajectory.
  void Finish();
  std::vector<StampedPose> Smoothed(RobotId robot) const;
  const std::vector<StampedPose>& Online(RobotId robot) const;
  const EstimatorStats& Stats() const { return stats_; }

 private:
  struct Robot;
  // Where a robot was at a tick of the ranges' clock (a reading is taken there): the keyframe
  // then newest and the robot's pose in its body frame (the identity at a keyframe's own
  // stamp), for the reading whenever it arrives.
  struct RangeSlot {
    int keyframe = -1;
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
    double travel_m = 0.0;    // the robot's total travel then, for the gate
    bool at_keyframe = true;  // the tick closed the keyframe (p, q the identity)
  };
  void MaybeKeyframe(Robot& r, const WheelTicks& ticks);
  void RecordRangeSlot(Robot& r, double stamp_s, bool at_keyframe);
  void AttachEarlyRange(Robot& r, double stamp_s);
  // Closes the interval up to stamp_s as a new keyframe (unary factors attached, window solved).
  void CloseKeyframe(Robot& r, double stamp_s, bool stationary);
  bool AttachGps(Robot& r);  // pending fixes onto the newest keyframe; true if any
  void AttachAttitude(Robot& r, double stamp_s);
  bool Plausible(Robot& r, double range_m,
                 double travel_m);  // travel_m: the mover's at the reading
  // Needs heard_[r.id]: the mover's range factor against the reference as it was broadcast.
  void AddRangeFactor(Robot& r, const RangeSlot& slot, double range_m);
  // The stage's mover, whose keyframes the ranges join: the Leader extends, the Follower
  // contracts. None outside the cooperative mission.
  Robot* RangeMover();
  // A range taken at stamp_s joins the mover's keyframe at that stamp, or the one before it
  // with where the mover was then (ranges_between_keyframes), whichever of the reading and the
  // tick reached the estimator first (if heard and plausible).
  void AttachRange(Robot& mover, double stamp_s, double range_m);
  void Record(const SolveReport& report, bool window);
  // The window after r's new keyframe: the joint window when cooperative (and asked for).
  SolveReport SolveWindow(Robot& r, bool with_covariance);
  // Full smoothing: both robots jointly when cooperative, else each robot's whole graph.
  void SmoothAll();

  RobotCalibration calibration_;
  EstimatorSettings settings_;
  std::map<RobotId, std::unique_ptr<Robot>> robots_;
  std::unique_ptr<JointWindow> joint_;
  CreepStage stage_ = CreepStage::kStartup;
  long stage_count_ = 0;
  std::optional<RangeReading> last_range_;             // the Leader's own readings
  std::map<double, float> relayed_ranges_;             // the Follower's, by measurement time
  std::optional<BroadcastMessage> heard_[kRobotCount];  // latest pose heard by each robot
  EstimatorStats stats_;
  double last_gps_keyframe_s_ = -1e9;  // mission time of the last keyframe with a GPS fix
  // An opening is behind the robots once this long passed without a fix; a fix after such a gap
  // is a new opening's, whose full smoothing is then due.
  static constexpr double kOpeningGapS = 120.0;
  bool smoothing_due_ = false;
  struct Straight {  // the straight the Leader is in: the Leader graph's line landmark
    int anchor = -1;  // the keyframe of the sweep that opened it
    int id = -1;      // the landmark
    double leader_travel_at_anchor = 0.0;
    bool last_sweep_in_it = false;
    double last_whole_travel_m = 0.0;  // the Leader's travel at the straight's latest whole sweep
  };
  std::optional<Straight> straight_;
  // The beam table of the sweeps' layout (a world may change the LiDAR's channels or columns).
  std::optional<LidarBeamTable> beams_;
  double last_axis_refusal_travel_m_ = 0.0;  // the Leader's travel at the last refused sweep
  int last_axis_keyframe_ = -1;               // the Leader keyframe of the last wall factor
  double last_axis_travel_m_ = -1.0;          // the Leader's travel at it (-1: none yet)
  // A sweep's pipe axis in the body frame of the keyframe it is attached to, with its sigmas.
  struct AxisSighting {
    int keyframe = -1;
    double travel_m = 0.0;  // the Leader's travel at the sweep
    Eigen::Vector3d axis, point;
    double sigma_dir = 0.0, sigma_off = 0.0;
    bool half = false;     // half a sweep (pipe_axis_fit.h: PipeAxisPart)
    bool vouched = false;  // a half looking ahead whose wall a whole sweep saw straight
  };
  std::vector<AxisSighting> ahead_halves_;  // waiting for a whole sweep to vouch for their wall
  AxisSighting InKeyframe(const Robot& leader, const PipeAxisObservation& o,
                          bool half = false) const;
  bool AddAxisFactor(Robot& leader, const AxisSighting& s);  // false: its keyframe has one
  void OnHalfSweep(Robot& leader, const LidarScan& scan, const LidarBeamTable& beams);
  void PendAheadHalf(Robot& leader, const LidarScan& scan, const LidarBeamTable& beams);
  void VouchForAheadHalves(const Robot& leader, const AxisSighting& whole);
  void CommitAheadHalves(Robot& leader, const AxisSighting& whole);
  bool SeeTheSameAxis(const Robot& leader, const AxisSighting& half,
                      const AxisSighting& whole) const;
  void AttachLine(Robot& follower);
};

}  // namespace pipeslam
