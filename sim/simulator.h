// The closed-loop mission simulator. Each tick (the IMU period) it moves the true robots with
// the commands their controllers gave, produces every sensor's measurement that falls due,
// hands them to the engine through the MeasurementSink, and lets the controllers act on the
// engine's *estimated* poses (PoseProvider) and on what the broadcast link delivered.
//
// Two missions: the cooperative creep of Leader and Follower (paper, section 2.2), and the
// baseline (one robot driving the same route continuously, the paper's IMU+Odom strategy).
#pragma once

#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "control/creep_coordinator.h"
#include "control/extension_limit.h"
#include "control/pan_head.h"
#include "core/measurement_sink.h"
#include "core/pose_provider.h"
#include "geometry/world_geometry.h"
#include "robot/diff_drive_robot.h"
#include "sensors/broadcast_channel.h"
#include "sensors/gps_receiver.h"
#include "sensors/imu_model.h"
#include "sensors/lidar_sensor.h"
#include "sensors/slip_model.h"
#include "sensors/ultrasonic_sensor.h"
#include "sensors/wheel_encoder.h"
#include "world/world.h"

namespace pipeslam {

enum class MissionKind { kCooperative, kBaseline };

struct SimulationOptions {
  std::uint64_t seed = 1;
  MissionKind kind = MissionKind::kCooperative;
  bool lidar = true;
  double truth_rate_hz = 50.0;  // ground-truth log, on the encoder clock
};

struct SimulationStats {
  std::string status = "running";  // completed | time limit reached | robot left the floor
  double mission_time_s = 0.0;
  double route_length_m = 0.0;
  double travelled_m[kRobotCount] = {0, 0, 0};
  int creep_cycles = 0;
  long imu_samples = 0, encoder_samples = 0, gps_fixes = 0, lidar_frames = 0, lidar_rays = 0;
  long range_attempts = 0, range_readings = 0, range_from_follower = 0, range_from_wall = 0,
       range_outliers = 0, range_dropouts = 0, range_none = 0;
  long line_of_sight_lost = 0, follower_outside_cone = 0;
  long broadcast_sent = 0, broadcast_lost = 0;
  int slip_events = 0;
  double min_separation_m = 1e9, max_separation_m = 0.0;  // true, centre to centre, after start
  double max_lateral_angle_deg = 0.0;                    // how far up the wall a robot climbed
  double d_max_min_m = 0.0, d_max_cap_m = 0.0;
  // GPS fixes each robot heard at the route's entry and at its exit (the far opening).
  long gps_fixes_at_entry[kRobotCount] = {0, 0, 0};
  long gps_fixes_at_exit[kRobotCount] = {0, 0, 0};
  // The robots stop at the exit once a fix says they are there; without one they creep on
  // for up to their chainage uncertainty. True when that search ran out with no fix.
  bool exit_without_fix = false;
};

class Simulator {
 public:
  using TruthCallback = std::function<void(RobotId, const StampedPose&)>;

  Simulator(const World& world, const WorldGeometry& geometry, const SimulationOptions& options);
  ~Simulator();

  // Robots that take part, where each truly starts, and where the operator's survey at the
  // entry puts it (the truth perturbed by sensors.survey's sigmas: what the estimators and the
  // controllers are told).
  std::vector<RobotId> Robots() const;
  StampedPose InitialPose(RobotId robot) const;
  StampedPose SurveyedStart(RobotId robot) const;

  // One tick. Returns false once the mission has ended (completed or given up).
  bool Step(MeasurementSink& sink, const PoseProvider& estimates, const TruthCallback& truth);
  double Time() const { return time_s_; }
  double Progress() const;  // 0..1 along the route
  const SimulationStats& Stats() const { return stats_; }
  double TrueSeparation() const;

 private:
  struct RobotSim;
  void Control(const PoseProvider& estimates);
  void Sense(MeasurementSink& sink, const TruthCallback& truth);
  void Broadcast(MeasurementSink& sink, const PoseProvider& estimates);
  double SteerOnFloor(RobotSim& r, const PoseProvider& estimates, double v);
  // What a robot's software takes as its pose for coordination: in a pipe the pose on the
  // planned route at its odometer chainage (the robots are on the invert by construction, and
  // a dead-reckoned pose drifts sideways by metres per kilometre); on a floor the estimate.
  Pose3 Coordination(const Pose3& estimate, double odometer_chainage_m, double* route_hint_s) const;
  // Centre-to-centre distance from recent ultrasonic readings (median of the last five), if
  // one arrived in the last half second.
  std::optional<double> RangedDistance(const std::deque<std::pair<double, float>>& readings) const;
  void SetStage(CreepStage stage, MeasurementSink& sink);
  // Whether the robot has reached the exit: by its last GPS fix (projected onto the route) if
  // it heard one in the last two seconds; without one, not before its odometer says so, and
  // once it has crept its chainage uncertainty beyond (the search for a fix gives up).
  bool AtExit(RobotSim& r);

  const World& world_;
  const WorldGeometry& geometry_;
  SimulationOptions options_;
  RobotCalibration calibration_;
  double dt_;
  long tick_ = 0;
  double time_s_ = 0.0;
  int encoder_every_, range_every_, gps_every_, broadcast_every_, control_every_, truth_every_;
  std::vector<std::unique_ptr<RobotSim>> robots_;
  const RobotSim& Robot(RobotId robot) const;  // throws for a robot not in this mission
  std::unique_ptr<ExtensionLimit> extension_;
  std::unique_ptr<PanHead> pan_;
  std::unique_ptr<UltrasonicSensor> ultrasonic_;
  std::unique_ptr<BroadcastChannel> channel_;
  std::unique_ptr<LidarSensor> lidar_;
  CreepStage follower_heard_stage_ = CreepStage::kStartup;
  std::optional<BroadcastMessage> leader_heard_follower_, follower_heard_leader_;
  std::optional<CreepStage> pending_stage_;
  std::deque<std::pair<double, float>> leader_ranges_, follower_ranges_;  // (stamp, range)
  std::unique_ptr<CreepCoordinator> creep_;  // the stage machine (section 2.2)
  double end_s_ = 0.0;
  std::optional<double> arrived_at_exit_s_;
  double time_limit_s_ = 0.0;
  bool done_ = false;
  SimulationStats stats_;
};

}  // namespace pipeslam
