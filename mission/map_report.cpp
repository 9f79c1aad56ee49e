#include "map_report.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <tuple>

#include "core/parallel_for.h"
#include "eval/map_quality.h"
#include "eval/trajectory_metrics.h"
#include "eval/tum_io.h"
#include "geometry/route_wall.h"
#include "mapping/icp_odometry.h"
#include "mapping/pose_interpolation.h"
#include "mapping/surface_mesh.h"
#include "mapping/voxel_map.h"
#include "report_sections.h"

namespace pipeslam {

std::vector<SurfaceTile> MapSurface(const std::vector<Eigen::Vector3f>& map_points,
                                    const std::vector<StampedPose>& trajectory) {
  std::vector<Eigen::Vector3f> viewpoints;
  viewpoints.reserve(trajectory.size());
  for (const StampedPose& p : trajectory) {
    viewpoints.push_back(p.pose.ToWorld(RobotCalibration{}.body_p_lidar).cast<float>());
  }
  VoxelMap thinned(0.1);
  std::vector<std::uint8_t> opened;
  thinned.InsertAll(map_points, &opened);
  return ReconstructSurface(thinned.Points(), viewpoints, SurfaceMeshSettings{});
}

struct MapEvaluation::Impl {
  const WorldGeometry* geometry = nullptr;
  std::unique_ptr<SurfaceDistance> truth;
  std::vector<Eigen::Vector3d> wall;
  bool tiles_by_route = true;
};

MapEvaluation::MapEvaluation(const WorldGeometry& geometry, bool tiles_by_route)
    : impl_(std::make_unique<Impl>()) {
  impl_->geometry = &geometry;
  impl_->tiles_by_route = tiles_by_route;
  impl_->truth = std::make_unique<SurfaceDistance>(geometry.mesh);
  impl_->wall = SampleRouteWall(geometry, 0.1);
}

MapEvaluation::~MapEvaluation() = default;

MapQuality MapEvaluation::Quality(const std::vector<Eigen::Vector3f>& points) const {
  return EvaluateMap(points, *impl_->truth, impl_->wall, MapQualitySettings{});
}

LocalMapQuality MapEvaluation::Local(const std::vector<Eigen::Vector3f>& points,
                                     const MapRoute& route) const {
  LocalMapSettings local;
  local.by_route = impl_->tiles_by_route;
  return EvaluateMapLocal(points, *impl_->truth, impl_->wall, route, MapQualitySettings{}, local);
}

nlohmann::json MapEvaluation::Measure(const MapStats& stats,
                                      const std::vector<Eigen::Vector3f>& points,
                                      const MissionRun& run) const {
  const auto t0 = std::chrono::steady_clock::now();
  nlohmann::json j = ToJson(Quality(points));
  // The map was rebuilt with the mapped robot's smoothed trajectory.
  MapRoute route;
  const auto estimate = run.smoothed.find(run.mapped_robot);
  const auto truth = run.truth.find(run.mapped_robot);
  if (estimate != run.smoothed.end() && truth != run.truth.end())
    route = RouteAlong(estimate->second, truth->second);
  j.update({{"scans", stats.scans},
            {"points", stats.points},
            {"octomap", stats.octomap_occupied_leaves + stats.octomap_free_leaves > 0},
            {"octomap_occupied_leaves", stats.octomap_occupied_leaves},
            {"octomap_free_leaves", stats.octomap_free_leaves},
            {"local", ToJson(Local(points, route))},
            {"mapping_online_s", run.map_online_s},
            {"mapping_rebuild_s", run.map_rebuild_s},
            {"rebuild_poses_shaped", run.map_poses_shaped},
            {"rebuild_poses_linear", run.map_poses_linear}});
  j["evaluation_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return j;
}

nlohmann::json MapEvaluation::Evaluate(MissionRun& run, RunFolder* files, bool with_pcd) const {
  if (!run.map)
    throw std::invalid_argument("MapEvaluation::Evaluate: the run has no map (LiDAR off)");
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<Eigen::Vector3f> points = run.map->Points();
  const MapStats stats = run.map->Stats();
  if (files) {
    // The map's own files first: then its voxel table (0.4 GB on kunming) and OctoMap are not
    // held beside the measuring and the mesh, which need only the points.
    if (with_pcd) {
      run.map->WritePcd(files->Path("map/cloud.pcd"));
      files->Register("map/cloud.pcd", "map/cloud");
    }
    MapBuilder::WritePly(points, files->Path("map/cloud.ply"));
    files->Register("map/cloud.ply", "map/cloud");
    run.map->WriteOctomap(files->Path("map/octomap.bt"));
    files->Register("map/octomap.bt", "map/octomap");
  }
  run.map->DropMap();
  nlohmann::json j = Measure(stats, points, run);
  if (files) {
    // The surface mesh, tile by tile, with an index of the tiles' bounds.
    const auto mesh_t0 = std::chrono::steady_clock::now();
    const auto tiles = MapSurface(points, run.smoothed.at(run.mapped_robot));
    // The vertices' distances from the true wall (some 3 million on kunming), measured on both
    // cores and summed below in the vertices' order, as one loop would.
    std::vector<std::vector<double>> squared(tiles.size());
    const unsigned threads = std::max(1u, MapQualitySettings{}.threads);
    ParallelFor(threads, [&](unsigned thread) {
      for (std::size_t k = thread; k < tiles.size(); k += threads) {
        squared[k].reserve(tiles[k].vertices.size());
        for (const auto& v : tiles[k].vertices) {
          const double e = impl_->truth->Distance(v.cast<double>());
          squared[k].push_back(e * e);
        }
      }
    });
    nlohmann::json index = nlohmann::json::array();
    double area = 0.0, sum2 = 0.0;
    std::size_t triangles = 0, vertices = 0;
    for (std::size_t k = 0; k < tiles.size(); ++k) {
      const SurfaceTile& t = tiles[k];
      const std::string name = "map/mesh/tile_" + std::to_string(t.index[0]) + "_" +
                               std::to_string(t.index[1]) + "_" + std::to_string(t.index[2]) + ".ply";
      WriteTilePly(t, files->Path(name));
      files->Register(name, "map/mesh_tile");
      const double a = t.Area();
      area += a;
      triangles += t.triangles.size();
      for (const double e2 : squared[k]) sum2 += e2;
      vertices += t.vertices.size();
      index.push_back({{"file", name}, {"tile", t.index}, {"min", {t.min.x(), t.min.y(), t.min.z()}},
                       {"max", {t.max.x(), t.max.y(), t.max.z()}}, {"triangles", t.triangles.size()},
                       {"area_m2", a}});
    }
    files->WriteText("map/mesh/tiles.json", "map/mesh_index",
                     nlohmann::json({{"tile_m", SurfaceMeshSettings{}.tile_m}, {"tiles", index}}).dump(1) + "\n");
    j["mesh"] = {
        {"tiles", tiles.size()},
        {"triangles", triangles},
        {"area_m2", area},
        {"vertex_rmse_m", vertices ? std::sqrt(sum2 / vertices) : 0.0},
        {"seconds",
         std::chrono::duration<double>(std::chrono::steady_clock::now() - mesh_t0).count()}};
  }
  j["evaluation_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return j;
}

std::optional<IcpPeerFigures> MapEvaluation::IcpPeerReport(const IcpOdometry& icp,
                                                           const std::vector<StampedPose>& truth,
                                                           RunFolder& folder, double busy_s) const {
  if (icp.Frames().empty() || truth.empty()) return std::nullopt;
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<StampedPose> estimate = icp.Trajectory();
  // The truth at the sweeps' own stamps, so that association is exact.
  std::vector<StampedPose> truth_at;
  for (const auto& p : estimate) truth_at.push_back({p.stamp_s, InterpolatePose(truth, p.stamp_s)});
  WriteTum(folder.Path("icp/leader.tum"), estimate, "LiDAR-only point-to-plane ICP, Leader");
  folder.Register("icp/leader.tum", "trajectory/icp");
  const ApeResult ape = ComputeApe(truth_at, estimate, Alignment::kNone);
  // Degeneracy on straights (where the true robot is not on a bend) against everywhere.
  const RoutePath& path = impl_->geometry->path;
  std::vector<double> straight_eig, straight_axis, all_eig;
  long degenerate = 0, iterations = 0;
  double s_hint = 0.0;
  for (std::size_t i = 1; i < icp.Frames().size(); ++i) {
    const IcpFrame& f = icp.Frames()[i];
    all_eig.push_back(f.translation_eigen_min);
    degenerate += f.degenerate;
    iterations += f.iterations;
    s_hint = path.Project(truth_at[i].pose.world_p_body, s_hint, 50.0);
    if (!path.At(s_hint).in_turn) {
      straight_eig.push_back(f.translation_eigen_min);
      straight_axis.push_back(f.information_along_body_x);
    }
  }
  const auto median = [](std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  IcpPeerFigures f;
  f.frames = icp.Frames().size();
  f.ape = ape.stats;
  f.degenerate_frames = degenerate;
  f.iterations_mean = f.frames > 1 ? static_cast<double>(iterations) / (f.frames - 1) : 0.0;
  f.degenerate_threshold = IcpOdometry::kDegenerateBelow;
  f.translation_eigen_min_median = median(all_eig);
  f.straight_frames = straight_eig.size();
  f.straight_translation_eigen_min_median = median(straight_eig);
  f.straight_information_along_axis_median = median(straight_axis);
  f.wall_time_s =
      busy_s + std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return f;
}

}  // namespace pipeslam
