#include "mission_runner.h"

#include <chrono>
#include <deque>
#include <nlohmann/json.hpp>

#include "estimator_settings.h"
#include "eval/trajectory_metrics.h"
#include "eval/tum_io.h"
#include "io/recording.h"
#include "mapping/online_map_feed.h"
#include "mapping/shaped_trajectory.h"
#include "odometry/dead_reckoning_estimator.h"
#include "version.h"

namespace pipeslam {

namespace {

// Remembers the creep stage from the simulator's stage events.
struct StageTracker : IgnoringSink {
  CreepStage stage = CreepStage::kStartup;
  void OnStage(const StageEvent& event) override { stage = event.stage; }
};

}  // namespace
namespace {

nlohmann::json PoseJson(const StampedPose& p) {
  const auto& t = p.pose.world_p_body;
  const auto& q = p.pose.world_q_body;
  return {{"stamp_s", p.stamp_s},
          {"position_m", {t.x(), t.y(), t.z()}},
          {"quaternion_xyzw", {q.x(), q.y(), q.z(), q.w()}}};
}

}  // namespace

std::string RecordingMetadata(const MissionRequest& request, const Simulator& sim) {
  nlohmann::json j;
  j["format"] = "pipeslam-recording";
  j["version"] = kRecordingVersion;
  j["pipeslam_version"] = kPipeslamVersion;
  j["world"] = request.world->name;
  j["world_yaml"] = request.world_yaml;
  j["seed"] = request.options.seed;
  j["mission"] = request.options.kind == MissionKind::kCooperative ? "cooperative" : "baseline";
  j["lidar"] = request.options.lidar && request.world->sensors.lidar.enabled;
  // The mission's sweeps went to a spool that was removed once its map was built.
  if (request.sweep_spool) j["sweeps_recorded"] = false;
  j["imu_rate_hz"] = request.world->sensors.imu.rate_hz;
  nlohmann::json robots = nlohmann::json::object();
  for (RobotId id : sim.Robots()) robots[RobotName(id)] = PoseJson(sim.SurveyedStart(id));
  j["initial_poses"] = robots;
  return j.dump();
}

namespace {

// A recording's LiDAR sweeps, each handed on once the mapped robot's motion has been heard past
// the keyframe after its end: one pass over the recording gives the rebuild both.
class ShapedSweeps final : public IgnoringSink {
 public:
  ShapedSweeps(ShapedTrajectory& motion, const std::function<void(const LidarScan&)>& each)
      : motion_(motion), each_(each) {}
  void OnWheelTicks(RobotId r, const WheelTicks& t) override {
    motion_.OnWheelTicks(r, t);
    Release();
  }
  void OnImu(RobotId r, const ImuSample& s) override { motion_.OnImu(r, s); }
  void OnLidar(const LidarScan& scan) override {
    pending_.push_back(scan);
    Release();
  }
  void Drain() {
    motion_.Finish();
    Release();
  }

 private:
  void Release() {
    while (!pending_.empty()) {
      const LidarScan& scan = pending_.front();
      if (!motion_.Complete(scan.stamp_s + scan.columns * scan.column_period_s)) return;
      each_(scan);
      motion_.ForgetBefore(scan.stamp_s);  // the sweeps come in order
      pending_.pop_front();
    }
  }
  ShapedTrajectory& motion_;
  const std::function<void(const LidarScan&)>& each_;
  std::deque<LidarScan> pending_;  // a sweep or two: the keyframes are 0.25 m apart
};

// Every measurement but the LiDAR's to one sink, the LiDAR's to another (the sweep spool).
class SweepsApart final : public MeasurementSink {
 public:
  SweepsApart(MeasurementSink& rest, MeasurementSink& sweeps) : rest_(rest), sweeps_(sweeps) {}
  void OnWheelTicks(RobotId r, const WheelTicks& t) override { rest_.OnWheelTicks(r, t); }
  void OnImu(RobotId r, const ImuSample& s) override { rest_.OnImu(r, s); }
  void OnLidar(const LidarScan& scan) override { sweeps_.OnLidar(scan); }
  void OnRange(const RangeReading& m) override { rest_.OnRange(m); }
  void OnGps(RobotId r, const GpsFix& f) override { rest_.OnGps(r, f); }
  void OnBroadcast(RobotId to, const BroadcastMessage& m) override { rest_.OnBroadcast(to, m); }
  void OnStage(const StageEvent& e) override { rest_.OnStage(e); }

