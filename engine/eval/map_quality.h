// Map quality against the true surface (evaluation only: the estimator never sees the truth).
//   distance: each map point's distance to the nearest true triangle -> rmse, mean, p95;
//   ghosting: share of map points farther than 3 sigma_lidar + margin from the true surface
//             (walls seen twice, smeared by pose error);
//   coverage: share of the true wall samples along the route with a map point within radius.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <vector>

namespace pipeslam {

struct SurfaceMesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> triangles;
};

// Exact point-to-mesh distance with an Embree BVH point query; coordinates are shifted to the
// mesh's centre first so that float precision holds over kilometres.
class SurfaceDistance {
 public:
  explicit SurfaceDistance(const SurfaceMesh& mesh);
  ~SurfaceDistance();
  SurfaceDistance(const SurfaceDistance&) = delete;
  SurfaceDistance& operator=(const SurfaceDistance&) = delete;
  double Distance(const Eigen::Vector3d& p) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct MapQualitySettings {
  double lidar_sigma_m = 0.03;
  double ghost_margin_m = 0.02;
  double coverage_radius_m = 0.05;
  unsigned threads = 2;  // for the point-to-surface distances
};

struct MapQuality {
  std::size_t points = 0;
  double rmse_m = 0.0, mean_m = 0.0, p95_m = 0.0, max_m = 0.0;
  double ghost_threshold_m = 0.0;
  double ghosting = 0.0;  // share, 0..1
  std::size_t wall_samples = 0;
  double coverage = 0.0;  // share, 0..1
};

MapQuality EvaluateMap(const std::vector<Eigen::Vector3f>& map_points, const SurfaceDistance& truth,
                       const std::vector<Eigen::Vector3d>& wall_samples,
                       const MapQualitySettings& settings);

}  // namespace pipeslam
