#include "simulator.h"

#include <algorithm>
#include <cmath>

#include "control/creep_coordinator.h"
#include "control/follower_controller.h"

namespace pipeslam {
namespace {

constexpr double kGravity = 9.80665;
constexpr double kStartGap = 0.3;     // the Follower starts this far inside the opening
constexpr double kEndMargin = 0.5;    // the Leader stops this far before the far opening
constexpr double kLateralLimit = 60.0 * M_PI / 180.0;  // beyond this a robot would tip over

Eigen::Vector3d LogSO3(const Eigen::Quaterniond& q) {
  const Eigen::AngleAxisd aa(q.normalized());
  double angle = aa.angle();
  Eigen::Vector3d axis = aa.axis();
  if (angle > M_PI) {
    angle -= 2.0 * M_PI;
  }
  return angle * axis;
}

int EveryTicks(double tick_hz, double rate_hz) {
  return std::max(1, static_cast<int>(std::lround(tick_hz / rate_hz)));
}

Pose3 Interpolate(const StampedPose& a, const StampedPose& b, double t) {
  const double span = b.stamp_s - a.stamp_s;
  const double w = span > 0.0 ? std::clamp((t - a.stamp_s) / span, 0.0, 1.0) : 0.0;
  Pose3 p;
  p.world_p_body = a.pose.world_p_body + w * (b.pose.world_p_body - a.pose.world_p_body);
  p.world_q_body = a.pose.world_q_body.slerp(w, b.pose.world_q_body);
  return p;
}

// The truth off by the survey's sigmas: a position error per axis, a rotation error per body
// axis.
StampedPose Survey(StampedPose p, const SurveySettings& survey, RandomStream noise) {
  Eigen::Vector3d dp, dr;
  for (int k = 0; k < 3; ++k) dp[k] = noise.Normal(survey.position_sigma_m);
  for (int k = 0; k < 3; ++k) dr[k] = noise.Normal(survey.rotation_sigma_rad);
  p.pose.world_p_body += dp;
  const double angle = dr.norm();
  if (angle > 0.0) {
    p.pose.world_q_body =
        (p.pose.world_q_body * Eigen::Quaterniond(Eigen::AngleAxisd(angle, dr / angle))).normalized();
  }
  return p;
}

// The name a robot's random streams are drawn under. The baseline robot is the Leader's hardware
// driving the route alone: it draws its wheel radii, turn-on biases, noise, slip and survey from
// the Leader's streams, so that a seed's two missions compare the methods on the same robot and
// the same start (a paired comparison) rather than on two independent robots.
std::string StreamName(const char* what, RobotId id) {
  return std::string(what) + "-" + RobotName(id == RobotId::kBaseline ? RobotId::kLeader : id);
}

}  // namespace

struct Simulator::RobotSim {
  RobotId id;
  DiffDriveRobot robot;
  ImuModel imu;
  WheelEncoder encoder;
  GpsReceiver gps;
  SlipModel slip;
  std::deque<StampedPose> history;  // true poses, newest last, a fraction of a second long
  StampedPose true_start, surveyed_start;  // where it stands at t = 0, and where the survey says
  std::optional<ImuSample> last_imu;
  double last_ground_travel_m = 0.0;
  double odometer_m = 0.0;          // what the robot's own encoders say it drove
  WheelTicks last_ticks;
  double next_lidar_at_m = 0.0;
  std::optional<double> sweep_start_s;
  double start_s = 0.0;
  double route_hint_s = 0.0;        // the estimate's chainage on the route
  bool moving_command = false;
  std::optional<GpsFix> last_fix;   // what the robot's own receiver last reported