 private:
  MeasurementSink& rest_;
  MeasurementSink& sweeps_;
};

// The closed loop to the mission's end: the simulator, the estimators and the recording, all
// freed when this returns (before the map is rebuilt). False when the observer cancelled it.
bool SimulateAndEstimate(const MissionRequest& request, MissionRun& run) {
  Simulator sim(*request.world, *request.geometry, request.options);
  run.robots = sim.Robots();
  DeadReckoningEstimator dead_reckoning{RobotCalibration{}};
  EstimatorSettings es = request.estimator_settings ? *request.estimator_settings
                                                    : EstimatorSettingsFor(*request.world);
  es.cooperative = request.options.kind == MissionKind::kCooperative;
  CooperativeEstimator graph(RobotCalibration{}, es);
  for (RobotId id : run.robots) {
    run.initial[id] = sim.SurveyedStart(id);
    dead_reckoning.AddRobot(id, run.initial[id]);
    graph.AddRobot(id, run.initial[id]);
  }
  const bool use_graph = request.estimator == EstimatorKind::kFactorGraph;
  const PoseProvider& estimates =
      use_graph ? static_cast<const PoseProvider&>(graph) : dead_reckoning;
  std::optional<RecordingWriter> recorder, spool;
  std::optional<SweepsApart> apart;
  MeasurementTee tee;
  if (request.recording) {
    const std::string metadata = RecordingMetadata(request, sim);
    recorder.emplace(*request.recording, metadata);
    if (request.sweep_spool) {
      spool.emplace(*request.sweep_spool, metadata);
      apart.emplace(*recorder, *spool);
      tee.Add(&*apart);
    } else {
      tee.Add(&*recorder);
    }
  }
  // The dead reckoning is the estimate only without the graph (`simulate`); a graph's mission
  // does not run it (nothing reads it, and its trajectory holds a pose per encoder sample).
  if (!use_graph) tee.Add(&dead_reckoning);
  if (use_graph) tee.Add(&graph);
  std::unique_ptr<OnlineMapFeed> map_feed;
  if (use_graph && request.map && request.options.lidar) {
    // With a recording the sweeps are read back from it for the rebuild, not held all mission.
    MapSettings map_settings = *request.map;
    if (request.recording) map_settings.keep_scans = false;
    run.map = std::make_unique<MapBuilder>(RobotCalibration{}, map_settings);
    for (MapListener* listener : request.map_listeners) run.map->AddListener(listener);
    if (request.icp_peer) {
      run.icp_peer = std::make_unique<IcpPeerWorker>(RobotCalibration{}, IcpSettings{},
                                                     StampedPose{0.0, run.initial.at(run.mapped_robot).pose});
      run.map->SetScanTap([peer = run.icp_peer.get()](const LidarScan& scan, const Eigen::Quaterniond& gyro) {
        peer->Push(scan, gyro);
      });
    }
    run.mapped_robot = run.robots.front();  // the LiDAR rides on the first robot
    map_feed = std::make_unique<OnlineMapFeed>(run.mapped_robot, graph, *run.map);
    tee.Add(map_feed.get());
    if (!request.recording) {  // else the rebuild reads the motion back with the sweeps
      run.motion = std::make_unique<ShapedTrajectory>(run.mapped_robot, RobotCalibration{});
      tee.Add(run.motion.get());
    }
  }
  // The truth is kept where interpolation needs it (eval/trajectory_metrics.h), in memory and in
  // the recording alike: a kept pose comes out once a later one shows it is needed.
  std::map<RobotId, TruthThinner> thinners;
  std::vector<StampedPose> kept;
  const auto keep = [&](RobotId id) {
    for (const StampedPose& k : kept) {
      run.truth[id].push_back(k);
      if (recorder) recorder->OnTruth(id, k);
    }
    kept.clear();
  };
  MissionSnapshot snapshot;
  auto truth = [&](RobotId id, const StampedPose& p) {
    snapshot.truth[id] = p;
    thinners[id].Add(p, kept);
    keep(id);
  };
  const auto flush_truth = [&] {
    for (auto& [id, thinner] : thinners) {
      thinner.Flush(kept);
      keep(id);
    }
  };
  StageTracker stages;
  tee.Add(&stages);
  long steps = 0;
  double next_snapshot_s = 0.0;
  bool cancelled = false;
  auto observe = [&] {
    snapshot.fraction = sim.Progress();
    snapshot.mission_time_s = sim.Time();
    snapshot.stage = stages.stage;
    for (RobotId id : run.robots) {
      if (auto e = estimates.Estimate(id)) snapshot.estimate[id] = *e;
    }
    return request.observer(snapshot);
  };
  while (sim.Step(tee, estimates, truth)) {
    if (request.progress && (++steps % 2000) == 0) request.progress(sim.Progress(), sim);
    if (request.observer && sim.Time() >= next_snapshot_s) {
      next_snapshot_s = sim.Time() + 10.0;
      if (!observe()) {
        cancelled = true;
        break;
      }
    }
  }
  flush_truth();
  if (request.progress) request.progress(sim.Progress(), sim);
  if (request.observer && !cancelled) observe();
  run.stats = sim.Stats();
  if (cancelled) {
    run.stats.status = "cancelled";
    if (recorder) recorder->Close();
    return false;  // an unclosed spool removes itself
  }
  if (spool) spool->Close();
  // Nothing reads the map made while the mission ran once it has ended (the live frames keep
  // their own points), and its rebuild starts from nothing: freed before the mission-end
  // smoothing, it is not held beside the smoothing's problem.
  if (run.map) run.map->DropMap();
  if (!use_graph) {
    for (RobotId id : run.robots) {
      run.dead_reckoning[id] = DropStationaryRepeats(dead_reckoning.Trajectory(id));
    }
  }
  if (request.after_mission) request.after_mission();
  if (use_graph) {
    graph.Finish();
    for (RobotId id : run.robots) {
      run.online[id] = graph.Online(id);
      run.smoothed[id] = graph.Smoothed(id);
    }
    run.estimator = graph.Stats();
  }
  if (recorder) {
    recorder->Close();
    run.recording_bytes = recorder->Bytes();
    run.recording_records = recorder->Records();
  }
  return true;
}

}  // namespace

MissionRun RunMission(const MissionRequest& request) {
  const auto start = std::chrono::steady_clock::now();
  MissionRun run;
  const bool completed = SimulateAndEstimate(request, run);
  if (completed && run.map) {  // a map exists only with the graph
    if (request.before_map) request.before_map();
    run.map_online_s = run.map->Seconds();
    // Each sweep's columns placed along the robot's motion between the smoothed keyframes.
    std::unique_ptr<ShapedTrajectory> motion = std::move(run.motion);
    if (!motion) motion = std::make_unique<ShapedTrajectory>(run.mapped_robot, RobotCalibration{});
    motion->SetKeyframes(run.smoothed.at(run.mapped_robot));
    const auto pose_at = [&](double t) { return motion->PoseAt(t); };
    if (request.recording) {
      if (request.sweep_spool) {
        // The sweeps are in a spool of their own and the motion in the recording: the motion
        // first, kept only around the sweeps.
        motion->KeepOnlyAround(run.map->SweepSpans());
        ReplayRecording(*request.recording, *motion);
      }
      const std::filesystem::path& sweeps_from =
          request.sweep_spool ? *request.sweep_spool : *request.recording;
      run.map->RebuildFrom(
          [&](const std::function<void(const LidarScan&)>& each) {
            ShapedSweeps sweeps(*motion, each);
            ReplayRecording(sweeps_from, sweeps);
            sweeps.Drain();
          },
          pose_at);
    } else {
      motion->Finish();
      run.map->Rebuild(pose_at);
    }
    run.map_poses_shaped = motion->ShapedQueries();
    run.map_poses_linear = motion->LinearQueries();
    run.map_rebuild_s = run.map->Seconds() - run.map_online_s;
  }
  if (request.sweep_spool) {
    // Absent when the mission was cancelled (an unclosed spool removes itself).
    std::error_code ignored;
    std::filesystem::remove(*request.sweep_spool, ignored);
  }
  run.wall_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return run;
}

}  // namespace pipeslam
