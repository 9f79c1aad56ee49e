#include "run_scene_loader.h"

#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "eval/map_quality.h"
#include "eval/trajectory_metrics.h"
#include "eval/tum_io.h"
#include "geometry/route_path.h"
#include "geometry/world_geometry.h"
#include "io/ply_reader.h"
#include "mesh_tiles.h"
#include "world/world_loader.h"

namespace pipeslam {

namespace {

void AddNetwork(const World& world, RunScene& scene) {
  if (world.kind == World::Kind::kRoom) {
    const Eigen::Vector3d s = world.room.size_m;
    scene.network.push_back({{0, 0, 0}, {s.x(), 0, 0}, {s.x(), s.y(), 0}, {0, s.y(), 0}, {0, 0, 0}});
    return;
  }
  for (const NetworkPipe& pipe : world.network.pipes) {
    scene.network.push_back({world.network.nodes[pipe.from].world_p, world.network.nodes[pipe.to].world_p});
  }
  for (const NetworkNode& node : world.network.nodes) {
    if (node.type == NodeType::kBend) continue;
    scene.labels.push_back({node.id + " (" + NodeTypeName(node.type) + ")", node.world_p});
  }
}

void AddRoute(const RoutePath& path, RunScene& scene) {
  for (const PathPoint& p : path.Samples()) {
    scene.route.push_back({p.s_m, p.center, p.tangent, p.up, p.radius_m});
  }
}

// An estimate with its APE per pose against the truth (nearest stamp within 0.01 s, as evo).
// Each TUM file is read once (ground truth is large).
class TumCache {
 public:
  explicit TumCache(std::filesystem::path run_dir) : run_dir_(std::move(run_dir)) {}
  const std::vector<StampedPose>* Get(const std::string& file) {
    if (file.empty()) return nullptr;
    auto it = cache_.find(file);
    if (it == cache_.end()) {
      std::vector<StampedPose> poses;
      if (std::filesystem::exists(run_dir_ / file)) poses = ReadTum(run_dir_ / file);
      it = cache_.emplace(file, std::move(poses)).first;
    }
    return it->second.empty() ? nullptr : &it->second;
  }

