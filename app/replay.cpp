#include "replay.h"

#include <nlohmann/json.hpp>
#include <stdexcept>

#include "eval/tum_io.h"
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

ReplayResult ReplayIntoFactorGraph(const std::filesystem::path& recording) {
  const nlohmann::json meta = Metadata(recording);
  EstimatorSettings settings;
  settings.cooperative = meta.at("mission").get<std::string>() == "cooperative";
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
  return result;
}

}  // namespace pipeslam
