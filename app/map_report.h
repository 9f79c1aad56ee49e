// The map part of a run: writes the cooperative map's files, measures every map against the
// true surface, and runs the LiDAR-only ICP peer on the Leader's sweeps (report.json "map").
#pragma once

#include <memory>
#include <nlohmann/json.hpp>

#include "geometry/world_geometry.h"
#include "mission_runner.h"
#include "run_folder.h"

namespace pipeslam {

class MapEvaluation {
 public:
  explicit MapEvaluation(const WorldGeometry& geometry);
  ~MapEvaluation();
  // Quality of run.map against the truth (and, with files, writes map/cloud.pcd, cloud.ply,
  // octomap.bt into the folder).
  nlohmann::json Evaluate(const MissionRun& run, RunFolder* files) const;
  // The LiDAR-only peer on run.map's sweeps: trajectory (written as icp/leader.tum), APE,
  // degeneracy figures.
  nlohmann::json IcpPeer(const MissionRun& run, RunFolder& folder) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pipeslam