 private:
  std::filesystem::path run_dir_;
  std::map<std::string, std::vector<StampedPose>> cache_;
};

void AddTrajectory(TumCache& files, const std::string& estimate_file,
                   const std::string& truth_file, const std::string& name, float width_px,
                   const RoutePath& path, const SceneRequest& request, RunScene& scene) {
  const std::vector<StampedPose>* estimate_poses = files.Get(estimate_file);
  if (!estimate_poses) return;
  const std::vector<StampedPose>& estimate = *estimate_poses;
  SceneTrajectory t;
  t.name = name;
  t.line_width_px = width_px;
  const std::vector<StampedPose>* truth = files.Get(truth_file);
  std::vector<StampedPose> shown = estimate, reference;
  if (truth) {
    const Association a = Associate(*truth, estimate);
    if (!a.estimate.empty()) {
      shown = a.estimate;
      reference = a.reference;
      t.colored_by_error = true;
    }
  }
  const std::size_t stride = std::max<std::size_t>(1, shown.size() / request.max_trajectory_points);
  double hint = 0.0;
  for (std::size_t i = 0; i < shown.size(); i += stride) {
    const Eigen::Vector3d p = shown[i].pose.world_p_body;
    t.stamp_s.push_back(shown[i].stamp_s);
    t.world_p.push_back(p);
    const Eigen::Vector3d on_route = reference.empty() ? p : reference[i].pose.world_p_body;
    hint = path.Project(on_route, hint, 200.0);
    t.chainage_m.push_back(hint);
    if (!reference.empty()) {
      t.error_m.push_back((p - reference[i].pose.world_p_body).norm());
      t.truth_p.push_back(reference[i].pose.world_p_body);
    }
  }
  scene.trajectories.push_back(std::move(t));
}

}  // namespace

RunScene LoadRunScene(const std::filesystem::path& run_dir, const SceneRequest& request,
                      const WorldGeometry* geometry) {
  if (!std::filesystem::is_directory(run_dir)) throw std::runtime_error(run_dir.string() + ": not a folder");
  if (!std::filesystem::exists(run_dir / "world.yaml")) {
    throw std::runtime_error(run_dir.string() + ": no world.yaml (not a run folder written by pipeslam)");
  }
  const World world = LoadWorldFile(run_dir / "world.yaml");
  RunScene scene;
  scene.title = world.name;
  if (std::ifstream report(run_dir / "report.json"); report) {
    try {
      const auto j = nlohmann::json::parse(report);
      if (j.contains("seed")) scene.title += ", seed " + std::to_string(j["seed"].get<long long>());
    } catch (const nlohmann::json::exception&) {
      // A report being rewritten is not the scene's problem; the title just lacks the seed.
    }
  }
  AddNetwork(world, scene);
  const RoutePath path = geometry ? geometry->path : RoutePath::FromWorld(world);
  AddRoute(path, scene);
  TumCache files(run_dir);
  AddTrajectory(files, "truth/leader.tum", "", "ground truth (Leader)", 1.5f, path, request, scene);
  AddTrajectory(files, "baseline/robot.tum", "truth/baseline.tum", "baseline (IMU + odometry)", 2.0f,
                path, request, scene);
  AddTrajectory(files, "cooperative/leader.tum", "truth/leader.tum", "cooperative Leader", 4.0f,
                path, request, scene);
  // The map is the Leader's sweeps placed with the cooperative estimate.
  if (!scene.trajectories.empty() && scene.trajectories.back().name == "cooperative Leader" &&
      !scene.trajectories.back().truth_p.empty()) {
    scene.map_trajectory = static_cast<int>(scene.trajectories.size()) - 1;
  }

  if (request.map && std::filesystem::exists(run_dir / "map/cloud.ply")) {
    FloatMesh cloud = ReadPly(run_dir / "map/cloud.ply");
    const std::size_t stride = std::max<std::size_t>(
        1, (cloud.vertices.size() + request.max_map_points - 1) / std::max<std::size_t>(1, request.max_map_points));
    for (std::size_t i = 0; i < cloud.vertices.size(); i += stride) scene.map_points.push_back(cloud.vertices[i]);
  }
  const bool ply_mesh = request.mesh && std::filesystem::exists(run_dir / "map/mesh/tiles.json");
  if (ply_mesh) {
    std::ifstream in(run_dir / "map/mesh/tiles.json");
    nlohmann::json index;
    try {
      index = nlohmann::json::parse(in);
    } catch (const nlohmann::json::exception& e) {
      throw std::runtime_error((run_dir / "map/mesh/tiles.json").string() + ": " + e.what());
    }
    for (const auto& tile : index.value("tiles", nlohmann::json::array())) {
      const std::filesystem::path file = tile.at("file").get<std::string>();
      if (file.is_absolute() || file.lexically_normal().string().rfind("..", 0) == 0) {
        throw std::runtime_error((run_dir / "map/mesh/tiles.json").string() + ": tile file '" +
                                 file.string() + "' is outside the run folder");
      }
      SceneMesh mesh;
      static_cast<FloatMesh&>(mesh) = ReadPly(run_dir / file);
      mesh.name = file.stem().string();
      scene.mesh_tiles.push_back(std::move(mesh));
    }
  } else if (request.mesh && std::filesystem::exists(run_dir / "tiles/tileset.json")) {
    // A run with pictures keeps its surface once, as the GLB tiles (RunSpec::mesh_ply).
    scene.mesh_tiles = ReadTilesetMeshes(run_dir / "tiles/tileset.json");
  }
  if (request.surface_distance && !scene.map_points.empty()) {
    std::unique_ptr<WorldGeometry> built;
    if (!geometry) {
      built = std::make_unique<WorldGeometry>(WorldGeometry::Build(world));
      geometry = built.get();
    }
    const SurfaceDistance truth(geometry->mesh);
    scene.map_surface_distance_m.reserve(scene.map_points.size());
    for (const Eigen::Vector3f& p : scene.map_points) {
      scene.map_surface_distance_m.push_back(static_cast<float>(truth.Distance(p.cast<double>())));
    }
  }
  return scene;
}

}  // namespace pipeslam
