#include "estimation/cooperative_estimator.h"

#include <chrono>
#include <cmath>

namespace pipeslam {

struct CooperativeEstimator::Robot {
  RobotId id;
  RobotGraph graph;
  std::shared_ptr<ImuPreintegration> pre;
  std::optional<ImuSample> last_imu;
  std::optional<WheelTicks> last_ticks;
  Eigen::Vector3d displacement = Eigen::Vector3d::Zero();  // in the last keyframe's body frame
  double travel_m = 0.0;       // this interval
  double total_travel_m = 0.0;
  double last_motion_s = 0.0;
  std::map<double, int> keyframe_at;  // stamp -> index, for ranges that arrive late
  std::vector<StampedPose> online;
  struct PendingFix {
    GpsFix fix;
    double travel_at_fix;
  };
  std::vector<PendingFix> pending_gps;
  long gate_stage = -1;  // the creep stage (by count) the plausibility gate is anchored in
  double gate_range_m = 0.0;
  double gate_travel_m = 0.0;

  Robot(RobotId id_, const StampedPose& initial, const EstimatorSettings& s)
      : id(id_), graph(initial, s.graph, s.imu), last_motion_s(initial.stamp_s) {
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
};

CooperativeEstimator::CooperativeEstimator(const RobotCalibration& calibration,
                                           const EstimatorSettings& settings)
    : calibration_(calibration), settings_(settings) {}

CooperativeEstimator::~CooperativeEstimator() = default;

void CooperativeEstimator::AddRobot(RobotId robot, const StampedPose& initial) {
  robots_[robot] = std::make_unique<Robot>(robot, initial, settings_);
}

void CooperativeEstimator::OnImu(RobotId robot, const ImuSample& sample) {
  const auto it = robots_.find(robot);
  if (it == robots_.end()) return;
  Robot& r = *it->second;
  if (r.last_imu) {
    const double dt = sample.stamp_s - r.last_imu->stamp_s;
    if (dt > 0.0) {
      r.pre->Integrate(r.last_imu->gyro_rad_s.cast<double>(), r.last_imu->accel_m_s2.cast<double>(), dt);
    }
  }
  r.last_imu = sample;
}

void CooperativeEstimator::OnWheelTicks(RobotId robot, const WheelTicks& ticks) {
  const auto it = robots_.find(robot);
  if (it == robots_.end()) return;
  Robot& r = *it->second;
  if (!r.last_ticks) {
    r.last_ticks = ticks;
    return;
  }
  const double metres_per_tick =
      2.0 * M_PI * calibration_.wheel_radius_m / calibration_.ticks_per_wheel_rev;
  const double d = 0.5 * metres_per_tick *
                   static_cast<double>((ticks.left_ticks - r.last_ticks->left_ticks) +
                                       (ticks.right_ticks - r.last_ticks->right_ticks));
  const bool moved = ticks.left_ticks != r.last_ticks->left_ticks ||
                     ticks.right_ticks != r.last_ticks->right_ticks;
  const bool standing = r.last_ticks->stamp_s - r.last_motion_s >= settings_.still_after_s;
  if (moved && standing && r.travel_m == 0.0 && r.graph.Size() > 0 && r.pre->DeltaTime() > 0.0) {
    // The robot starts again after standing: close the standstill as its own keyframe.
    r.graph.AddKeyframe(r.last_ticks->stamp_s, r.pre, Eigen::Vector3d::Zero(), 0.0, true);
    r.keyframe_at[r.last_ticks->stamp_s] = r.graph.Size() - 1;
    ++stats_.keyframes;
    AttachGps(r);
    Record(r.graph.SolveWindow(), true);
    r.online.push_back({r.last_ticks->stamp_s, r.graph.Last().Pose()});
    r.NewInterval(settings_.imu);
  }
  if (moved) {
    r.displacement += r.pre->DeltaR() * Eigen::Vector3d(d, 0.0, 0.0);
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
    // A fix belongs to the new keyframe if the robot has not moved since it was taken.
    if (std::abs(r.total_travel_m - p.travel_at_fix) < 0.05) {
      r.graph.AddGps(r.graph.Size() - 1, p.fix, calibration_.body_p_gps);
      ++stats_.gps_factors;
      added = true;
    }
  }
  r.pending_gps.clear();
  return added;
}

void CooperativeEstimator::AddRangeFactor(Robot& r, int keyframe, double range_m) {
  // The reference is the other robot as this robot last heard it over the link.
  const BroadcastMessage& heard = *heard_[static_cast<int>(r.id)];
  RangeObservation obs;
  obs.range_m = range_m;
  obs.reference = heard.pose;
  obs.reference_stamp_s = heard.sent_s;
  obs.this_is_leader = r.id == RobotId::kLeader;
  r.graph.AddRange(keyframe, obs, calibration_.body_p_pan_pivot, calibration_.body_radius_m);
}

bool CooperativeEstimator::Plausible(Robot& r, double range_m) {
  // Within a stage the range changes by the mover's own travel (the reference stands): a reading
  // that disagrees with the last accepted one plus that travel is an echo or an outlier. This
  // test needs no absolute pose, which drifts; the first reading of a stage is taken as is.
  const bool fresh_stage = r.gate_stage != stage_count_;
  const double expected = r.gate_range_m + (r.total_travel_m - r.gate_travel_m) *
                                               (stage_ == CreepStage::kExtend ? 1.0 : -1.0);
  if (!fresh_stage && std::abs(range_m - expected) > settings_.graph.range_gate_m) {
    ++stats_.ranges_gated;
    return false;
  }
  r.gate_stage = stage_count_;
  r.gate_range_m = range_m;
  r.gate_travel_m = r.total_travel_m;
  return true;
}

void CooperativeEstimator::MaybeKeyframe(Robot& r, const WheelTicks& ticks) {
  const double tenths = ticks.stamp_s * 10.0;
  const bool on_range_clock = std::abs(tenths - std::round(tenths)) < 1e-6;
  const bool stopped = ticks.stamp_s - r.last_motion_s >= settings_.still_after_s;
  const bool far_enough = r.travel_m >= settings_.keyframe_spacing_m && on_range_clock;
  const bool closing_motion = stopped && r.travel_m > 0.0;
  if (!far_enough && !closing_motion) return;
  r.graph.AddKeyframe(ticks.stamp_s, r.pre, r.displacement, r.travel_m, false);
  const int index = r.graph.Size() - 1;
  r.keyframe_at[ticks.stamp_s] = index;
  while (r.keyframe_at.size() > 64) r.keyframe_at.erase(r.keyframe_at.begin());
  ++stats_.keyframes;
  // The mover's range factor against the reference as this robot last heard it.
  const int self = static_cast<int>(r.id);
  if (settings_.cooperative && stage_ == CreepStage::kExtend && r.id == RobotId::kLeader &&
      last_range_ && std::abs(last_range_->stamp_s - ticks.stamp_s) < 1e-6 && heard_[self] &&
      Plausible(r, last_range_->range_m)) {
    AddRangeFactor(r, index, last_range_->range_m);
  }
  if (settings_.cooperative && stage_ == CreepStage::kContract && r.id == RobotId::kFollower) {
    const auto early = relayed_ranges_.find(ticks.stamp_s);
    if (early != relayed_ranges_.end() && heard_[self] && Plausible(r, early->second)) {
      AddRangeFactor(r, index, early->second);
    }
  }
  const bool gps_added = AttachGps(r);
  Record(r.graph.SolveWindow(), true);
  // Full smoothing when GPS comes back at an opening (not again for every fix while there).
  if (gps_added && settings_.smooth_after_gps && ticks.stamp_s - last_gps_keyframe_s_ > 120.0) {
    SmoothAll();
  }
  if (gps_added) last_gps_keyframe_s_ = ticks.stamp_s;
  r.online.push_back({ticks.stamp_s, r.graph.Last().Pose()});
  stats_.range_factors = 0;
  stats_.ranges_inconsistent = 0;
  stats_.marginalisation_fallbacks = 0;
  for (const auto& [id, robot] : robots_) {
    stats_.range_factors += robot->graph.RangeCount();
    stats_.ranges_inconsistent += robot->graph.RangesGated();
    stats_.marginalisation_fallbacks += robot->graph.MarginalisationFallbacks();
  }
  r.NewInterval(settings_.imu);
}

void CooperativeEstimator::OnRange(const RangeReading& reading) { last_range_ = reading; }

void CooperativeEstimator::OnGps(RobotId robot, const GpsFix& fix) {
  const auto it = robots_.find(robot);
  if (it == robots_.end()) return;
  it->second->pending_gps.push_back({fix, it->second->total_travel_m});
}

void CooperativeEstimator::OnBroadcast(RobotId to, const BroadcastMessage& m) {
  const auto kind = static_cast<BroadcastKind>(m.kind);
  if (kind == BroadcastKind::kPose) {
    auto& heard = heard_[static_cast<int>(to)];
    if (!heard || m.sent_s >= heard->sent_s) heard = m;
  } else if (kind == BroadcastKind::kRange && to == RobotId::kFollower) {
    relayed_ranges_[m.sent_s] = m.range_m;
    while (relayed_ranges_.size() > 64) relayed_ranges_.erase(relayed_ranges_.begin());
    // A range can arrive after the Follower's keyframe at its stamp: attach it then.
    const auto it = robots_.find(RobotId::kFollower);
    if (it == robots_.end() || !settings_.cooperative || stage_ != CreepStage::kContract) return;
    Robot& f = *it->second;
    const auto kf = f.keyframe_at.find(m.sent_s);
    const auto& heard = heard_[static_cast<int>(RobotId::kFollower)];
    if (kf != f.keyframe_at.end() && heard && Plausible(f, m.range_m)) {
      AddRangeFactor(f, kf->second, m.range_m);
    }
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
  p.stamp_s = r.last_imu ? r.last_imu->stamp_s : r.graph.Last().stamp_s;
  p.pose.world_q_body = Eigen::Quaterniond(k.world_q_body.toRotationMatrix() * r.pre->DeltaR()).normalized();
  p.pose.world_p_body = k.world_p_body + k.world_q_body * r.displacement;
  return p;
}

void CooperativeEstimator::Record(const SolveReport& report, bool window) {
  if (window) {
    ++stats_.window_solves;
    stats_.window_solve_ms.push_back(1000.0 * report.seconds);
  } else {
    ++stats_.full_smoothings;
    stats_.full_smoothing_s += report.seconds;
  }
  if (!report.usable) {
    ++stats_.failed_solves;
    if (report.degenerate) ++stats_.degenerate_solves;
    if (stats_.problems.size() < 5) stats_.problems.push_back(report.message);
  }
}

void CooperativeEstimator::Finish() {
  for (auto& [id, r] : robots_) {
    if (r->pre->DeltaTime() > 0.0 && r->last_ticks) {
      // Close the last interval (the robots end standing at the exit, where GPS is heard).
      r->graph.AddKeyframe(r->last_ticks->stamp_s, r->pre, r->displacement, r->travel_m,
                           r->travel_m == 0.0);
      ++stats_.keyframes;
      AttachGps(*r);
      r->NewInterval(settings_.imu);
    }
  }
  const auto start = std::chrono::steady_clock::now();
  SmoothAll();
  stats_.final_smoothing_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

void CooperativeEstimator::SmoothAll() {
  const auto leader = robots_.find(RobotId::kLeader);
  const auto follower = robots_.find(RobotId::kFollower);
  if (settings_.cooperative && leader != robots_.end() && follower != robots_.end()) {
    // Both robots together, the ranges joining their keyframes. Smoothing one robot alone
    // would move it away from the poses the other robot's ranges were measured against.
    Record(RobotGraph::SolveJointly(leader->second->graph, follower->second->graph), false);
  } else {
    for (auto& [id, r] : robots_) Record(r->graph.SolveAll(), false);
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