  RobotSim(RobotId id_, const World& world, const WorldGeometry& geometry,
           const RobotCalibration& cal, std::uint64_t seed, double start_s)
      : id(id_),
        robot(
            cal,
            cal.wheel_radius_m * (1.0 + RandomStream(seed, StreamName("wheel-left", id_))
                                            .Normal(world.sensors.encoder.wheel_radius_tolerance)),
            cal.wheel_radius_m * (1.0 + RandomStream(seed, StreamName("wheel-right", id_))
                                            .Normal(world.sensors.encoder.wheel_radius_tolerance)),
            world.mission.max_accel_m_s2, world.mission.max_yaw_accel_rad_s2, start_s),
        imu(world.sensors.imu, RandomStream(seed, StreamName("imu", id_))),
        encoder(world.sensors.encoder, cal.ticks_per_wheel_rev,
                RandomStream(seed, StreamName("encoder", id_))),
        gps(world.sensors.gps, cal, geometry.openings, RandomStream(seed, StreamName("gps", id_))),
        slip(world.slip, RandomStream(seed, StreamName("slip", id_))),
        start_s(start_s),
        route_hint_s(start_s) {}
};

Simulator::Simulator(const World& world, const WorldGeometry& geometry,
                     const SimulationOptions& options)
    : world_(world), geometry_(geometry), options_(options) {
  const SensorSettings& s = world.sensors;
  const double tick_hz = s.imu.rate_hz;
  dt_ = 1.0 / tick_hz;
  encoder_every_ = EveryTicks(tick_hz, s.encoder.rate_hz);
  range_every_ = EveryTicks(tick_hz, s.ultrasonic.rate_hz);
  gps_every_ = EveryTicks(tick_hz, s.gps.rate_hz);
  broadcast_every_ = EveryTicks(tick_hz, s.broadcast.pose_rate_hz);
  control_every_ = EveryTicks(tick_hz, world.mission.control_rate_hz);
  truth_every_ = EveryTicks(tick_hz, options.truth_rate_hz);

  const MissionSettings& m = world.mission;
  const double leader_start = kStartGap + m.d_min_m;
  end_s_ = geometry.path.Length() - kEndMargin;
  if (end_s_ <= leader_start + 0.5) {
    throw std::runtime_error(world.source_path + ": route is too short for a mission (" +
                             std::to_string(geometry.path.Length()) + " m)");
  }
  stats_.route_length_m = geometry.path.Length();
  const double drive = end_s_ - leader_start;
  const double nominal = m.startup_still_s + drive / m.mover_speed_m_s *
                                                 (options.kind == MissionKind::kCooperative ? 2.0 : 1.0);
  time_limit_s_ = m.time_limit_factor * nominal + 60.0;

  if (options.kind == MissionKind::kCooperative) {
    robots_.push_back(std::make_unique<RobotSim>(RobotId::kLeader, world, geometry, calibration_,
                                                 options.seed, leader_start));
    robots_.push_back(std::make_unique<RobotSim>(RobotId::kFollower, world, geometry,
                                                 calibration_, options.seed, kStartGap));
    ExtensionLimitSettings e;
    e.d_min_m = m.d_min_m;
    e.d_cap_m = std::min(m.d_max_cap_m, s.ultrasonic.max_range_m);
    e.clearance_m = m.los_clearance_m;
    extension_ = std::make_unique<ExtensionLimit>(geometry.path, *geometry.caster, calibration_, e);
    stats_.d_max_min_m = extension_->MinOverRoute();
    stats_.d_max_cap_m = e.d_cap_m;
    pan_ = std::make_unique<PanHead>(s.ultrasonic.pan_rate_rad_s);
    ultrasonic_ = std::make_unique<UltrasonicSensor>(s.ultrasonic, calibration_,
                                                     RandomStream(options.seed, "ultrasonic"));
    channel_ = std::make_unique<BroadcastChannel>(s.broadcast, RandomStream(options.seed, "radio"));
  } else {
    robots_.push_back(std::make_unique<RobotSim>(RobotId::kBaseline, world, geometry,
                                                 calibration_, options.seed, leader_start));
  }
  if (options.lidar && s.lidar.enabled) {
    lidar_ = std::make_unique<LidarSensor>(
        s.lidar, calibration_,
        RandomStream(options.seed, StreamName("lidar", robots_.front()->id)));
  }
  for (auto& r : robots_) {
    r->true_start = {0.0, r->robot.TruePose(geometry.path)};
    r->history.push_back(r->true_start);
    r->surveyed_start =
        Survey(r->true_start, s.survey, RandomStream(options.seed, StreamName("survey", r->id)));
  }
  creep_ = std::make_unique<CreepCoordinator>(m);
}

Simulator::~Simulator() = default;

std::vector<RobotId> Simulator::Robots() const {
  std::vector<RobotId> ids;
  for (const auto& r : robots_) ids.push_back(r->id);
  return ids;
}

const Simulator::RobotSim& Simulator::Robot(RobotId robot) const {
  for (const auto& r : robots_) {
    if (r->id == robot) return *r;
  }
  throw std::invalid_argument(std::string("robot not in this mission: ") + RobotName(robot));
}

StampedPose Simulator::InitialPose(RobotId robot) const { return Robot(robot).true_start; }

StampedPose Simulator::SurveyedStart(RobotId robot) const { return Robot(robot).surveyed_start; }

double Simulator::Progress() const {
  // The rear robot finishes last: the Follower D_min behind the end, or the baseline robot.
  const bool pair = robots_.size() > 1;
  const double start = pair ? kStartGap : kStartGap + world_.mission.d_min_m;
  const double finish = pair ? end_s_ - world_.mission.d_min_m : end_s_;
  return std::clamp((robots_.back()->robot.State().s_m - start) / (finish - start), 0.0, 1.0);
}

double Simulator::TrueSeparation() const {
  if (robots_.size() < 2) return 0.0;
  return (robots_[0]->history.back().pose.world_p_body - robots_[1]->history.back().pose.world_p_body)
      .norm();
}

void Simulator::SetStage(CreepStage stage, MeasurementSink& sink) {
  if (creep_->Enter(stage, time_s_, robots_[0]->odometer_m)) ++stats_.creep_cycles;
  StageEvent e;
  e.stamp_s = time_s_;
  e.stage = stage;
  sink.OnStage(e);
}

double Simulator::SteerOnFloor(RobotSim& r, const PoseProvider& estimates, double v) {
  if (!geometry_.path.Flat()) {
    // Keep to the invert: the accelerometer's gravity reading gives the roll, the gyro its rate.
    if (!r.last_imu) return 0.0;
    const Eigen::Vector3f& f = r.last_imu->accel_m_s2;
    const double roll = std::atan2(f.y(), f.z());
    const double roll_rate = r.last_imu->gyro_rad_s.x();
    const double k_rate = 1.5 * world_.mission.k_roll;
    return (v > 0.0 ? 1.0 : 0.0) * (-world_.mission.k_roll * roll - k_rate * roll_rate);
  }
  // On a floor: pure pursuit of the planned route from the estimated pose.
  const auto est = estimates.Estimate(r.id);
  if (!est) return 0.0;
  r.route_hint_s = geometry_.path.Project(est->pose.world_p_body, r.route_hint_s, 2.0);
  const double lookahead = 0.6;
  const Eigen::Vector3d goal = geometry_.path.Floor(r.route_hint_s + lookahead, 0.0).point;
  const Eigen::Vector3d in_body = est->pose.ToBody(goal);
  const double d2 = std::max(1e-6, in_body.head<2>().squaredNorm());
  return v * 2.0 * in_body.y() / d2;
}

Pose3 Simulator::Coordination(const Pose3& estimate, double odometer_chainage_m,
                              double* route_hint_s) const {
  // The estimate is placed on the route near the chainage the robot's odometer gives (about a
  // percent of drift), so a pose estimate that drifted sideways cannot jump to another pipe.
  if (geometry_.path.Flat()) {
    *route_hint_s = geometry_.path.Project(estimate.world_p_body, *route_hint_s, 2.0);
    return estimate;
  }
  // In a pipe the robot can only be on the route: its chainage is its odometer's reading.
  // (Projecting a dead-reckoned pose that drifted sideways near a bend moves it along the
  // route by metres; the odometer drifts by about a percent of the distance.)
  *route_hint_s = std::clamp(odometer_chainage_m, 0.0, geometry_.path.Length());
  return PoseOnFloor(geometry_.path.Floor(*route_hint_s, 0.0), calibration_.wheel_radius_m);
}

std::optional<double> Simulator::RangedDistance(
    const std::deque<std::pair<double, float>>& readings) const {
  if (readings.empty() || time_s_ - readings.back().first > 0.5) return std::nullopt;
  std::vector<float> last;
  for (auto it = readings.rbegin(); it != readings.rend() && last.size() < 5; ++it) {
    last.push_back(it->second);
  }
  std::nth_element(last.begin(), last.begin() + last.size() / 2, last.end());
  // Range is from the transducer (behind the Leader's axle) to the Follower's body surface.
  return last[last.size() / 2] + calibration_.body_radius_m - calibration_.body_p_pan_pivot.x();
}

bool Simulator::AtExit(RobotSim& r) {
  // A room's route ends at a waypoint with no sky above: the estimate's chainage decides.
  if (geometry_.path.Flat() || world_.sensors.gps.reception_radius_m <= 0.0) {
    if (r.route_hint_s < end_s_) return false;
    if (!geometry_.path.Flat()) stats_.exit_without_fix = true;
    return true;
  }
  const double odometer_chainage = r.start_s + r.odometer_m;
  if (r.last_fix && time_s_ - r.last_fix->stamp_s < 2.0) {
    // The fix places the antenna on the planned route to a few centimetres.
    const double at = geometry_.path.Project(r.last_fix->world_p_antenna, odometer_chainage, 10.0);
    if (at >= end_s_) return true;
    if (at > 0.5 * geometry_.path.Length()) return false;  // heard at the exit: not there yet
  }
  if (odometer_chainage < end_s_) return false;
  const double search = 1.0 + 0.01 * r.odometer_m;  // the chainage uncertainty, as for D_max
  if (odometer_chainage < end_s_ + search) return false;
  stats_.exit_without_fix = true;
  return true;
}

void Simulator::Control(const PoseProvider& estimates) {
  const MissionSettings& m = world_.mission;
  if (options_.kind == MissionKind::kBaseline) {
    RobotSim& r = *robots_.front();
    const auto est = estimates.Estimate(r.id);
    double v = 0.0;
    if (time_s_ >= m.startup_still_s && est) {
      Coordination(est->pose, r.start_s + r.odometer_m, &r.route_hint_s);
      if (!AtExit(r)) {
        v = m.mover_speed_m_s;
      } else {
        // Stand at the exit as at the entry (GPS is heard there) before the mission ends.
        if (!arrived_at_exit_s_) arrived_at_exit_s_ = time_s_;
        if (time_s_ >= *arrived_at_exit_s_ + m.startup_still_s) done_ = true;
      }
    }
    r.robot.Command(v, SteerOnFloor(r, estimates, v));
    return;
  }
  RobotSim& leader = *robots_[0];
  RobotSim& follower = *robots_[1];
  const auto leader_est = estimates.Estimate(RobotId::kLeader);
  const auto follower_est = estimates.Estimate(RobotId::kFollower);
  if (!leader_est || !follower_est) return;
  // The Leader knows the Follower only from what the link delivered.
  const Pose3 follower_heard = leader_heard_follower_ ? leader_heard_follower_->pose
                                                      : SurveyedStart(RobotId::kFollower).pose;
  double leader_hint = leader.route_hint_s;
  const Pose3 leader_view =
      Coordination(leader_est->pose, leader.start_s + leader.odometer_m, &leader_hint);
  leader.route_hint_s = leader_hint;
  const std::optional<double> ranged = RangedDistance(leader_ranges_);
  // In a pipe the Leader places the Follower behind itself along the route at the distance it
  // tracks (ranges carried by odometry): both robots' absolute estimates drift, their distance
  // is measured. On a floor it uses the pose the Follower broadcast.
  Pose3 follower_view = follower_heard;
  double follower_chainage = 0.0;
  if (geometry_.path.Flat()) {
    follower_view = Coordination(follower_heard, follower.start_s + follower.odometer_m,
                                 &follower.route_hint_s);
    follower_chainage = follower.route_hint_s;
  } else {
    follower_chainage = std::max(0.0, leader.route_hint_s - creep_->Separation());
    double hint = follower_chainage;
    follower_view = Coordination(
        Pose3{geometry_.path.Floor(follower_chainage, 0.0).point, Eigen::Quaterniond::Identity()},
        follower_chainage, &hint);
  }
  // The stage machine decides the Leader's move (section 2.2).
  CreepCoordinator::LeaderInput in;
  in.time_s = time_s_;
  in.ranged = ranged;
  in.odometer_m = leader.odometer_m;
  // Odometer chainage drifts by about a percent of the distance driven (slip, tyre radius).
  in.d_max_m = [&] { return extension_->DMax(follower_chainage, 1.0 + 0.01 * leader.odometer_m); };
  in.at_exit = [&] { return AtExit(leader); };
  if (leader_heard_follower_) {
    in.follower = CreepCoordinator::FollowerReport{
        leader_heard_follower_->sent_s, static_cast<CreepStage>(leader_heard_follower_->stage)};
  }
  const CreepCoordinator::LeaderDecision decision = creep_->Leader(in);
  if (decision.next) pending_stage_ = decision.next;
  const double leader_v = decision.speed_m_s;
  if (creep_->Stage() == CreepStage::kDone) {
    if (!arrived_at_exit_s_) arrived_at_exit_s_ = time_s_;
    if (time_s_ >= *arrived_at_exit_s_ + m.startup_still_s) done_ = true;
  }
  leader.robot.Command(leader_v, SteerOnFloor(leader, estimates, leader_v));

  // eq. (1)-(3): point the pan head at where the Leader believes the Follower is.
  pan_->Command(PanAngle(FollowerInPanFrame(leader_view, calibration_.body_p_pan_pivot,
                                            follower_view.world_p_body)));

  // The Follower moves only while it has heard the contraction stage (eq. (4)-(5)).
  double follower_v = 0.0, follower_omega = 0.0;
  CreepCoordinator::FollowerInput heard;
  heard.heard_contract = follower_heard_stage_ == CreepStage::kContract && follower_heard_leader_;
  heard.relayed = RangedDistance(follower_ranges_);
  heard.leader_sent_m = follower_heard_leader_ ? follower_heard_leader_->range_m : 0.0;
  heard.odometer_m = follower.odometer_m;
  const CreepCoordinator::FollowerDecision closing = creep_->Follower(heard);
  if (closing.contracting) {
    const double separation = closing.separation_m;
    // On a floor: eq. (5) towards the pose the Leader broadcast. In a pipe: towards the point
    // of the route the tracked distance ahead of the Follower's own chainage.
    Pose3 steer_frame = follower_est->pose;
    Eigen::Vector3d target = follower_heard_leader_->pose.world_p_body;
    if (!geometry_.path.Flat()) {
      double own_hint = follower.route_hint_s;
      steer_frame =
          Coordination(follower_est->pose, follower.start_s + follower.odometer_m, &own_hint);
      follower.route_hint_s = own_hint;
      target = geometry_.path.Floor(own_hint + separation, 0.0).point +
               calibration_.wheel_radius_m * geometry_.path.Floor(own_hint + separation, 0.0).normal;
    }
    // eq. (4) on the distance the Follower tracks, eq. (5) on the bearing to the target.
    const FollowerCommand c = FollowLeader(steer_frame, target, separation, m.d_min_m, m.k_p,
                                           m.k_omega, m.mover_speed_m_s);
    follower_v = c.v_m_s;
    follower_omega = c.omega_rad_s;
    if (!geometry_.path.Flat()) {
      // In a pipe the wall, not the estimate, decides where the floor is: the bearing term is
      // limited so that estimate error cannot steer the Follower up the wall, and the
      // invert-keeping reflex does the rest.
      constexpr double kBearingAuthority = 0.25;  // rad/s
      follower_omega = std::clamp(follower_omega, -kBearingAuthority, kBearingAuthority) +
                       SteerOnFloor(follower, estimates, follower_v);
    }
    if (follower_v <= 0.0) follower_omega = 0.0;
  }
  follower.robot.Command(follower_v, follower_omega);
}

void Simulator::Broadcast(MeasurementSink& sink, const PoseProvider& estimates) {
  if (!channel_) return;
  if (tick_ % broadcast_every_ == 0) {
    for (const auto& r : robots_) {
      const auto est = estimates.Estimate(r->id);
      if (!est) continue;
      BroadcastMessage m;
      m.from = r->id;
      m.kind = static_cast<std::uint8_t>(BroadcastKind::kPose);
      m.pose = est->pose;
      if (r->id == RobotId::kLeader) m.range_m = static_cast<float>(creep_->Separation());
      // The Leader sends the creep stage it decided; the Follower sends "contract" while it
      // closes in and "extend" once it has arrived at D_min (or is idle).
      m.stage = static_cast<std::uint8_t>(
          r->id == RobotId::kLeader ? creep_->Stage() : creep_->FollowerReportedStage());
      channel_->Send(m, time_s_);
    }
  }
  for (const BroadcastMessage& m : channel_->Deliver(time_s_)) {
    const RobotId to = m.from == RobotId::kLeader ? RobotId::kFollower : RobotId::kLeader;
    if (to == RobotId::kFollower) {
      if (static_cast<BroadcastKind>(m.kind) == BroadcastKind::kRange) {
        follower_ranges_.emplace_back(m.received_s, m.range_m);
        if (follower_ranges_.size() > 8) follower_ranges_.pop_front();
      }
      if (static_cast<BroadcastKind>(m.kind) == BroadcastKind::kPose) {
        if (!follower_heard_leader_ || m.sent_s >= follower_heard_leader_->sent_s) {
          follower_heard_leader_ = m;
          follower_heard_stage_ = static_cast<CreepStage>(m.stage);
        }
      }
    } else if (static_cast<BroadcastKind>(m.kind) == BroadcastKind::kPose) {
      if (!leader_heard_follower_ || m.sent_s >= leader_heard_follower_->sent_s) {
        leader_heard_follower_ = m;
      }
    }
    sink.OnBroadcast(to, m);
  }
}

void Simulator::Sense(MeasurementSink& sink, const TruthCallback& truth) {
  for (auto& rp : robots_) {
    RobotSim& r = *rp;
    const auto& h = r.history;
    // IMU sample for the previous tick, by differences of the true IMU trajectory.
    if (h.size() >= 3) {
      const StampedPose& a = h[h.size() - 3];
      const StampedPose& b = h[h.size() - 2];
      const StampedPose& c = h[h.size() - 1];
      const Eigen::Vector3d lever = calibration_.body_p_imu;
      const Eigen::Vector3d pa = a.pose.ToWorld(lever), pb = b.pose.ToWorld(lever),
                            pc = c.pose.ToWorld(lever);
      const Eigen::Vector3d accel = (pc - 2.0 * pb + pa) / (dt_ * dt_);
      const Eigen::Vector3d omega =
          LogSO3(b.pose.world_q_body.conjugate() * c.pose.world_q_body) / dt_;
      const Eigen::Vector3d force =
          b.pose.world_q_body.conjugate() * (accel + Eigen::Vector3d(0, 0, kGravity));
      const ImuSample sample = r.imu.Measure(b.stamp_s, omega, force, b.pose.world_q_body);
      r.last_imu = sample;
      sink.OnImu(r.id, sample);
      ++stats_.imu_samples;
    }
    if (tick_ % encoder_every_ == 0) {
      const RobotState& st = r.robot.State();
      const WheelTicks t = r.encoder.Measure(time_s_, st.wheel_left_rad, st.wheel_right_rad);
      const double metres_per_tick = calibration_.MetresPerTick();
      r.odometer_m += 0.5 * std::abs(static_cast<double>((t.left_ticks - r.last_ticks.left_ticks) +
                                                         (t.right_ticks - r.last_ticks.right_ticks))) *
                      metres_per_tick;
      r.last_ticks = t;
      sink.OnWheelTicks(r.id, t);
      ++stats_.encoder_samples;
    }
    if (tick_ % truth_every_ == 0 && truth) truth(r.id, h.back());
    if (tick_ % gps_every_ == 0) {
      if (const auto fix = r.gps.Measure(time_s_, h.back().pose)) {
        sink.OnGps(r.id, *fix);
        ++stats_.gps_fixes;
        r.last_fix = fix;
        const double at = geometry_.path.Project(fix->world_p_antenna, r.robot.State().s_m, 5.0);
        auto& count = at > 0.5 * geometry_.path.Length() ? stats_.gps_fixes_at_exit : stats_.gps_fixes_at_entry;
        ++count[static_cast<int>(r.id)];
      }
    }
  }
  // The Leader's (or the baseline robot's) LiDAR: a sweep per frame_spacing of odometry.
  RobotSim& scanner = *robots_.front();
  if (lidar_) {
    if (!scanner.sweep_start_s && scanner.odometer_m >= scanner.next_lidar_at_m &&
        time_s_ >= world_.mission.startup_still_s) {
      scanner.sweep_start_s = time_s_;
      scanner.next_lidar_at_m = scanner.odometer_m + world_.sensors.lidar.frame_spacing_m;
    }
    if (scanner.sweep_start_s &&
        time_s_ >= *scanner.sweep_start_s + world_.sensors.lidar.sweep_period_s) {
      const auto& h = scanner.history;
      auto pose_at = [&h](double t) {
        for (std::size_t i = h.size() - 1; i > 0; --i) {
          if (h[i - 1].stamp_s <= t) return Interpolate(h[i - 1], h[i], t);
        }
        return h.front().pose;
      };
      const LidarScan scan = lidar_->Sweep(*scanner.sweep_start_s, pose_at, *geometry_.caster);
      sink.OnLidar(scan);
      ++stats_.lidar_frames;
      stats_.lidar_rays = lidar_->RaysCast();
      scanner.sweep_start_s.reset();
    }
  }
  if (ultrasonic_ && tick_ % range_every_ == 0 && time_s_ >= world_.mission.startup_still_s) {
    const UltrasonicResult u =
        ultrasonic_->Measure(time_s_, robots_[0]->history.back().pose, pan_->Angle(),
                             robots_[1]->history.back().pose, *geometry_.caster);
    ++stats_.range_attempts;
    if (!u.line_of_sight) ++stats_.line_of_sight_lost;
    if (!u.follower_in_cone) ++stats_.follower_outside_cone;
    switch (u.source) {
      case EchoSource::kFollower: ++stats_.range_from_follower; break;
      case EchoSource::kWall: ++stats_.range_from_wall; break;
      case EchoSource::kOutlier: ++stats_.range_outliers; break;
      case EchoSource::kDropout: ++stats_.range_dropouts; break;
      case EchoSource::kNothing: ++stats_.range_none; break;
    }
    if (u.reading) {
      ++stats_.range_readings;
      sink.OnRange(*u.reading);
      leader_ranges_.emplace_back(time_s_, u.reading->range_m);
      if (leader_ranges_.size() > 8) leader_ranges_.pop_front();
      // The Leader relays each range to the Follower over the link.
      BroadcastMessage m;
      m.from = RobotId::kLeader;
      m.kind = static_cast<std::uint8_t>(BroadcastKind::kRange);
      m.range_m = u.reading->range_m;
      m.stage = static_cast<std::uint8_t>(creep_->Stage());
      channel_->Send(m, time_s_);
    }
  }
}

bool Simulator::Step(MeasurementSink& sink, const PoseProvider& estimates,
                     const TruthCallback& truth) {
  if (done_) return false;
  if (tick_ % control_every_ == 0) {
    if (options_.kind == MissionKind::kCooperative) pending_stage_ = creep_->StartupEnds(time_s_);
    Control(estimates);
    if (pending_stage_) {
      SetStage(*pending_stage_, sink);
      pending_stage_.reset();
      Control(estimates);  // act on the new stage in the same tick
    }
    if (done_) {
      stats_.status = "completed";
      stats_.mission_time_s = time_s_;
      return false;
    }
  }
  ++tick_;
  time_s_ = tick_ * dt_;
  for (auto& rp : robots_) {
    RobotSim& r = *rp;
    const PathPoint here = geometry_.path.At(r.robot.State().s_m);
    const double step = r.robot.State().ground_travel_m - r.last_ground_travel_m;
    r.last_ground_travel_m = r.robot.State().ground_travel_m;
    const Eigen::Vector2d slip = r.slip.Update(here, time_s_, step, r.robot.Moving());
    r.robot.Step(geometry_.path, dt_, slip.x(), slip.y());
    const RobotState& st = r.robot.State();
    const double radius = here.radius_m;
    if (radius > 0.0) {
      const double angle = std::abs(st.lateral_m) / radius;
      stats_.max_lateral_angle_deg = std::max(stats_.max_lateral_angle_deg, angle * 180.0 / M_PI);
      if (angle > kLateralLimit) {
        stats_.status = std::string("robot left the floor: ") + RobotName(r.id) + " at chainage " +
                        std::to_string(st.s_m);
        done_ = true;
      }
    }
    stats_.travelled_m[static_cast<int>(r.id)] = st.ground_travel_m;
  }
  if (robots_.size() > 1) {
    // The Follower cannot drive through the Leader: bodies touch at one diameter (along the
    // route in a pipe; anywhere on a floor, where the Follower steers straight at the Leader).
    const double contact = 2.0 * calibration_.body_radius_m;
    if (geometry_.path.Flat()) {
      robots_[1]->robot.KeepAwayFrom(geometry_.path, robots_[0]->robot.FloorPoint(geometry_.path), contact);
    } else {
      robots_[1]->robot.LimitChainage(robots_[0]->robot.State().s_m - contact);
    }
  }
  for (auto& r : robots_) {  // the truth after the contact (the Follower held back)
    r->history.push_back({time_s_, r->robot.TruePose(geometry_.path)});
    while (r->history.size() > 64) r->history.pop_front();
  }
  if (pan_) pan_->Step(dt_);
  if (robots_.size() > 1 && time_s_ > world_.mission.startup_still_s) {
    const double d = TrueSeparation();
    stats_.min_separation_m = std::min(stats_.min_separation_m, d);
    stats_.max_separation_m = std::max(stats_.max_separation_m, d);
  }
  Sense(sink, truth);
  Broadcast(sink, estimates);
  if (channel_) {
    stats_.broadcast_sent = channel_->Sent();
    stats_.broadcast_lost = channel_->Lost();
  }
  stats_.slip_events = 0;
  for (const auto& r : robots_) stats_.slip_events += r->slip.Events();
  stats_.mission_time_s = time_s_;
  if (time_s_ > time_limit_s_ && !done_) {
    stats_.status = "time limit reached";
    done_ = true;
  }
  return !done_;
}

}  // namespace pipeslam
