// Wires one mission together: simulator -> (recorder, estimator) with the controllers reading
// the estimator. Used by `simulate`, `bench` and the tests, so all run the same loop.
#pragma once

#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/types.h"
#include "estimation/cooperative_estimator.h"
#include "geometry/world_geometry.h"
#include "mapping/icp_peer_worker.h"
#include "mapping/map_builder.h"
#include "mapping/shaped_trajectory.h"
#include "simulator.h"
#include "world/world.h"

namespace pipeslam {

enum class EstimatorKind { kDeadReckoning, kFactorGraph };

// The live state of a mission, for the web stream: what the estimator believes and what is true.
struct MissionSnapshot {
  double fraction = 0.0;        // along the route
  double mission_time_s = 0.0;
  CreepStage stage = CreepStage::kStartup;
  std::map<RobotId, StampedPose> truth;
  std::map<RobotId, StampedPose> estimate;
};

struct MissionRun {
  SimulationStats stats;
  std::vector<RobotId> robots;
  // The simulator's truth thinned to where interpolation needs it (TruthThinner: within 0.1 mm
  // and 0.1 mrad): read it at a stamp with TruthAt, not by the nearest pose.
  std::map<RobotId, std::vector<StampedPose>> truth;
  // The controllers' estimate without the graph (EstimatorKind::kDeadReckoning), without the rows
  // of a robot standing still (DropStationaryRepeats); empty with the graph.
  std::map<RobotId, std::vector<StampedPose>> dead_reckoning;
  std::map<RobotId, StampedPose> initial;  // the surveyed start the estimators were given
  // Factor-graph estimator only: online (sliding window) and smoothed keyframe trajectories.
  std::map<RobotId, std::vector<StampedPose>> online;
  std::map<RobotId, std::vector<StampedPose>> smoothed;
  EstimatorStats estimator;
  // The LiDAR robot's map (factor graph with LiDAR and request.map only): built online, then
  // rebuilt with the smoothed trajectory. Its scans stay in it for the LiDAR-only peer.
  std::unique_ptr<MapBuilder> map;
  RobotId mapped_robot = RobotId::kLeader;
  // request.icp_peer only: the LiDAR-only peer, fed the map's sweeps while the mission ran and
  // perhaps still registering the last of them (IcpPeerWorker::Finish waits).
  std::unique_ptr<IcpPeerWorker> icp_peer;
  double map_online_s = 0.0;   // wall time mapping while the mission ran
  double map_rebuild_s = 0.0;  // wall time of the rebuild with smoothed poses
  // The rebuild's column poses placed along the mapped robot's own motion between keyframes
  // (mapping/shaped_trajectory.h), and those interpolated linearly (no motion heard there).
  long map_poses_shaped = 0;
  long map_poses_linear = 0;
  // Without a recording: the mapped robot's motion heard while the mission ran, for the rebuild.
  std::unique_ptr<ShapedTrajectory> motion;
  double wall_time_s = 0.0;
  std::uint64_t recording_bytes = 0;
  long recording_records = 0;
};

struct MissionRequest {
  const World* world = nullptr;
  std::string world_yaml;  // stored in the recording's metadata so a replay needs nothing else
  const WorldGeometry* geometry = nullptr;
  SimulationOptions options;
  EstimatorKind estimator = EstimatorKind::kDeadReckoning;
  // The estimator's settings; by default derived from the world's noise (estimator_settings.h).
  std::optional<EstimatorSettings> estimator_settings;
  std::optional<std::filesystem::path> recording;  // write the recording here
  // With a recording and a map: the mapped robot's sweeps go to this file instead (a recording
  // of them alone), are read back from it for the map's rebuild, and the file is then removed.
  // For a map that nothing replays (the baseline's: its estimator reads no LiDAR, and its map is
  // built once, for the comparison).
  std::optional<std::filesystem::path> sweep_spool;
  std::optional<MapSettings> map;                  // build the map (factor graph, LiDAR on)
  std::vector<MapListener*> map_listeners;         // told of each map increment while running
  // Called before the map is rebuilt at the mission's end: it may wait for another mission's
  // turn (a run's baseline waits for the cooperative mission's end, so that no two of these
  // memory peaks coincide).
  std::function<void()> before_map;
  // Called once the mission's robots have stopped, before its mission-end smoothing (the
  // estimate's real-time part is over).
  std::function<void()> after_mission;
  // Also register the mapped robot's sweeps with the LiDAR-only ICP peer while running, on a
  // thread of its own (MissionRun::icp_peer).
  bool icp_peer = false;
  std::function<void(double fraction, const Simulator&)> progress;
  // Called about every 10 s of mission time; returning false cancels the mission (its status
  // becomes "cancelled" and nothing is smoothed or mapped again).
  std::function<bool(const MissionSnapshot&)> observer;
};

MissionRun RunMission(const MissionRequest& request);

// Metadata JSON stored in a recording header.
std::string RecordingMetadata(const MissionRequest& request, const Simulator& sim);

}  // namespace pipeslam
