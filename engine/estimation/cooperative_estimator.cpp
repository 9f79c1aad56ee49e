#include "estimation/cooperative_estimator.h"

#include "estimation/joint_window.h"

#include <algorithm>
#include <chrono>
#include <cmath>

namespace pipeslam {
namespace {

// One IMU sample held for dt seconds (cut at a wheel tick or at the next sample).
struct ImuSegment {
  Eigen::Vector3d gyro, accel;
  double dt;
};

}  // namespace

struct CooperativeEstimator::Robot {
  RobotId id;
  RobotGraph graph;
  // Integrated up to the last wheel tick; the IMU since then waits in `segments`, so that a
  // keyframe closed at a tick holds exactly the motion up to it.
  std::shared_ptr<ImuPreintegration> pre;
  std::vector<ImuSegment> segments;
  std::optional<ImuSample> last_imu;
  double imu_until_s = 0.0;  // the last sample's interval is cut here (a tick or the next sample)
  std::optional<WheelTicks> last_ticks;
  Eigen::Vector3d displacement = Eigen::Vector3d::Zero();  // in the last keyframe's body frame
  double travel_m = 0.0;       // this interval
  double total_travel_m = 0.0;
  double last_motion_s = 0.0;
  std::map<double, RangeSlot> range_slots;  // by the tick's stamp, the last few
  std::vector<StampedPose> online;
  struct PendingFix {
    GpsFix fix;
    double travel_at_fix;
  };
  std::vector<PendingFix> pending_gps;
  // The range gate: anchored on the last accepted reading of this creep stage.
  long gate_stage = -1;
  double gate_range_m = 0.0;
  double gate_travel_m = 0.0;
  int gate_support = 0;  // readings that agreed with the anchor's track (1: only the anchor)
  std::vector<std::pair<double, double>> gate_rejected;  // (range, travel) since the anchor

