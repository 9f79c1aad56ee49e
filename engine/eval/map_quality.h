// Map quality against the true surface (evaluation only: the estimator never sees the truth).
//   distance: each map point's distance to the nearest true triangle -> rmse, mean, p95;
//   ghosting: share of map points farther than 3 sigma_lidar + margin from the true surface
//             (walls seen twice, smeared by pose error);
//   coverage: share of the true wall samples along the route with a map point within radius.
// Locally (EvaluateMapLocal) the same figures after each tile of the map (tile_m of the route the
// map was built along) is rigidly aligned to the true surface on its own: a map that is sharp but
// offset as a whole reads well locally and badly globally; a smeared map reads badly in both.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <vector>

#include "core/triangle_mesh.h"
#include "core/types.h"

namespace pipeslam {

// Exact point-to-mesh distance with an Embree BVH point query; coordinates are shifted to the
// mesh's centre first so that float precision holds over kilometres.
class SurfaceDistance {
 public:
  explicit SurfaceDistance(const TriangleMesh& mesh);
  ~SurfaceDistance();
  SurfaceDistance(const SurfaceDistance&) = delete;
  SurfaceDistance& operator=(const SurfaceDistance&) = delete;
  double Distance(const Eigen::Vector3d& p) const;
  // The same distance when it is at most limit_m; nothing when the surface is farther. The
  // search stops at the limit, so a point far off costs no more than one near it.
  std::optional<double> DistanceWithin(const Eigen::Vector3d& p, double limit_m) const;
  // The nearest point of the surface to p and, if asked, the unit normal of its triangle.
  Eigen::Vector3d Closest(const Eigen::Vector3d& p, Eigen::Vector3d* normal = nullptr) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct MapQualitySettings {
  double lidar_sigma_m = 0.03;
  double ghost_margin_m = 0.02;
  double coverage_radius_m = 0.05;
  unsigned threads = 2;  // for the point-to-surface distances
  // A point farther than far_m from the true surface is a ghost whatever its distance, and the
  // exact distance of a point far off a tube costs many triangles (all those at about the same
  // distance). When a map has more than far_sample such points (a map placed by a drifted
  // estimate: the baseline's on kunming has 10 M), the distance figures (rmse, mean, p95, max)
  // take their distances from every k-th of them, each standing for the k it was drawn from;
  // ghosting counts every one. With far_sample or fewer, every distance is exact.
  double far_m = 4.0;
  std::size_t far_sample = 200000;
};

struct MapQuality {
  std::size_t points = 0;
  std::size_t far_points = 0;           // farther than far_m
  std::size_t far_points_measured = 0;  // of those, the ones whose distance was computed
  double rmse_m = 0.0, mean_m = 0.0, p95_m = 0.0, max_m = 0.0;
  double ghost_threshold_m = 0.0;
  double ghosting = 0.0;  // share, 0..1
  std::size_t wall_samples = 0;
  double coverage = 0.0;  // share, 0..1
};

// The trajectory a map was built with and the truth at the same stamps, pose by pose.
struct MapRoute {
  std::vector<Pose3> estimate, truth;
};
// The route of an estimate against a (thinned) truth: each estimated pose with TruthAt its stamp;
// the poses the truth has nothing for are left out.
MapRoute RouteAlong(const std::vector<StampedPose>& estimate,
                    const std::vector<StampedPose>& truth);

struct LocalMapSettings {
  double tile_m = 10.0;  // of the route's chainage (or a cube's side)
  double node_m = 0.25;  // a map point goes to the tile of its nearest route node, this far apart
  // Tiles as stretches of the route (pipes); false: 10 m cubes of space, each aligned from where
  // it lies (a room, whose walls are metres from the path and nearer to another part of it than
  // to where they were seen from).
  bool by_route = true;
  std::size_t min_points = 200;        // a tile with fewer points is left unaligned
  std::size_t align_points = 500;      // per tile, drawn at random (fixed seed), for the alignment
  std::size_t measure_points = 5000;   // per tile, drawn at random (fixed seed), for the distances
  int max_iterations = 30;
  double converged_m = 1e-4;           // stop when a step moves a point by less
  std::size_t worst_tiles = 8;         // how many of the worst tiles are listed
};

// One tile of the local evaluation: where it is and how it reads after its alignment.
struct LocalMapTile {
  // A stretch of route: from and to along the route's estimate. A cube of space (the room's
  // tiling, LocalMapSettings::by_route false) has no stretch: both are the chainage where the
  // route passes nearest the cube's centre (what the review links it to).
  double chainage_from_m = 0.0, chainage_to_m = 0.0;
  bool Cube() const { return chainage_to_m <= chainage_from_m; }
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  // the centroid of its true poses
  std::size_t measured_points = 0, ghost_points = 0;
  std::size_t wall_samples = 0, covered_samples = 0;
  double correction_m = 0.0;
  bool aligned = false;
  // The tile's part of the two failing shares: its ghosts over all measured points plus its
  // uncovered wall over all wall samples.
  double share = 0.0;
};

struct LocalMapQuality {
  double tile_m = 0.0;  // the settings' tile size
  std::size_t tiles = 0, aligned_tiles = 0;
  std::size_t measured_points = 0;
  double rmse_m = 0.0, p95_m = 0.0;
  double ghosting = 0.0;
  double coverage = 0.0;
  // The tiles' rigid corrections: how far each tile's points moved (rms over its points).
  double correction_median_m = 0.0, correction_max_m = 0.0;
  // The tiles that account for most of the ghosting and the uncovered wall, worst first.
  std::vector<LocalMapTile> worst;
};

MapQuality EvaluateMap(const std::vector<Eigen::Vector3f>& map_points, const SurfaceDistance& truth,
                       const std::vector<Eigen::Vector3d>& wall_samples,
                       const MapQualitySettings& settings);

// The tiles are stretches of the route: a map point belongs to the tile of the nearest pose of the
// estimate, a wall sample to that of the nearest true pose. So each tile is a whole length of pipe,
// wherever the pipe runs (a cube of space can hold a thin slice of wall, which no alignment fixes).
// Each tile's rigid alignment starts from the motion that takes its estimated poses to the true
// ones, and is refined by point-to-plane ICP against the true surface's closest points
// (Gauss-Newton on a random subset): from the identity, a tile offset by more than the pipe's
// radius would be drawn onto the wrong wall. In a straight tile the axial shift and the roll about
// the axis are unobservable; ICP leaves them where the trajectory put them, which changes no
// distance. Throws std::invalid_argument when the route's two halves differ in length.
LocalMapQuality EvaluateMapLocal(const std::vector<Eigen::Vector3f>& map_points,
                                 const SurfaceDistance& truth,
                                 const std::vector<Eigen::Vector3d>& wall_samples,
                                 const MapRoute& route, const MapQualitySettings& settings,
                                 const LocalMapSettings& local = LocalMapSettings{});

}  // namespace pipeslam
