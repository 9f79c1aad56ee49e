// A small fixed scene for the rendering tests, built analytically (no simulator, no estimator,
// so that the goldens change only when rendering does): a 1 m pipe running 12 m along +x,
// turning 90 degrees left on a 2 m bend, then 8 m along +y; the map is its wall sampled with a
// fixed pseudo-random noise; the estimate drifts away from the truth linearly with time.
#pragma once

#include <cmath>
#include <random>

#include <Eigen/Geometry>

#include "run_scene.h"

namespace pipeslam::testing {

inline SceneRouteSample GoldenRouteAt(double s) {
  const double straight1 = 12.0, bend_r = 2.0, bend_len = bend_r * M_PI / 2.0;
  SceneRouteSample r;
  r.s_m = s;
  r.radius_m = 0.5;
  if (s <= straight1) {
    r.center = {s, 0.0, 0.0};
    r.tangent = {1.0, 0.0, 0.0};
  } else if (s <= straight1 + bend_len) {
    const double a = (s - straight1) / bend_r;
    r.center = {straight1 + bend_r * std::sin(a), bend_r * (1.0 - std::cos(a)), 0.0};
    r.tangent = {std::cos(a), std::sin(a), 0.0};
  } else {
    r.center = {straight1 + bend_r, bend_r + (s - straight1 - bend_len), 0.0};
    r.tangent = {0.0, 1.0, 0.0};
  }
  return r;
}

inline double GoldenRouteLength() { return 12.0 + M_PI + 8.0; }

inline RunScene MakeGoldenScene(bool with_map) {
  RunScene scene;
  scene.title = "golden pipe";
  const double length = GoldenRouteLength();
  std::vector<Eigen::Vector3d> line;
  for (double s = 0.0; s <= length + 1e-9; s += 0.25) {
    scene.route.push_back(GoldenRouteAt(s));
    line.push_back(scene.route.back().center);
  }
  scene.network.push_back(line);
  scene.labels.push_back({"A (opening)", GoldenRouteAt(0.0).center});
  scene.labels.push_back({"B (opening)", GoldenRouteAt(length).center});

  SceneTrajectory truth, estimate;
  truth.name = "ground truth";
  truth.line_width_px = 1.5f;
  estimate.name = "estimate";
  estimate.line_width_px = 4.0f;
  estimate.colored_by_error = true;
  for (double s = 0.0; s <= length; s += 0.1) {
    const SceneRouteSample r = GoldenRouteAt(s);
    const Eigen::Vector3d floor = r.center - Eigen::Vector3d(0, 0, 0.43);
    const double t = 10.0 * s;
    const Eigen::Vector3d left = Eigen::Vector3d::UnitZ().cross(r.tangent);
    const double error = 0.02 + 0.015 * s;
    truth.stamp_s.push_back(t);
    truth.world_p.push_back(floor);
    estimate.stamp_s.push_back(t);
    estimate.world_p.push_back(floor + error * left);
    estimate.chainage_m.push_back(s);
    estimate.error_m.push_back(error);
  }
  scene.trajectories = {truth, estimate};
  if (!with_map) return scene;

  std::mt19937 rng(7);
  std::normal_distribution<float> noise(0.0f, 0.02f);
  SceneMesh tile;
  tile.name = "tile_0_0_0";
  const int around = 48;
  for (double s = 0.0; s <= length; s += 0.05) {
    const SceneRouteSample r = GoldenRouteAt(s);
    const Eigen::Vector3d left = Eigen::Vector3d::UnitZ().cross(r.tangent);
    for (int k = 0; k < 64; ++k) {
      const double a = 2.0 * M_PI * k / 64.0;
      const Eigen::Vector3d radial = std::cos(a) * left + std::sin(a) * Eigen::Vector3d::UnitZ();
      const float n = noise(rng);
      scene.map_points.push_back((r.center + (r.radius_m + n) * radial).cast<float>());
      scene.map_surface_distance_m.push_back(std::abs(n));
    }
  }
  // The wall as mesh rings about 0.5 m apart, from end to end.
  const int rings = static_cast<int>(std::ceil(length / 0.5)) + 1;
  for (int i = 0; i < rings; ++i) {
    const SceneRouteSample r = GoldenRouteAt(length * i / (rings - 1));
    const Eigen::Vector3d left = Eigen::Vector3d::UnitZ().cross(r.tangent);
    for (int k = 0; k < around; ++k) {
      const double a = 2.0 * M_PI * k / around;
      tile.vertices.push_back(
          (r.center + r.radius_m * (std::cos(a) * left + std::sin(a) * Eigen::Vector3d::UnitZ())).cast<float>());
    }
  }
  for (int i = 0; i + 1 < rings; ++i) {
    for (int k = 0; k < around; ++k) {
      const std::uint32_t a = i * around + k, b = i * around + (k + 1) % around;
      tile.triangles.push_back({a, b, a + around});
      tile.triangles.push_back({b, b + around, a + around});
    }
  }
  scene.mesh_tiles.push_back(tile);
  return scene;
}

}  // namespace pipeslam::testing
