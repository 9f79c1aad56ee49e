// The kunming-scale review's fixture: a real run without LiDAR (its report, trajectories and
// pictures are the product's own), given a synthetic map so that the review has a 3.7 km
// surface to stream: the true pipe wall sampled every 10 cm, moved into the cooperative
// Leader's frame by the estimate's offset from the truth at each sample's nearest pose, with the
// LiDAR's 3 cm noise; then meshed by the run's own surface mesher (MapSurface) and registered in
// the folder's manifest as a run with LiDAR would have them. `pipeslam render DIR` then writes
// the tiles and pictures from it.
//   long_review_fixture RUN_DIR
#include <cstdio>
#include <cstring>
#include <random>
#include <string>

#include "eval/tum_io.h"
#include "geometry/route_wall.h"
#include "geometry/world_geometry.h"
#include "map_report.h"
#include "mapping/kd_tree.h"
#include "run_folder.h"
#include "world/world_loader.h"
#include "core/atomic_file.h"

using namespace pipeslam;

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: long_review_fixture RUN_DIR (a `pipeslam run --no-lidar` folder)\n");
    return 2;
  }
  try {
    const std::filesystem::path dir = argv[1];
    RunFolder folder(dir, true);
    const nlohmann::json info = folder.ReadManifest();
    const World world = LoadWorldFile(dir / "world.yaml");
    const WorldGeometry geometry = WorldGeometry::Build(world);
    const std::vector<StampedPose> truth = ReadTum(dir / "truth/leader.tum");
    const std::vector<StampedPose> estimate = ReadTum(dir / "cooperative/leader.tum");
    if (truth.empty() || estimate.empty()) throw std::runtime_error(dir.string() + ": no Leader trajectories");
    // The estimate's offset from the truth at each estimated pose (the truth at its stamp).
    std::vector<Eigen::Vector3d> at, offset;
    std::size_t j = 0;
    for (const StampedPose& e : estimate) {
      while (j + 1 < truth.size() && truth[j + 1].stamp_s <= e.stamp_s) ++j;
      at.push_back(truth[j].pose.world_p_body);
      offset.push_back(e.pose.world_p_body - truth[j].pose.world_p_body);
    }
    std::vector<Eigen::Vector3f> sites(at.size());
    for (std::size_t i = 0; i < at.size(); ++i) sites[i] = at[i].cast<float>();
    const KdTree3f poses(sites);
    std::mt19937 rng(11);
    std::normal_distribution<float> noise(0.0f, 0.03f);
    std::vector<Eigen::Vector3f> points;
    for (const Eigen::Vector3d& p : SampleRouteWall(geometry, 0.1)) {
      const int nearest = poses.Nearest(p.cast<float>(), 1e9f);
      if (nearest < 0) continue;
      points.push_back((p + offset[static_cast<std::size_t>(nearest)]).cast<float>() + Eigen::Vector3f(noise(rng), noise(rng), noise(rng)));
    }
    std::string ply = "ply\nformat binary_little_endian 1.0\ncomment pipeslam long-review fixture (synthetic)\nelement vertex " +
                      std::to_string(points.size()) + "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
    const std::size_t header = ply.size();
    ply.resize(header + points.size() * sizeof(Eigen::Vector3f));
    std::memcpy(ply.data() + header, points.data(), points.size() * sizeof(Eigen::Vector3f));
    std::filesystem::create_directories(dir / "map/mesh");
    WriteFileAtomically(dir / "map/cloud.ply", ply);
    folder.Register("map/cloud.ply", "map/cloud");
    nlohmann::json index = nlohmann::json::array();
    for (const SurfaceTile& t : MapSurface(points, estimate)) {
      const std::string name = "map/mesh/tile_" + std::to_string(t.index[0]) + "_" + std::to_string(t.index[1]) +
                               "_" + std::to_string(t.index[2]) + ".ply";
      WriteTilePly(t, folder.Path(name));
      folder.Register(name, "map/mesh_tile");
      index.push_back({{"file", name}, {"tile", t.index}, {"min", {t.min.x(), t.min.y(), t.min.z()}},
                       {"max", {t.max.x(), t.max.y(), t.max.z()}}, {"triangles", t.triangles.size()}});
    }
    folder.WriteText("map/mesh/tiles.json", "map/mesh_index", nlohmann::json({{"tile_m", 10.0}, {"tiles", index}}).dump(1) + "\n");
    folder.WriteManifest(info);
    std::printf("%zu map points, %zu mesh tiles\n", points.size(), index.size());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "long_review_fixture: %s\n", e.what());
    return 1;
  }
}
