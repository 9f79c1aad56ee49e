#include "replay.h"

#include <nlohmann/json.hpp>
#include <stdexcept>

#include "estimator_settings.h"
#include "eval/tum_io.h"
#include "world/world_loader.h"
#include "io/recording.h"
#include "odometry/dead_reckoning_estimator.h"

namespace pipeslam {
namespace {

StampedPose PoseFromJson(const nlohmann::json& j) {
  StampedPose p;
  p.stamp_s = j.at("stamp_s").get<double>();
  const auto t = j.at("position_m");
  const auto q = j.at("quaternion_xyzw");
  p.pose.world_p_body = {t[0].get<double>(), t[1].get<double>(), t[2].get<double>()};
  p.pose.world_q_body = Eigen::Quaterniond(q[3].get<double>(), q[0].get<double>(),
                                           q[1].get<double>(), q[2].get<double>());
  return p;
}

}  // namespace

namespace {

nlohmann::json Metadata(const std::filesystem::path& recording) {
  const std::string metadata = ReadRecordingMetadata(recording);
  nlohmann::json meta;
  try {
    meta = nlohmann::json::parse(metadata);
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(recording.string() + ": metadata is not JSON: " + e.what());
  }
  return meta;
}

// The world the mission ran in, from the copy of its file in the metadata.
World RecordedWorld(const nlohmann::json& meta, const std::filesystem::path& recording) {
  if (!meta.contains("world_yaml") || !meta.at("world_yaml").is_string()) {
    throw std::runtime_error(recording.string() + ": metadata holds no world_yaml");
  }
  return LoadWorldText(meta.at("world_yaml").get<std::string>(), recording.string() + " (world_yaml)");
}

// Adds every robot the recording names to the estimator, at its recorded initial pose.
template <typename Estimator>
std::vector<RobotId> AddRecordedRobots(const nlohmann::json& meta, Estimator& estimator) {
  std::vector<RobotId> robots;
  const auto& poses = meta.at("initial_poses");
  for (RobotId id : {RobotId::kLeader, RobotId::kFollower, RobotId::kBaseline}) {
    if (!poses.contains(RobotName(id))) continue;
    estimator.AddRobot(id, PoseFromJson(poses.at(RobotName(id))));
    robots.push_back(id);
  }
  return robots;
}

template <typename Estimator>
long Replay(const std::filesystem::path& recording, Estimator& estimator, ReplayResult& result) {
  return ReplayRecording(recording, estimator, [&](RobotId id, const StampedPose& p) {
           result.truth[id].push_back(p);
         }).records;
}

}  // namespace

std::map<RobotId, StampedPose> RecordedInitialPoses(const std::filesystem::path& recording) {
  struct Collect {
    std::map<RobotId, StampedPose> poses;
    void AddRobot(RobotId id, const StampedPose& p) { poses[id] = p; }
  } collect;
  AddRecordedRobots(Metadata(recording), collect);
  return collect.poses;
}

ReplayResult ReplayIntoFactorGraph(const std::filesystem::path& recording,
                                   const std::function<void(EstimatorSettings&)>& adjust) {
  const nlohmann::json meta = Metadata(recording);
  // A recording made without its world file (some benchmarks) replays with the defaults.
  EstimatorSettings settings = meta.value("world_yaml", std::string()).empty()
                                   ? EstimatorSettings{}
                                   : EstimatorSettingsFor(RecordedWorld(meta, recording));
  settings.cooperative = meta.at("mission").get<std::string>() == "cooperative";
  if (adjust) adjust(settings);
  CooperativeEstimator estimator(RobotCalibration{}, settings);
  const std::vector<RobotId> robots = AddRecordedRobots(meta, estimator);
  ReplayResult result;
  result.records = Replay(recording, estimator, result);
  estimator.Finish();
  result.estimator = estimator.Stats();
  for (RobotId id : robots) result.estimates[id] = estimator.Smoothed(id);
  return result;
}

ReplayResult ReplayIntoDeadReckoning(const std::filesystem::path& recording) {
  const nlohmann::json meta = Metadata(recording);
  DeadReckoningEstimator estimator{RobotCalibration{}};
  const std::vector<RobotId> robots = AddRecordedRobots(meta, estimator);
  ReplayResult result;
  result.records = Replay(recording, estimator, result);
  for (RobotId id : robots) result.estimates[id] = DropStationaryRepeats(estimator.Trajectory(id));
  result.estimator.refused = estimator.Refused();
  return result;
}

}  // namespace pipeslam
