// What the renderer draws, as plain data: the app fills it from a run folder and its world, so
// render/ depends on nothing but Eigen (no simulator, no files).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "core/triangle_mesh.h"

namespace pipeslam {

struct SceneLabel {
  std::string text;
  Eigen::Vector3d world_p = Eigen::Vector3d::Zero();
};

// A trajectory; error_m (absolute position error per point, metres) may be empty.
struct SceneTrajectory {
  std::string name;
  std::vector<double> stamp_s;
  std::vector<Eigen::Vector3d> world_p;
  std::vector<double> chainage_m;  // along the route, for plots; may be empty
  std::vector<double> error_m;
  std::vector<Eigen::Vector3d> truth_p;  // the associated true positions; may be empty
  bool colored_by_error = false;
  float line_width_px = 2.0f;
};

// The route's centreline with its frame, for the interior camera.
struct SceneRouteSample {
  double s_m = 0.0;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  Eigen::Vector3d tangent = Eigen::Vector3d::UnitX();
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  double radius_m = 0.0;  // 0 on a flat floor (room)
};

struct SceneMesh : FloatMesh {
  std::string name;  // e.g. "tile_-26_0_-1" (the surface tile's grid coordinates)
  // Per vertex: off the pipe fitted to the map (pipe_fit.h), NaN where none; may be empty.
  std::vector<float> deviation_m;
};

struct RunScene {
  std::string title;
  std::vector<std::vector<Eigen::Vector3d>> network;  // pipe centrelines (room: its outline)
  std::vector<SceneLabel> labels;                     // openings and junctions
  std::vector<SceneRouteSample> route;
  std::vector<SceneTrajectory> trajectories;          // drawn in this order
  // The trajectory the map was projected with (index into trajectories, -1: none). The map
  // lies in that estimate's frame, so the interior camera rides on it, not on the truth.
  int map_trajectory = -1;
  std::vector<Eigen::Vector3f> map_points;
  std::vector<float> map_surface_distance_m;          // per map point; may be empty
  std::vector<SceneMesh> mesh_tiles;
};

// At most max_points indices into error_m, in order: the largest error of each of that many
// equal stretches, so a plot thinned this way never loses a peak (all of them when there are
// fewer).
inline std::vector<std::size_t> ErrorPeaks(const std::vector<double>& error_m, std::size_t max_points) {
  const std::size_t n = error_m.size(), buckets = std::min(n, std::max<std::size_t>(1, max_points));
  std::vector<std::size_t> out;
  out.reserve(buckets);
  for (std::size_t b = 0; b < buckets; ++b) {
    std::size_t worst = b * n / buckets;
    for (std::size_t i = worst; i < (b + 1) * n / buckets; ++i) {
      if (error_m[i] > error_m[worst]) worst = i;
    }
    out.push_back(worst);
  }
  return out;
}

}  // namespace pipeslam