  Robot(RobotId id_, const StampedPose& initial, const EstimatorSettings& s)
      : id(id_), graph(initial, s.graph, s.imu), imu_until_s(initial.stamp_s),
        last_motion_s(initial.stamp_s) {
    NewInterval(s.imu);
    online.push_back(initial);
  }
  void NewInterval(const ImuNoise& noise) {
    const Keyframe& k = graph.Last();
    pre = std::make_shared<ImuPreintegration>(
        Eigen::Vector3d(k.speed_bias[3], k.speed_bias[4], k.speed_bias[5]),
        Eigen::Vector3d(k.speed_bias[6], k.speed_bias[7], k.speed_bias[8]), noise);
    displacement.setZero();
    travel_m = 0.0;
  }
  // Cuts the last sample's interval at t (a sample is held until the next one).
  void CutImuAt(double t) {
    if (!last_imu || t <= imu_until_s) return;
    const double from = std::max(imu_until_s, last_imu->stamp_s);
    if (t > from) {
      segments.push_back({last_imu->gyro_rad_s.cast<double>(), last_imu->accel_m_s2.cast<double>(), t - from});
    }
    imu_until_s = t;
  }
  void IntegrateSegments() {
    for (const ImuSegment& s : segments) pre->Integrate(s.gyro, s.accel, s.dt);
    segments.clear();
  }
};

CooperativeEstimator::CooperativeEstimator(const RobotCalibration& calibration,
                                           const EstimatorSettings& settings)
    : calibration_(calibration), settings_(settings) {}

CooperativeEstimator::~CooperativeEstimator() = default;

void CooperativeEstimator::AddRobot(RobotId robot, const StampedPose& initial) {
  robots_[robot] = std::make_unique<Robot>(robot, initial, settings_);
}

void CooperativeEstimator::OnImu(RobotId robot, const ImuSample& sample) {
  if (stats_.refused.Refuse(InvalidImu(sample), "IMU sample", sample.stamp_s)) return;
  const auto it = robots_.find(robot);
  if (it == robots_.end()) return;
  Robot& r = *it->second;
  r.CutImuAt(sample.stamp_s);
  r.last_imu = sample;
  r.imu_until_s = std::max(r.imu_until_s, sample.stamp_s);
}

void CooperativeEstimator::CloseKeyframe(Robot& r, double stamp_s, bool stationary) {
  r.graph.AddKeyframe(stamp_s, r.pre, stationary ? Eigen::Vector3d::Zero() : r.displacement,
                      stationary ? 0.0 : r.travel_m, stationary);
  RecordRangeSlot(r, stamp_s, true);
  ++stats_.keyframes;
  AttachAttitude(r, stamp_s);
  if (r.id == RobotId::kFollower) AttachLine(r);
}

void CooperativeEstimator::AttachLine(Robot& f) {
  if (!settings_.wall_factor || !settings_.cooperative || !straight_ || !straight_->last_sweep_in_it) return;
  const auto leader = robots_.find(RobotId::kLeader);
  if (leader == robots_.end()) return;
  const Robot& l = *leader->second;
  if (l.total_travel_m - straight_->leader_travel_at_anchor < settings_.line_after_leader_travel_m) return;
  // In the joint window the line runs through where the Leader stands now (a state of the
  // window, so the Follower's offset from it is relative); else through the straight's first
  // sweep, held.
  const int anchor = settings_.joint_window ? l.graph.Size() - 1 : straight_->anchor;
  f.graph.AddPipeLine(f.graph.Size() - 1, anchor, l.graph.At(anchor).Pose(),
                      straight_->id, l.graph.StraightFrameOf(straight_->id),
                      l.graph.StraightLine(straight_->id), settings_.line_sigma_across_m,
                      settings_.line_sigma_up_m);
  ++stats_.line_factors;
}

void CooperativeEstimator::OnLidar(const LidarScan& scan) {
  if (stats_.refused.Refuse(InvalidLidar(scan), "LiDAR sweep", scan.stamp_s)) return;
  if (!settings_.wall_factor || !settings_.cooperative) return;
  const auto it = robots_.find(RobotId::kLeader);
  if (it == robots_.end()) return;
  Robot& r = *it->second;
  ++stats_.axis_sweeps;
  const LidarBeamTable& beams = BeamTableFor(beams_, calibration_.lidar, scan.channels, scan.columns);
  const PipeAxisFitResult fit = FitPipeAxis(scan, beams, calibration_, settings_.axis_fit);
  const int k = r.graph.Size() - 1;
  if (!fit.axis) {
    ++stats_.axis_refused;
    if (stats_.axis_refusals.size() < 5) stats_.axis_refusals.push_back(fit.refused);
    if (straight_) straight_->last_sweep_in_it = false;
    last_axis_refusal_travel_m_ = r.total_travel_m;
    if (settings_.axis_half_sweeps) OnHalfSweep(r, scan, beams);
    return;
  }
  const AxisSighting seen = InKeyframe(r, *fit.axis);
  const Pose3 here = r.graph.At(k).Pose();
  VouchForAheadHalves(r, seen);
  bool same = false;
  if (straight_) {
    const Eigen::Vector3d d_line = r.graph.StraightInWorld(straight_->id).first;
    const double angle =
        std::acos(std::clamp((here.world_q_body * seen.axis).dot(d_line), -1.0, 1.0));
    // (Over the whole sweeps refused: halves look along the straight up to the junction.)
    const double refused_over_m = last_axis_refusal_travel_m_ - straight_->last_whole_travel_m;
    same = angle <= settings_.axis_new_straight_rad &&
           refused_over_m <= settings_.axis_gap_new_straight_m;
  }
  if (!same) {
    // A straight opens only once what the fit sees behind is all straight pipe: a bend or an
    // opening within the fit's range bends its axis, and the anchor's error would be every
    // later sweep's.
    if (r.total_travel_m - last_axis_refusal_travel_m_ < settings_.axis_fit.max_range_m) {
      if (straight_) straight_->last_sweep_in_it = false;
      // Its half ahead has only the new straight in view: it joins the straight when it opens.
      if (settings_.axis_half_sweeps) PendAheadHalf(r, scan, beams);
      return;
    }
    if (straight_ && joint_) joint_->RetireStraight(0, straight_->id);
    straight_ = Straight{k, r.graph.AddStraight(k, seen.axis, seen.point), r.total_travel_m, true};
    ++stats_.axis_straights;
  }
  straight_->last_sweep_in_it = true;
  straight_->last_whole_travel_m = r.total_travel_m;
  CommitAheadHalves(r, seen);
  AddAxisFactor(r, seen);
}

CooperativeEstimator::AxisSighting CooperativeEstimator::InKeyframe(const Robot& r,
                                                                    const PipeAxisObservation& o,
                                                                    bool half) const {
  // Into the newest keyframe's body frame: the robot has turned by the gyro's rotation and
  // moved by the wheels' displacement since (the sweep ended a moment ago).
  const Eigen::Matrix3d dR = r.pre->DeltaR();
  AxisSighting s;
  s.keyframe = r.graph.Size() - 1;
  s.travel_m = r.total_travel_m;
  s.half = half;
  s.axis = (dR * o.body_axis).normalized();
  s.point = dR * o.body_axis_point + r.displacement;
  s.point -= s.point.dot(s.axis) * s.axis;
  const double infl = settings_.axis_sigma_inflation;
  s.sigma_dir = std::max(settings_.axis_min_direction_sigma_rad, infl * o.direction_sigma_rad);
  s.sigma_off = std::max(settings_.axis_min_offset_sigma_m, infl * o.offset_sigma_m);
  return s;
}

bool CooperativeEstimator::AddAxisFactor(Robot& r, const AxisSighting& s) {
  // One sweep a keyframe: the sweeps of a standstill (all on the keyframe that closed the
  // motion, dozens of them while the other robot moves) see the same wall from the same place,
  // so the fit's error at that place is theirs in common; counted as independent it would
  // outweigh the rest of the straight.
  if (s.keyframe <= last_axis_keyframe_) return false;
  last_axis_keyframe_ = s.keyframe;
  // Factors are added in the order of their sweeps (a committed half is older than the whole
  // sweep that vouched for it, and newer than the factor before it).
  if (last_axis_travel_m_ >= 0.0) {
    stats_.axis_longest_gap_m =
        std::max(stats_.axis_longest_gap_m, s.travel_m - last_axis_travel_m_);
  }
  last_axis_travel_m_ = s.travel_m;
  // Half a sweep: its yaw only (its pitch is biased by the range noise, pipe_axis_fit.h).
  r.graph.AddPipeAxis(s.keyframe, straight_->id, s.axis, s.point, s.sigma_dir,
                      s.half ? 0.0 : s.sigma_dir, s.sigma_off);
  ++stats_.axis_factors;
  return true;
}

void CooperativeEstimator::OnHalfSweep(Robot& r, const LidarScan& scan,
                                       const LidarBeamTable& beams) {
  // The wall behind the Leader is what the straight's whole sweeps saw straight while it was
  // within their range of the last one (their view reaches max_range_m each way): the half
  // looking back is then one straight pipe, the straight the robot is in, up to the bend or
  // junction that refused the whole sweep.
  const double reach = settings_.axis_fit.max_range_m;
  if (straight_ && r.total_travel_m - straight_->last_whole_travel_m <= reach) {
    const PipeAxisFitResult back =
        FitPipeAxis(scan, beams, calibration_, settings_.axis_fit, PipeAxisPart::kBehind);
    if (!back.axis) return;
    const AxisSighting seen = InKeyframe(r, *back.axis, true);
    const Pose3 here = r.graph.At(seen.keyframe).Pose();
    const Eigen::Vector3d d_line = r.graph.StraightInWorld(straight_->id).first;
    // (Within twice its sigma of the line: the whole sweeps just before saw the bend at the
    // edge of their view ahead, within the ahead-behind agreement.)
    const double tolerance = std::min(2.0 * seen.sigma_dir, settings_.axis_new_straight_rad);
    if ((here.world_q_body * seen.axis).dot(d_line) < std::cos(tolerance)) return;
    straight_->last_sweep_in_it = true;
    if (AddAxisFactor(r, seen)) ++stats_.axis_half_sweeps;
    return;
  }
  PendAheadHalf(r, scan, beams);
}

void CooperativeEstimator::PendAheadHalf(Robot& r, const LidarScan& scan,
                                         const LidarBeamTable& beams) {
  // The half looking ahead waits: its wall is known to be straight only once a whole sweep
  // within max_range_m beyond it is (VouchForAheadHalves).
  const PipeAxisFitResult front =
      FitPipeAxis(scan, beams, calibration_, settings_.axis_fit, PipeAxisPart::kAhead);
  if (!front.axis) return;
  const AxisSighting seen = InKeyframe(r, *front.axis, true);
  if (!ahead_halves_.empty() && ahead_halves_.back().keyframe == seen.keyframe) return;
  // (Those no whole sweep can vouch for any more are dropped.)
  const double reach = settings_.axis_fit.max_range_m;
  ahead_halves_.erase(std::remove_if(ahead_halves_.begin(), ahead_halves_.end(),
                                     [&](const AxisSighting& h) {
                                       return !h.vouched && r.total_travel_m - h.travel_m > reach;
                                     }),
                      ahead_halves_.end());
  ahead_halves_.push_back(seen);
}

bool CooperativeEstimator::SeeTheSameAxis(const Robot& r, const AxisSighting& half,
                                          const AxisSighting& whole) const {
  // Within twice the sigmas the two factors would claim. (Right after a bend, the whole sweeps
  // still have the bend in the edge of their view behind, within the ahead-behind agreement; a
  // half whose view began in the bend is bent more than that.)
  const Eigen::Vector3d a = r.graph.At(half.keyframe).Pose().world_q_body * half.axis;
  const Eigen::Vector3d b = r.graph.At(whole.keyframe).Pose().world_q_body * whole.axis;
  const double tolerance = 2.0 * std::hypot(half.sigma_dir, whole.sigma_dir);
  return a.dot(b) >= std::cos(std::min(tolerance, settings_.axis_new_straight_rad));
}

void CooperativeEstimator::VouchForAheadHalves(const Robot& r, const AxisSighting& whole) {
  // A whole sweep saw straight pipe from max_range_m behind it to max_range_m ahead: the halves
  // that looked ahead from within max_range_m behind it saw that wall, and are of its straight
  // if they saw its axis. A straight may open only some metres later: they wait for it.
  const double reach = settings_.axis_fit.max_range_m;
  for (AxisSighting& h : ahead_halves_) {
    if (!h.vouched && r.total_travel_m - h.travel_m <= reach)
      h.vouched = SeeTheSameAxis(r, h, whole);
  }
}

void CooperativeEstimator::CommitAheadHalves(Robot& r, const AxisSighting& whole) {
  // They are older keyframes, which the online window may have left: the full smoothings take
  // them. (Their keyframes are newer than the straight's last wall factor: no whole sweep
  // added one since they were taken. On the whole sweep's own keyframe the whole sweep's.) A
  // half vouched for by a straight that never opened (the sweeps were refused again before it
  // could) joins this one only if it saw this one's axis.
  for (const AxisSighting& h : ahead_halves_) {
    if (h.vouched && h.keyframe < whole.keyframe && SeeTheSameAxis(r, h, whole) &&
        AddAxisFactor(r, h)) {
      ++stats_.axis_half_sweeps;
    }
  }
  ahead_halves_.clear();
}

void CooperativeEstimator::OnWheelTicks(RobotId robot, const WheelTicks& ticks) {
  if (stats_.refused.Refuse(InvalidTicks(ticks), "wheel ticks", ticks.stamp_s)) return;
  const auto it = robots_.find(robot);
  if (it == robots_.end()) return;
  Robot& r = *it->second;
  r.CutImuAt(ticks.stamp_s);
  if (!r.last_ticks) {
    r.IntegrateSegments();
    r.last_ticks = ticks;
    return;
  }
  const double metres_per_tick = calibration_.MetresPerTick();
  const double d = 0.5 * metres_per_tick *
                   static_cast<double>((ticks.left_ticks - r.last_ticks->left_ticks) +
                                       (ticks.right_ticks - r.last_ticks->right_ticks));
  const bool moved = ticks.left_ticks != r.last_ticks->left_ticks ||
                     ticks.right_ticks != r.last_ticks->right_ticks;
  const bool standing = r.last_ticks->stamp_s - r.last_motion_s >= settings_.still_after_s;
  if (moved && standing && r.travel_m == 0.0 && r.pre->DeltaTime() > 0.0) {
    // The robot starts again after standing: the standstill ends at the last tick that saw no
    // motion, and the IMU since that tick (already part of the motion) opens the next interval.
    CloseKeyframe(r, r.last_ticks->stamp_s, true);
    AttachGps(r);
    Record(SolveWindow(r, false), true);
    r.online.push_back({r.last_ticks->stamp_s, r.graph.Last().Pose()});
    r.NewInterval(settings_.imu);
  }
  const Eigen::Matrix3d before = r.pre->DeltaR();
  r.IntegrateSegments();
  if (moved) {
    // The tick's travel along the heading halfway through it (the midpoint rule): the heading
    // at its end puts a turning robot's travel off to one side, by the travel times half the
    // turn of one tick, the same way on every tick of a bend.
    const Eigen::Matrix3d mid = before * ExpSO3(0.5 * LogSO3(before.transpose() * r.pre->DeltaR()));
    r.displacement += mid * Eigen::Vector3d(d, 0.0, 0.0);
    r.travel_m += std::abs(d);
    r.total_travel_m += std::abs(d);
    r.last_motion_s = ticks.stamp_s;
  }
  r.last_ticks = ticks;
  MaybeKeyframe(r, ticks);
}

bool CooperativeEstimator::AttachGps(Robot& r) {
  bool added = false;
  for (const auto& p : r.pending_gps) {
    // The antenna was where it is now less the travel since the fix, along the body axis.
    const double since = r.total_travel_m - p.travel_at_fix;
    if (since > settings_.gps_attach_travel_m) {
      ++stats_.gps_fixes_dropped;
      continue;
    }
    const Eigen::Vector3d lever = calibration_.body_p_gps - Eigen::Vector3d(since, 0.0, 0.0);
    r.graph.AddGps(r.graph.Size() - 1, p.fix, lever, settings_.gps_travel_sigma_ratio * since);
    ++stats_.gps_factors;
    added = true;
  }
  r.pending_gps.clear();
  return added;
}

void CooperativeEstimator::AttachAttitude(Robot& r, double stamp_s) {
  if (!settings_.use_imu_orientation || !r.last_imu || !r.last_imu->has_orientation) return;
  // The last report rotated on by the gyro to the keyframe's stamp (under one sample).
  const Keyframe& k = r.graph.Last();
  const Eigen::Vector3d bg(k.speed_bias[3], k.speed_bias[4], k.speed_bias[5]);
  const double dt = std::max(0.0, stamp_s - r.last_imu->stamp_s);
  const Eigen::Quaterniond q =
      r.last_imu->world_q_body.cast<double>() *
      Eigen::Quaterniond(ExpSO3((r.last_imu->gyro_rad_s.cast<double>() - bg) * dt));
  r.graph.AddAttitude(r.graph.Size() - 1, q.normalized(), settings_.imu.orientation_sigma_rad);
  ++stats_.attitude_factors;
}

void CooperativeEstimator::AddRangeFactor(Robot& r, const RangeSlot& slot, double range_m) {
  // The reference is the other robot as this robot last heard it over the link.
  const BroadcastMessage& heard = *heard_[static_cast<int>(r.id)];
  RangeObservation obs;
  obs.range_m = range_m;
  obs.reference = heard.pose;
  obs.reference_stamp_s = heard.sent_s;
  obs.this_is_leader = r.id == RobotId::kLeader;
  obs.mover_p = slot.p;
  obs.mover_q = slot.q;
  RangeTarget target;
  target.radius_m = calibration_.body_radius_m;
  target.half_height_m = 0.5 * calibration_.body_height_m;
  if (r.graph.AddRange(slot.keyframe, obs, calibration_.body_p_pan_pivot, target) &&
      !slot.at_keyframe) {
    ++stats_.range_factors_between_keyframes;
  }
}

bool CooperativeEstimator::Plausible(Robot& r, double range_m, double travel_m) {
  // Within a stage the range changes by the mover's own travel (the reference stands): a reading
  // that disagrees with the last accepted one plus that travel is an echo or an outlier. This
  // test needs no absolute pose, which drifts. The first reading of a stage anchors the gate
  // until another confirms it; if it was the outlier, the readings that agree with each other
  // instead take over (see below).
  const double sign = stage_ == CreepStage::kExtend ? 1.0 : -1.0;
  const double gate = settings_.graph.range_gate_m;
  auto anchor = [&](double range, int support) {
    r.gate_range_m = range;
    r.gate_travel_m = travel_m;
    r.gate_support = support;
    r.gate_rejected.clear();
  };
  if (r.gate_stage != stage_count_) {
    r.gate_stage = stage_count_;
    anchor(range_m, 1);
    return true;
  }
  const double expected = r.gate_range_m + sign * (travel_m - r.gate_travel_m);
  if (std::abs(range_m - expected) <= gate) {
    anchor(range_m, r.gate_support + 1);
    return true;
  }
  ++stats_.ranges_gated;
  // An anchor no reading has confirmed may itself be the outlier: readings that agree with
  // each other (by the travel between them) and not with it take over.
  r.gate_rejected.emplace_back(range_m, travel_m);
  const int need = settings_.gate_recovery_readings;
  if (r.gate_support <= 1 && static_cast<int>(r.gate_rejected.size()) >= need) {
    bool agree = true;
    const auto& last = r.gate_rejected.back();
    for (std::size_t i = r.gate_rejected.size() - need; i + 1 < r.gate_rejected.size(); ++i) {
      const auto& e = r.gate_rejected[i];
      agree = agree && std::abs(last.first - (e.first + sign * (last.second - e.second))) <= gate;
    }
    if (agree) {
      ++stats_.gate_recoveries;
      anchor(range_m, need);
      return true;
    }
  }
  return false;
}

void CooperativeEstimator::RecordRangeSlot(Robot& r, double stamp_s, bool at_keyframe) {
  RangeSlot slot;
  slot.keyframe = r.graph.Size() - 1;
  slot.travel_m = r.total_travel_m;
  slot.at_keyframe = at_keyframe;
  if (!at_keyframe) {
    slot.p = r.displacement;
    slot.q = Eigen::Quaterniond(r.pre->DeltaR()).normalized();
  }
  r.range_slots[stamp_s] = slot;
  while (r.range_slots.size() > 64) r.range_slots.erase(r.range_slots.begin());
}

void CooperativeEstimator::AttachEarlyRange(Robot& r, double stamp_s) {
  // A range of this instant that came before the encoder sample (one that comes after it,
  // OnRange or OnBroadcast attaches).
  if (&r != RangeMover()) return;
  if (r.id == RobotId::kLeader) {
    if (last_range_ && std::abs(last_range_->stamp_s - stamp_s) < 1e-6) {
      AttachRange(r, stamp_s, last_range_->range_m);
    }
  } else if (const auto early = relayed_ranges_.find(stamp_s); early != relayed_ranges_.end()) {
    AttachRange(r, stamp_s, early->second);
  }
}

void CooperativeEstimator::MaybeKeyframe(Robot& r, const WheelTicks& ticks) {
  const double tenths = ticks.stamp_s * 10.0;
  const bool on_range_clock = std::abs(tenths - std::round(tenths)) < 1e-6;
  const bool stopped = ticks.stamp_s - r.last_motion_s >= settings_.still_after_s;
  const bool far_enough = r.travel_m >= settings_.keyframe_spacing_m && on_range_clock;
  const bool closing_motion = stopped && r.travel_m > 0.0;
  if (!far_enough && !closing_motion) {
    // Between keyframes: a reading here joins the newest keyframe with where the mover was.
    if (on_range_clock && settings_.ranges_between_keyframes && r.travel_m > 0.0) {
      RecordRangeSlot(r, ticks.stamp_s, false);
      AttachEarlyRange(r, ticks.stamp_s);
    }
    return;
  }
  CloseKeyframe(r, ticks.stamp_s, false);
  AttachEarlyRange(r, ticks.stamp_s);
  const bool gps_added = AttachGps(r);
  const bool sample = settings_.nees_every > 0 && r.graph.Size() % settings_.nees_every == 0;
  const SolveReport window = SolveWindow(r, sample);
  Record(window, true);
  if (window.newest_position_covariance) {
    stats_.covariance_samples.push_back(
        {r.id, {ticks.stamp_s, r.graph.Last().Pose()}, *window.newest_position_covariance});
  }
  // A full smoothing once an opening is behind both robots, with all the fixes they heard there:
  // not at its first fix, and not at the last opening, where the mission's end smooths anyway
  // (a smoothing there would be the mission-end one's twin, minutes before it).
  if (gps_added) {
    if (ticks.stamp_s - last_gps_keyframe_s_ > kOpeningGapS) smoothing_due_ = true;
    last_gps_keyframe_s_ = ticks.stamp_s;
  } else if (smoothing_due_ && settings_.smooth_after_gps &&
             ticks.stamp_s - last_gps_keyframe_s_ > kOpeningGapS) {
    smoothing_due_ = false;
    SmoothAll();
  }
  r.online.push_back({ticks.stamp_s, r.graph.Last().Pose()});
  stats_.range_factors = 0;
  stats_.ranges_inconsistent = 0;
  stats_.marginalisation_fallbacks = 0;
  for (const auto& [id, robot] : robots_) {
    stats_.range_factors += robot->graph.RangeCount();
    stats_.ranges_inconsistent += robot->graph.RangesGated();
    stats_.marginalisation_fallbacks += robot->graph.MarginalisationFallbacks();
  }
  if (joint_) {
    stats_.marginalisation_fallbacks += joint_->MarginalisationFallbacks();
    stats_.window_factors_dropped = joint_->CrossFactorsDropped();
  }
  r.NewInterval(settings_.imu);
}

SolveReport CooperativeEstimator::SolveWindow(Robot& r, bool with_covariance) {
  const auto leader = robots_.find(RobotId::kLeader);
  const auto follower = robots_.find(RobotId::kFollower);
  const bool joint = settings_.cooperative && settings_.joint_window && leader != robots_.end() &&
                     follower != robots_.end();
  if (!joint) return r.graph.SolveWindow(with_covariance);
  if (!joint_) {
    joint_ = std::make_unique<JointWindow>(
        std::vector<RobotGraph*>{&leader->second->graph, &follower->second->graph},
        settings_.graph.window_keyframes, settings_.standing_window_keyframes);
  }
  return joint_->Solve(r.id == RobotId::kLeader ? 0 : 1, with_covariance);
}

void CooperativeEstimator::OnRange(const RangeReading& reading) {
  if (stats_.refused.Refuse(InvalidRange(reading), "range", reading.stamp_s)) return;
  last_range_ = reading;
  // The encoder sample of the same instant may have closed the Leader's keyframe at this stamp
  // already (the simulator delivers them in that order).
  Robot* mover = RangeMover();
  if (mover && mover->id == RobotId::kLeader) AttachRange(*mover, reading.stamp_s, reading.range_m);
}

CooperativeEstimator::Robot* CooperativeEstimator::RangeMover() {
  if (!settings_.cooperative) return nullptr;
  if (stage_ != CreepStage::kExtend && stage_ != CreepStage::kContract) return nullptr;
  const auto it =
      robots_.find(stage_ == CreepStage::kExtend ? RobotId::kLeader : RobotId::kFollower);
  return it == robots_.end() ? nullptr : it->second.get();
}

void CooperativeEstimator::AttachRange(Robot& mover, double stamp_s, double range_m) {
  const auto slot = mover.range_slots.find(stamp_s);
  if (slot == mover.range_slots.end() || !heard_[static_cast<int>(mover.id)]) return;
  // The reference must have stood at the reading, at the pose the smoothings pair it with (its
  // keyframe at or before the broadcast heard): its newest keyframe, older than the reading and
  // the broadcast, and no motion since. A reading taken while the other robot was still coming
  // to rest (its stopping keyframe closes still_after_s later), or with a broadcast older than
  // that keyframe, would tie the mover to a pose the reference had already left.
  const auto ref =
      robots_.find(mover.id == RobotId::kLeader ? RobotId::kFollower : RobotId::kLeader);
  if (ref != robots_.end()) {
    const Robot& r = *ref->second;
    const double sent_s = heard_[static_cast<int>(mover.id)]->sent_s;
    if (r.travel_m > 0.0 || r.graph.Last().stamp_s > std::min(stamp_s, sent_s)) {
      ++stats_.ranges_reference_moving;
      return;
    }
  }
  if (Plausible(mover, range_m, slot->second.travel_m))
    AddRangeFactor(mover, slot->second, range_m);
}

void CooperativeEstimator::OnGps(RobotId robot, const GpsFix& fix) {
  if (stats_.refused.Refuse(InvalidGps(fix), "GPS fix", fix.stamp_s)) return;
  const auto it = robots_.find(robot);
  if (it == robots_.end() || it->second->total_travel_m > settings_.gps_max_travel_m) return;
  it->second->pending_gps.push_back({fix, it->second->total_travel_m});
}

void CooperativeEstimator::OnBroadcast(RobotId to, const BroadcastMessage& m) {
  if (stats_.refused.Refuse(InvalidBroadcast(m), "broadcast", m.received_s)) return;
  const auto kind = static_cast<BroadcastKind>(m.kind);
  if (kind == BroadcastKind::kPose) {
    auto& heard = heard_[static_cast<int>(to)];
    if (!heard || m.sent_s >= heard->sent_s) heard = m;
  } else if (kind == BroadcastKind::kRange && to == RobotId::kFollower) {
    relayed_ranges_[m.sent_s] = m.range_m;
    while (relayed_ranges_.size() > 64) relayed_ranges_.erase(relayed_ranges_.begin());
    // A range can arrive after the Follower's keyframe at its stamp: attach it then.
    Robot* mover = RangeMover();
    if (mover && mover->id == RobotId::kFollower) AttachRange(*mover, m.sent_s, m.range_m);
  }
}

void CooperativeEstimator::OnStage(const StageEvent& event) {
  stage_ = event.stage;
  ++stage_count_;
}

std::optional<StampedPose> CooperativeEstimator::Estimate(RobotId robot) const {
  const auto it = robots_.find(robot);
  if (it == robots_.end()) return std::nullopt;
  const Robot& r = *it->second;
  const Pose3 k = r.graph.Last().Pose();
  StampedPose p;
  p.stamp_s = r.last_ticks ? r.last_ticks->stamp_s : r.graph.Last().stamp_s;
  p.pose.world_q_body = Eigen::Quaterniond(k.world_q_body.toRotationMatrix() * r.pre->DeltaR()).normalized();
  p.pose.world_p_body = k.world_p_body + k.world_q_body * r.displacement;
  return p;
}

void CooperativeEstimator::Record(const SolveReport& report, bool window) {
  if (window) {
    ++stats_.window_solves;
    stats_.window_solve_ms.push_back(1000.0 * report.seconds);
    stats_.window_solve_cpu_ms.push_back(1000.0 * report.thread_cpu_seconds);
  } else {
    ++stats_.full_smoothings;
    stats_.full_smoothing_s += report.seconds;
  }
  if (!report.usable) {
    ++stats_.failed_solves;
    if (report.degenerate) ++stats_.degenerate_solves;
    if (stats_.problems.size() < 5) stats_.problems.push_back(report.message);
  } else if (!report.message.empty() && stats_.problems.size() < 5) {
    stats_.problems.push_back(report.message);  // solved, but not at the first try (a wrong basin)
  }
}

void CooperativeEstimator::Finish() {
  for (auto& [id, r] : robots_) {
    if (r->last_ticks) r->CutImuAt(r->last_ticks->stamp_s);
    r->IntegrateSegments();
    if (r->pre->DeltaTime() > 0.0 && r->last_ticks) {
      // Close the last interval (the robots end standing at the exit, where GPS is heard).
      CloseKeyframe(*r, r->last_ticks->stamp_s, r->travel_m == 0.0);
      AttachGps(*r);
      r->NewInterval(settings_.imu);
    }
  }
  const auto start = std::chrono::steady_clock::now();
  SmoothAll();
  stats_.final_smoothing_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  double sum_sq = 0.0;
  long n = 0;
  for (const auto& [id, r] : robots_) {
    for (double a : r->graph.StandstillRotationResiduals()) {
      sum_sq += a * a;
      ++n;
    }
  }
  stats_.standstill_links = n;
  for (const auto& [id, r] : robots_) {
    stats_.odometry_scale_error[id] = r->graph.OdometryScaleError();
    if (r->graph.TurnOnBiasEstimated()) stats_.turn_on_bias[id] = r->graph.TurnOnBias();
  }
  stats_.standstill_rotation_rms_rad = n > 0 ? std::sqrt(sum_sq / n) : 0.0;
}

void CooperativeEstimator::SmoothAll() {
  const auto leader = robots_.find(RobotId::kLeader);
  const auto follower = robots_.find(RobotId::kFollower);
  if (settings_.cooperative && leader != robots_.end() && follower != robots_.end()) {
    // Both robots together, the ranges joining their keyframes. Smoothing one robot alone
    // would move it away from the poses the other robot's ranges were measured against.
    stats_.final_smoothing = RobotGraph::SolveJointly(leader->second->graph, follower->second->graph);
    Record(stats_.final_smoothing, false);
  } else {
    for (auto& [id, r] : robots_) {
      stats_.final_smoothing = r->graph.SolveAll();
      Record(stats_.final_smoothing, false);
    }
  }
}

std::vector<StampedPose> CooperativeEstimator::Smoothed(RobotId robot) const {
  std::vector<StampedPose> out;
  const auto it = robots_.find(robot);
  if (it == robots_.end()) return out;
  const RobotGraph& g = it->second->graph;
  for (int k = 0; k < g.Size(); ++k) out.push_back({g.At(k).stamp_s, g.At(k).Pose()});
  return out;
}

const std::vector<StampedPose>& CooperativeEstimator::Online(RobotId robot) const {
  return robots_.at(robot)->online;
}

}  // namespace pipeslam
