// The pose between a trajectory's keyframes, along the robot's own motion instead of a straight
// line in time. A creeping robot is not uniform between two keyframes: it stands, starts, and
// turns a corner within one interval, so a sweep fired in it and placed by linear interpolation
// (pose_interpolation.h) lands off the path it was fired from; in a room, whose walls are metres
// away, that alone ghosted 2 % of the map rebuilt from the true keyframes (README, stop 39).
//
// The motion comes from the robot's gyro and wheel ticks, integrated as the estimator does (the
// gyro held from one sample to the next, each tick's travel along the heading halfway through
// it) into one dense dead-reckoned track D. Between keyframes i and j, at time t:
//   delta(t) = D(t_i)^-1 D(t)                       the motion since keyframe i
//   rotation  R(t) = Exp(a Log(R_j (R_i dR(t_j))^T)) R_i dR(t),   a = (t - t_i) / (t_j - t_i)
//   position  p(t) = p_i + R_i dp(t) + b (p_j - p_i - R_i dp(t_j)),  b = travel fraction
// so the shape is the sensors' and its ends are the keyframes'. A constant gyro bias leaves a
// rotation error linear in time, which the first correction takes out exactly; the wheels'
// scale error grows with travel, hence the travel fraction for the position (the time fraction
// when the robot stood). Not modelled: the sensors' noise within one interval (sub-millimetre
// over a keyframe spacing of 0.25 m). Where no motion was seen for an interval (a trajectory
// fed no measurements, or samples forgotten) it falls back to the linear interpolation.
//
// Fed through the MeasurementSink (live, or a recording replayed); only `robot`'s IMU and wheel
// ticks are used. The keyframes are the final ones (the smoothed trajectory).
#pragma once

#include <Eigen/Geometry>
#include <optional>
#include <utility>
#include <vector>

#include "core/measurement_sink.h"
#include "core/robot_calibration.h"
#include "core/types.h"

namespace pipeslam {

class ShapedTrajectory final : public IgnoringSink {
 public:
  ShapedTrajectory(RobotId robot, const RobotCalibration& calibration);
  // Sorted by stamp, not empty; before PoseAt(), KeepOnlyAround(), Complete() and ForgetBefore().
  // The motion may be heard before (a live mission, whose keyframes are final only at its end).
  void SetKeyframes(std::vector<StampedPose> keyframes);

  // Keep the motion only where a pose will be asked for: around these spans [from, to] (a
  // map's sweeps), extended to the keyframes around them. Without it all is kept (64 bytes a
  // wheel tick: 89 MB for kunming's Leader).
  void KeepOnlyAround(std::vector<std::pair<double, double>> spans_s);

  void OnImu(RobotId robot, const ImuSample& sample) override;
  void OnWheelTicks(RobotId robot, const WheelTicks& ticks) override;

  // Whether a pose at stamp_s can be shaped yet: the motion has been heard past the keyframe
  // after it (or Finish() was called).
  bool Complete(double stamp_s) const;
  // No more measurements will come.
  void Finish() { finished_ = true; }
  // Frees the motion that only poses before stamp_s need: everything before the keyframe at or
  // before stamp_s. Poses at earlier stamps are interpolated linearly afterwards.
  void ForgetBefore(double stamp_s);

  Pose3 PoseAt(double stamp_s) const;

  long ShapedQueries() const { return shaped_; }
  long LinearQueries() const { return linear_; }
  const std::vector<StampedPose>& Keyframes() const { return keyframes_; }

 private:
  struct Sample {  // D at a wheel tick (from the first tick heard)
    double stamp_s;
    double travel_m;
    Eigen::Quaternionf q;  // float: 1e-7 rad
    Eigen::Vector3d p;     // double: kunming's 4 km in float would be 0.5 mm steps
  };
  // D at stamp_s, interpolated between the samples around it; nullopt outside them.
  std::optional<Sample> MotionAt(double stamp_s) const;
  // The interval ending at keyframe j (cached: a sweep's columns ask for the same one in turn).
  struct Interval {
    std::size_t j = 0;
    std::size_t first = 0, count = 0;  // the samples it was computed from
    bool shaped = false;
    Eigen::Quaterniond motion_q_inv =
        Eigen::Quaterniond::Identity();                  // D(t_i)'s rotation, inverted
    Eigen::Vector3d motion_p = Eigen::Vector3d::Zero();  // D(t_i)'s position
    double travel_i_m = 0.0, travel_m = 0.0;
    Eigen::Quaterniond correction = Eigen::Quaterniond::Identity();  // world frame, at keyframe j
    Eigen::Vector3d miss = Eigen::Vector3d::Zero();                  // world frame, at keyframe j
  };
  const Interval& IntervalAt(std::size_t j) const;
  bool Wanted(double stamp_s) const;
  void IntegrateGyroTo(double stamp_s);

  RobotId robot_;
  double metres_per_tick_;
  std::vector<StampedPose> keyframes_;
  std::vector<std::pair<double, double>> keep_;  // merged windows; empty: keep all
  bool keep_all_ = true;
  std::vector<Sample> samples_;
  std::size_t first_ = 0;  // samples_ before it are forgotten
  // The integration: the gyro held from each sample to the next, cut at the ticks.
  std::optional<ImuSample> last_imu_;
  double imu_until_s_ = 0.0;
  std::optional<WheelTicks> last_ticks_;
  Eigen::Quaterniond rotation_ = Eigen::Quaterniond::Identity();
  Eigen::Vector3d position_ = Eigen::Vector3d::Zero();
  double travel_m_ = 0.0;
  double heard_until_s_ = -1e300;
  bool finished_ = false;
  mutable Interval interval_;
  mutable long shaped_ = 0;
  mutable long linear_ = 0;
};

}  // namespace pipeslam
