// The map part of a run: writes the cooperative map's files, measures every map against the
// true surface, and runs the LiDAR-only ICP peer on the Leader's sweeps (report.json "map").
#pragma once

#include <atomic>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>

#include "eval/map_quality.h"
#include "geometry/world_geometry.h"
#include "mapping/surface_mesh.h"
#include "mission_runner.h"
#include "report_sections.h"
#include "run_folder.h"

namespace pipeslam {

class IcpOdometry;

// The pipe-surface mesh of a map's points, with normals turned towards the sensor positions of the
// trajectory the map was built with (from the map thinned to 10 cm: the mesh's grid needs no more).
std::vector<SurfaceTile> MapSurface(const std::vector<Eigen::Vector3f>& map_points,
                                    const std::vector<StampedPose>& trajectory);

class MapEvaluation {
 public:
  // tiles_by_route: the local figures' tiles are stretches of the route (a pipe network), else
  // cubes of space (a room: LocalMapSettings::by_route).
  explicit MapEvaluation(const WorldGeometry& geometry, bool tiles_by_route = true);
  ~MapEvaluation();
  // Quality of run.map against the truth (and, with files, writes map/cloud.ply, octomap.bt and
  // the surface mesh into the folder; map/cloud.pcd too when asked: the PLY holds the same
  // points and nothing of pipeslam reads the PCD). The map's voxels and OctoMap are freed once
  // its points are taken and its files written (MapBuilder::DropMap): run.map is empty
  // afterwards. Throws std::invalid_argument for a run without a map.
  nlohmann::json Evaluate(MissionRun& run, RunFolder* files, bool with_pcd = false) const;
  // The report's figures of a map's points without its files (the baseline's map, which is
  // only measured: its builder can be freed first). run: for its mapping times.
  nlohmann::json Measure(const MapStats& stats, const std::vector<Eigen::Vector3f>& points,
                         const MissionRun& run) const;
  // The quality figures alone, of any set of map points.
  MapQuality Quality(const std::vector<Eigen::Vector3f>& points) const;
  // The same figures after each 10 m tile of the route is rigidly aligned to the truth
  // (report.json "map.*.local"); route: the trajectory the map was built with (RouteAlong).
  LocalMapQuality Local(const std::vector<Eigen::Vector3f>& points, const MapRoute& route) const;
  // The LiDAR-only peer's report, once it has registered the mapped robot's sweeps
  // (IcpPeerWorker, fed while the mission ran): its trajectory (written as icp/leader.tum), APE
  // against the robot's truth, degeneracy figures. busy_s: the registration's own time. Nothing
  // when there is nothing to report (no sweeps registered, or no truth).
  std::optional<IcpPeerFigures> IcpPeerReport(const IcpOdometry& icp,
                                              const std::vector<StampedPose>& truth,
                                              RunFolder& folder, double busy_s) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pipeslam
