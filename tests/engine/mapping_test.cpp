// Map building blocks on hand-built cases: the voxel filter, pose interpolation, the map
// quality metrics, the builder's increments and files (an empty map included).
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <random>

#include "eval/map_quality.h"
#include "io/ply_reader.h"
#include "mapping/kd_tree.h"
#include "mapping/map_builder.h"
#include "mapping/pose_interpolation.h"
#include "mapping/surface_mesh.h"
#include "mapping/voxel_map.h"

namespace pipeslam {
namespace {

TEST(VoxelMap, KeepsOneCentroidPerVoxel) {
  VoxelMap map(0.1);
  EXPECT_TRUE(map.Insert({0.01f, 0.01f, 0.01f}));
  EXPECT_FALSE(map.Insert({0.03f, 0.05f, 0.07f}));  // same voxel
  EXPECT_TRUE(map.Insert({-0.01f, 0.01f, 0.01f}));  // the voxel on the other side of 0
  ASSERT_EQ(map.Size(), 2u);
  bool found = false;
  for (const auto& p : map.Points()) {
    if (p.x() > 0.0f) {
      found = true;
      EXPECT_NEAR(p.x(), 0.02, 1e-6);
      EXPECT_NEAR(p.y(), 0.03, 1e-6);
      EXPECT_NEAR(p.z(), 0.04, 1e-6);
    }
  }
  EXPECT_TRUE(found);
  EXPECT_THROW(VoxelMap(0.0), std::invalid_argument);
}

// The table doubles once it is three quarters full, not half: 700 voxels stay in the first 1024
// slots, the 769th doubles them.
TEST(VoxelMap, DoublesItsTableOnlyWhenThreeQuartersFull) {
  VoxelMap map(0.1);
  int voxels = 0;
  const auto add = [&](int until) {
    for (; voxels < until; ++voxels)
      ASSERT_TRUE(map.Insert(Eigen::Vector3f(0.1f * voxels + 0.05f, 0.05f, 0.05f)));
  };
  add(700);
  EXPECT_EQ(map.Slots(), 1024u);
  add(768);
  EXPECT_EQ(map.Slots(), 1024u);
  add(769);
  EXPECT_EQ(map.Slots(), 2048u);
  EXPECT_EQ(map.Size(), 769u);
}

// Through many table growths and kilometres from the origin, against a reference computed
// in double with std::map: the same voxels and centroids (within float's own resolution there).
TEST(VoxelMap, MatchesAReferenceFarFromTheOriginThroughGrowth) {
  const double voxel = 0.05;
  VoxelMap map(voxel);
  std::map<std::array<long, 3>, std::pair<Eigen::Vector3d, int>> reference;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1.5f, 1.5f);
  long opened = 0;
  for (int i = 0; i < 200000; ++i) {
    const Eigen::Vector3f p(2500.0f + u(rng), -3100.0f + u(rng), 12.0f + 0.2f * u(rng));
    const std::array<long, 3> cell{static_cast<long>(std::floor(p.x() / voxel)),
                                   static_cast<long>(std::floor(p.y() / voxel)),
                                   static_cast<long>(std::floor(p.z() / voxel))};
    auto& r = reference[cell];  // Eigen leaves a new vector uninitialised
    if (r.second == 0) r.first.setZero();
    const bool expect_new = r.second == 0;
    r.first += p.cast<double>();
    ++r.second;
    EXPECT_EQ(map.Insert(p), expect_new);
    opened += expect_new;
  }
  ASSERT_EQ(map.Size(), reference.size());
  ASSERT_EQ(static_cast<long>(map.Size()), opened);
  double worst = 0.0;
  for (const auto& p : map.Points()) {
    const std::array<long, 3> cell{static_cast<long>(std::floor(p.x() / voxel)),
                                   static_cast<long>(std::floor(p.y() / voxel)),
                                   static_cast<long>(std::floor(p.z() / voxel))};
    const auto it = reference.find(cell);
    ASSERT_NE(it, reference.end());
    worst = std::max(worst, (p.cast<double>() - it->second.first / it->second.second).norm());
  }
  EXPECT_LT(worst, 1e-3);  // float spacing at 3 km is 0.24 mm
}

// Sweeps inserted whole (gathered by voxel, their slots prefetched ahead) give the table that
// one-by-one inserts give, bit for bit and in the same order, through growths that fall inside a
// sweep: for scattered points and for a LiDAR's rings on a pipe wall, where runs of points share
// a voxel and a ring comes back to the voxels it began in.
TEST(VoxelMap, InsertingASweepAtOnceIsInsertingItsPointsInTurn) {
  VoxelMap one(0.05), all(0.05);
  int grew = 0;
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> u(-2.0f, 2.0f), noise(-0.002f, 0.002f);
  for (int sweep = 0; sweep < 40; ++sweep) {
    std::vector<Eigen::Vector3f> points;
    if (sweep % 2 == 0) {
      for (int i = 0; i < 5000 + 97 * sweep; ++i) {
        points.emplace_back(1800.0f + 0.5f * sweep + u(rng), -250.0f + u(rng),
                            -3.0f + 0.3f * u(rng));
      }
    } else {
      for (int ring = 0; ring < 16; ++ring) {
        const float x = 1800.0f + 0.5f * sweep + 0.3f * std::tan(0.035f * (ring - 7.5f));
        for (int column = 0; column < 1800; ++column) {
          const float phi = 6.2831853f * column / 1800.0f + 0.001f * sweep;
          points.emplace_back(x + noise(rng), -250.0f + 0.3f * std::cos(phi) + noise(rng),
                              -3.0f + 0.3f * std::sin(phi) + noise(rng));
        }
      }
    }
    std::vector<std::uint8_t> opened;
    const std::size_t slots_before = all.Slots();
    all.InsertAll(points, &opened);
    ASSERT_EQ(opened.size(), points.size());
    for (std::size_t i = 0; i < points.size(); ++i)
      ASSERT_EQ(one.Insert(points[i]), opened[i] != 0) << sweep << " " << i;
    grew += all.Slots() > slots_before;
  }
  EXPECT_GE(grew, 5);  // the table grew inside sweeps, from 1024 slots
  const auto a = one.Points(), b = all.Points();
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) ASSERT_EQ(a[i], b[i]) << i;
  std::vector<std::uint8_t> none;
  all.InsertAll({}, &none);
  EXPECT_TRUE(none.empty());
}

// Against brute force on clustered points with duplicates (a pipe wall has many near-equal
// points): the nearest within a radius, the k nearest in order, and "any within".
TEST(KdTree, MatchesBruteForce) {
  std::mt19937 rng(11);
  std::normal_distribution<float> around(0.0f, 0.3f);
  std::uniform_real_distribution<float> along(-20.0f, 20.0f);
  std::vector<Eigen::Vector3f> points;
  for (int i = 0; i < 5000; ++i) {
    const float x = along(rng);
    points.push_back({x, std::cos(x) + around(rng), around(rng)});
    if (i % 10 == 0) points.push_back(points.back());  // exact duplicates
  }
  const KdTree3f tree(points);
  ASSERT_EQ(tree.Size(), points.size());
  std::vector<int> knn;
  std::vector<float> knn_d2;
  for (int trial = 0; trial < 500; ++trial) {
    // Every fifth query far off every point (a map point hundreds of metres off the wall).
    const float off = trial % 5 == 0 ? 200.0f : 3.0f;
    const Eigen::Vector3f q(along(rng) * 1.2f, off * around(rng), off * around(rng));
    std::vector<std::pair<float, int>> all;
    for (std::size_t i = 0; i < points.size(); ++i) all.emplace_back((points[i] - q).squaredNorm(), static_cast<int>(i));
    std::sort(all.begin(), all.end());
    for (const float radius : {0.01f, 0.1f, 0.5f, 100.0f, std::numeric_limits<float>::infinity()}) {
      float d2 = -1.0f;
      const int found = tree.Nearest(q, radius, &d2);
      if (all.front().first <= radius * radius) {
        ASSERT_GE(found, 0);
        EXPECT_FLOAT_EQ(d2, all.front().first);
        EXPECT_FLOAT_EQ((points[static_cast<std::size_t>(found)] - q).squaredNorm(), all.front().first);
      } else {
        EXPECT_EQ(found, -1);
      }
      EXPECT_EQ(tree.AnyWithin(q, radius), all.front().first <= radius * radius);
    }
    for (const int k : {1, 12, 40}) {
      tree.KNearest(q, k, knn, &knn_d2);
      ASSERT_EQ(knn.size(), static_cast<std::size_t>(k));
      for (int j = 0; j < k; ++j) {
        EXPECT_FLOAT_EQ(knn_d2[static_cast<std::size_t>(j)], all[static_cast<std::size_t>(j)].first);
        EXPECT_FLOAT_EQ((points[static_cast<std::size_t>(knn[static_cast<std::size_t>(j)])] - q).squaredNorm(),
                        all[static_cast<std::size_t>(j)].first);
      }
    }
  }
  // Fewer points than asked for, and an empty tree.
  const KdTree3f few({{0, 0, 0}, {1, 0, 0}, {3, 0, 0}});
  few.KNearest({2.2f, 0, 0}, 5, knn, &knn_d2);
  EXPECT_EQ(knn, (std::vector<int>{2, 1, 0}));
  const KdTree3f empty(std::vector<Eigen::Vector3f>{});
  EXPECT_EQ(empty.Nearest({0, 0, 0}, 1e9f), -1);
  empty.KNearest({0, 0, 0}, 3, knn);
  EXPECT_TRUE(knn.empty());
}

TEST(PoseInterpolation, LinearInPositionSlerpInRotationClampedOutside) {
  StampedPose a, b;
  a.stamp_s = 1.0;
  b.stamp_s = 3.0;
  b.pose.world_p_body = {2.0, 0.0, 0.0};
  b.pose.world_q_body = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()));
  const std::vector<StampedPose> t = {a, b};
  const Pose3 mid = InterpolatePose(t, 2.0);
  EXPECT_NEAR(mid.world_p_body.x(), 1.0, 1e-12);
  EXPECT_NEAR(Eigen::AngleAxisd(mid.world_q_body).angle(), M_PI / 4, 1e-9);
  EXPECT_NEAR(InterpolatePose(t, 0.0).world_p_body.x(), 0.0, 1e-12);
  EXPECT_NEAR(InterpolatePose(t, 9.0).world_p_body.x(), 2.0, 1e-12);
  EXPECT_THROW(InterpolatePose({}, 0.0), std::invalid_argument);
}

// The plane z = 0 as two big triangles.
TriangleMesh Floor() {
  TriangleMesh m;
  m.vertices = {{-10, -10, 0}, {10, -10, 0}, {10, 10, 0}, {-10, 10, 0}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  return m;
}

TEST(SurfaceDistance, ExactToFacesEdgesAndVertices) {
  const SurfaceDistance d(Floor());
  EXPECT_NEAR(d.Distance({1.0, 2.0, 0.3}), 0.3, 1e-6);
  EXPECT_NEAR(d.Distance({1.0, 2.0, -0.2}), 0.2, 1e-6);
  EXPECT_NEAR(d.Distance({13.0, 0.0, 4.0}), 5.0, 1e-5);     // beyond an edge
  EXPECT_NEAR(d.Distance({13.0, 14.0, 0.0}), 5.0, 1e-5);    // beyond a corner
  EXPECT_NEAR(d.Distance({0.0, 0.0, 250.0}), 250.0, 1e-3);  // far away
  EXPECT_THROW(SurfaceDistance(TriangleMesh{}), std::invalid_argument);
}

// The queries start with a small sphere and widen it: against the analytic distance to a cube's
// surface (12 triangles) from points outside it, from a millimetre to a kilometre away.
TEST(SurfaceDistance, WideningSearchMatchesTheAnalyticDistanceNearAndFar) {
  TriangleMesh cube;
  for (int i = 0; i < 8; ++i) cube.vertices.push_back({i & 1 ? 1.0 : -1.0, i & 2 ? 1.0 : -1.0, i & 4 ? 1.0 : -1.0});
  cube.triangles = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                    {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  const SurfaceDistance d(cube);
  std::mt19937 rng(3);
  std::normal_distribution<double> direction(0.0, 1.0);
  std::uniform_real_distribution<double> log_distance(-3.0, 3.0);
  for (int i = 0; i < 2000; ++i) {
    Eigen::Vector3d p(direction(rng), direction(rng), direction(rng));
    p = p.normalized() * (1.0 + std::pow(10.0, log_distance(rng)));  // outside the unit cube...
    const double expected = (p.cwiseAbs() - Eigen::Vector3d::Ones()).cwiseMax(0.0).norm();
    if (expected == 0.0) continue;  // ...unless it fell inside a face's slab
    ASSERT_NEAR(d.Distance(p), expected, 1e-6 + 1e-6 * expected) << p.transpose();
  }
}

TEST(MapQuality, HandComputedStatistics) {
  const SurfaceDistance truth(Floor());
  // 20 points: 18 at 1 cm, one at 5 cm, one at 30 cm above the floor.
  std::vector<Eigen::Vector3f> map;
  for (int i = 0; i < 18; ++i) map.push_back({0.5f * i - 4.0f, 0.0f, 0.01f});
  map.push_back({1.0f, 1.0f, 0.05f});
  map.push_back({2.0f, 2.0f, 0.30f});
  // Wall samples: 4, of which 3 have a map point within 5 cm.
  const std::vector<Eigen::Vector3d> wall = {{-4.0, 0.0, 0.0}, {-3.5, 0.04, 0.0}, {1.0, 1.0, 0.0},
                                             {5.0, 5.0, 0.0}};
  const MapQuality q = EvaluateMap(map, truth, wall, MapQualitySettings{});
  EXPECT_EQ(q.points, 20u);
  const double sse = 18 * 1e-4 + 25e-4 + 900e-4;
  EXPECT_NEAR(q.rmse_m, std::sqrt(sse / 20.0), 1e-6);
  EXPECT_NEAR(q.mean_m, (0.18 + 0.05 + 0.30) / 20.0, 1e-6);
  EXPECT_NEAR(q.p95_m, 0.05, 1e-6);  // the 19th of 20 sorted distances
  EXPECT_NEAR(q.max_m, 0.30, 1e-6);
  EXPECT_NEAR(q.ghost_threshold_m, 0.11, 1e-12);  // 3 x 3 cm + 2 cm
  EXPECT_NEAR(q.ghosting, 1.0 / 20.0, 1e-12);
  EXPECT_NEAR(q.coverage, 3.0 / 4.0, 1e-12);
}

// The bounded search gives Distance()'s figure, bit for bit, within its limit and nothing past it.
TEST(SurfaceDistance, BoundedSearchIsTheDistanceWithinItsLimitAndNothingBeyond) {
  const SurfaceDistance d(Floor());
  for (const double z : {0.001, 0.2, 0.9, 3.99, 4.01, 30.0, 400.0}) {
    const Eigen::Vector3d p(1.5, -2.0, z);
    const std::optional<double> within = d.DistanceWithin(p, 4.0);
    if (z <= 4.0) {
      ASSERT_TRUE(within.has_value()) << z;
      EXPECT_EQ(*within, d.Distance(p)) << z;
    } else {
      EXPECT_FALSE(within.has_value()) << z;
    }
  }
}

// A map mostly far off the surface: its distance figures from every k-th far point stay within
// 1 % of the exact ones, its ghosting is exact; with the sample as large as the far points,
// every figure is the exact one.
TEST(MapQuality, FarPointsSampledKeepTheFiguresWithinAPercent) {
  const SurfaceDistance truth(Floor());
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> xy(-9.0f, 9.0f), height(5.0f, 400.0f), near(0.0f, 0.2f);
  std::vector<Eigen::Vector3f> map;
  for (int i = 0; i < 90000; ++i)
    map.push_back({xy(rng), xy(rng), i % 3 == 0 ? near(rng) : height(rng)});
  MapQualitySettings exact;
  exact.far_sample = map.size();
  const MapQuality all = EvaluateMap(map, truth, {}, exact);
  EXPECT_EQ(all.far_points, 60000u);
  EXPECT_EQ(all.far_points_measured, 60000u);
  MapQualitySettings sampled;  // every third far point
  sampled.far_sample = 20000;
  const MapQuality some = EvaluateMap(map, truth, {}, sampled);
  EXPECT_EQ(some.far_points, 60000u);
  EXPECT_EQ(some.far_points_measured, 20000u);
  EXPECT_EQ(some.ghosting, all.ghosting);
  for (const auto& [a, b] : {std::pair{some.rmse_m, all.rmse_m},
                             {some.mean_m, all.mean_m},
                             {some.p95_m, all.p95_m},
                             {some.max_m, all.max_m}}) {
    EXPECT_NEAR(a, b, 0.01 * b);
  }
  // Without far points to sample, nothing changes.
  std::vector<Eigen::Vector3f> close(map.begin(), map.end());
  for (auto& p : close) p.z() = std::min(p.z(), 3.0f);
  const MapQuality c1 = EvaluateMap(close, truth, {}, exact),
                   c2 = EvaluateMap(close, truth, {}, sampled);
  EXPECT_EQ(c1.rmse_m, c2.rmse_m);
  EXPECT_EQ(c1.p95_m, c2.p95_m);
  EXPECT_EQ(c2.far_points, 0u);
}

// The coverage searches only the points near the true surface: it must count what a search of
// every point counts, here for points just inside and just outside the radius of their sample,
// above and below the floor, among many far off it.
TEST(MapQuality, CoverageIsTheBruteForceCountWhateverThePointsFarOff) {
  const SurfaceDistance truth(Floor());
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> xy(-9.0, 9.0), off(0.02, 0.08), far(0.5, 300.0);
  std::vector<Eigen::Vector3f> map;
  std::vector<Eigen::Vector3d> wall;
  for (int i = 0; i < 3000; ++i) {
    const Eigen::Vector3d w(xy(rng), xy(rng), 0.0);
    wall.push_back(w);
    const double sign = i % 2 == 0 ? 1.0 : -1.0;
    if (i % 3 != 0) map.push_back((w + Eigen::Vector3d(0.0, 0.0, sign * off(rng))).cast<float>());
    map.push_back(Eigen::Vector3d(xy(rng), xy(rng), sign * far(rng)).cast<float>());
  }
  const float radius = static_cast<float>(MapQualitySettings{}.coverage_radius_m);
  std::size_t covered = 0;
  for (const Eigen::Vector3d& w : wall) {
    bool any = false;
    for (const Eigen::Vector3f& p : map) any = any || (p - w.cast<float>()).norm() <= radius;
    covered += any;
  }
  ASSERT_GT(covered, 500u);
  ASSERT_LT(covered, 2500u);
  const MapQuality q = EvaluateMap(map, truth, wall, MapQualitySettings{});
  EXPECT_EQ(q.coverage, static_cast<double>(covered) / wall.size());
}

TEST(MapQuality, EmptyMapHasNoCoverage) {
  const SurfaceDistance truth(Floor());
  const MapQuality q = EvaluateMap({}, truth, {{0.0, 0.0, 0.0}}, MapQualitySettings{});
  EXPECT_EQ(q.points, 0u);
  EXPECT_EQ(q.coverage, 0.0);
}

// A straight pipe along x, 40 m long, radius 0.5 m, its axis on y = z = 0 (where four cubes of
// space meet, as kunming's longest straight runs along y = 0), as a triangle mesh (64 facets
// round: sag 0.6 mm) and as points on its wall.
TriangleMesh StraightPipe() {
  TriangleMesh m;
  const int around = 64, rings = 81;
  for (int r = 0; r < rings; ++r) {
    for (int a = 0; a < around; ++a) {
      const double phi = 2.0 * M_PI * a / around;
      m.vertices.push_back({0.5 * r, 0.5 * std::cos(phi), 0.5 * std::sin(phi)});
    }
  }
  for (int r = 0; r + 1 < rings; ++r) {
    for (int a = 0; a < around; ++a) {
      const int i = r * around + a, j = r * around + (a + 1) % around;
      m.triangles.push_back({i, j, j + around});
      m.triangles.push_back({i, j + around, i + around});
    }
  }
  return m;
}

std::vector<Eigen::Vector3d> PipeWall(double x0, double x1, double step) {
  std::vector<Eigen::Vector3d> w;
  for (double x = x0; x < x1; x += step) {
    for (int a = 0; a < 32; ++a) {
      const double phi = 2.0 * M_PI * (a + 0.5) / 32;
      w.push_back({x, 0.5 * std::cos(phi), 0.5 * std::sin(phi)});
    }
  }
  return w;
}

// The route along the pipe's axis (every 5 cm), the estimate moved by offset(x) with the heading of
// its slope, as the map is.
MapRoute PipeRoute(const std::function<Eigen::Vector3d(double)>& offset) {
  MapRoute route;
  for (double x = 0.025; x < 40.0; x += 0.05) {
    Pose3 truth;
    truth.world_p_body = {x, 0.0, 0.0};
    Pose3 estimate;
    estimate.world_p_body = truth.world_p_body + offset(x);
    const Eigen::Vector3d slope = (offset(x + 1e-3) - offset(x - 1e-3)) / 2e-3;
    estimate.world_q_body =
        Eigen::Quaterniond(Eigen::AngleAxisd(std::atan(slope.y()), Eigen::Vector3d::UnitZ()));
    route.truth.push_back(truth);
    route.estimate.push_back(estimate);
  }
  return route;
}

// The map is the true wall moved by 0.5-0.9 m across the pipe (more than its 0.5 m radius), slowly
// along it, as a heading error moves a map: globally it is off the wall, locally it is sharp.
TEST(MapQuality, LocalAlignmentSeparatesAnOffsetMapFromASmearedOne) {
  const SurfaceDistance truth(StraightPipe());
  const std::vector<Eigen::Vector3d> wall = PipeWall(0.05, 40.0, 0.1);
  const auto offset = [](double x) {
    return Eigen::Vector3d(0.0, 0.7 + 0.2 * std::sin(2.0 * M_PI * x / 80.0), -0.15);
  };
  std::vector<Eigen::Vector3f> offset_map;
  for (const auto& p : PipeWall(0.01, 40.0, 0.02))
    offset_map.push_back((p + offset(p.x())).cast<float>());
  const MapRoute route = PipeRoute(offset);
  const MapQuality global = EvaluateMap(offset_map, truth, wall, MapQualitySettings{});
  const LocalMapQuality local =
      EvaluateMapLocal(offset_map, truth, wall, route, MapQualitySettings{});
  EXPECT_GT(global.rmse_m, 0.3);
  EXPECT_GT(global.ghosting, 0.6);
  EXPECT_LT(global.coverage, 0.3);
  EXPECT_EQ(local.tiles, 4u);
  EXPECT_EQ(local.aligned_tiles, 4u);
  EXPECT_LT(local.rmse_m, 0.01);
  EXPECT_EQ(local.ghosting, 0.0);
  EXPECT_GT(local.coverage, 0.97);
  EXPECT_GT(local.correction_median_m, 0.5);
  // Cubes of space (the room's tiles) cut this pipe along its axis: each holds a quarter of the
  // wall, and the offset map's quarter is not the truth's.
  LocalMapSettings cubes;
  cubes.by_route = false;
  const LocalMapQuality by_cubes =
      EvaluateMapLocal(offset_map, truth, wall, route, MapQualitySettings{}, cubes);
  EXPECT_GT(by_cubes.tiles, 4u);
  EXPECT_LT(by_cubes.coverage, 0.9);
  // A cube has no stretch of route: it reads as a cube (bench map and the review name it so).
  ASSERT_FALSE(by_cubes.worst.empty());
  for (const LocalMapTile& t : by_cubes.worst) EXPECT_TRUE(t.Cube());

  // The same wall seen twice, 40 cm apart: no rigid motion of a tile makes it sharp.
  std::vector<Eigen::Vector3f> smeared;
  for (const auto& p : PipeWall(0.02, 40.0, 0.04)) {
    smeared.push_back(p.cast<float>());
    smeared.push_back((p + Eigen::Vector3d(0.0, 0.4, 0.0)).cast<float>());
  }
  const MapRoute exact = PipeRoute([](double) { return Eigen::Vector3d::Zero(); });
  const LocalMapQuality two = EvaluateMapLocal(smeared, truth, wall, exact, MapQualitySettings{});
  EXPECT_GT(two.ghosting, 0.3);
  EXPECT_GT(two.rmse_m, 0.1);
  // Every tile is listed (there are fewer than eight), worst first, and their shares add up to
  // the two failing shares.
  ASSERT_EQ(two.worst.size(), 4u);
  double shares = 0.0;
  for (std::size_t i = 0; i < two.worst.size(); ++i) {
    shares += two.worst[i].share;
    if (i > 0) {
      EXPECT_GE(two.worst[i - 1].share, two.worst[i].share);
    }
    EXPECT_NEAR(two.worst[i].chainage_to_m - two.worst[i].chainage_from_m, 10.0, 0.1);
    EXPECT_FALSE(two.worst[i].Cube());
    EXPECT_NEAR(two.worst[i].centre.y(), 0.0, 1e-9);
  }
  EXPECT_NEAR(shares, two.ghosting + (1.0 - two.coverage), 1e-9);
  // A route whose two halves do not pair up is refused.
  MapRoute broken = exact;
  broken.truth.pop_back();
  EXPECT_THROW(EvaluateMapLocal(smeared, truth, wall, broken, MapQualitySettings{}),
               std::invalid_argument);
}

// One synthetic sweep: every beam returns 2 m.
LidarScan FlatSweep(double stamp_s) {
  LidarScan s;
  s.stamp_s = stamp_s;
  s.channels = 16;
  s.columns = 1800;
  s.column_period_s = 0.1 / 1800;
  s.range_2mm.assign(16 * 1800, 1000);
  return s;
}

struct Collect : MapListener {
  std::vector<MapIncrement> increments;
  void OnMapIncrement(const MapIncrement& inc) override { increments.push_back(inc); }
};

TEST(MapBuilder, PublishesNewPointsAndRebuildsWithNewPoses) {
  MapBuilder map(RobotCalibration{}, MapSettings{});
  Collect listener;
  map.AddListener(&listener);
  const auto at = [](double x) {
    return [x](double) {
      Pose3 p;
      p.world_p_body = {x, 0.0, 0.0};
      return p;
    };
  };
  map.AddScan(FlatSweep(0.0), at(0.0));
  map.AddScan(FlatSweep(1.0), at(0.0));  // the same place again: nothing new
  ASSERT_EQ(listener.increments.size(), 2u);
  EXPECT_GT(listener.increments[0].new_points.size(), 1000u);
  EXPECT_EQ(listener.increments[0].total_points, listener.increments[0].new_points.size());
  EXPECT_EQ(listener.increments[1].new_points.size(), 0u);
  // The sphere of 2 m returns around the sensor (7.5 cm above the body origin).
  EXPECT_NEAR(listener.increments[0].region_max.z(), 0.075 + 2.0 * std::sin(15.0 * M_PI / 180), 0.03);
  const std::size_t before = map.Stats().points;
  map.Rebuild(at(10.0));
  EXPECT_EQ(map.Stats().scans, 2);
  EXPECT_NEAR(map.Stats().points, before, before * 0.02);
  for (const auto& p : map.Points()) EXPECT_GT(p.x(), 7.9f);
  // The sensor stood at x = 10, 7.5 cm up: along the -1 deg beam the space is free up to the
  // 2 m return, whose 10 cm cell is occupied; straight up no beam went (unknown).
  EXPECT_EQ(map.Occupancy({11.0, 0.0, 0.058}), 0);
  EXPECT_EQ(map.Occupancy({11.95, 0.0, 0.04}), 1);
  EXPECT_EQ(map.Occupancy({10.0, 0.0, 1.0}), -1);
}

// A map wanted only with the final poses (the baseline's): the sweeps are kept, nothing is
// mapped or published until Rebuild(), which maps them as a live map would have been rebuilt.
TEST(MapBuilder, MapOnlyAtTheEndKeepsTheSweepsAndPublishesNothing) {
  MapSettings at_end;
  at_end.map_while_running = false;
  MapBuilder later(RobotCalibration{}, at_end), live(RobotCalibration{}, MapSettings{});
  Collect listener;
  later.AddListener(&listener);
  const auto still = [](double) { return Pose3{}; };
  for (double t : {0.0, 1.0, 2.0}) {
    later.AddScan(FlatSweep(t), still);
    live.AddScan(FlatSweep(t), still);
  }
  EXPECT_TRUE(listener.increments.empty());
  EXPECT_EQ(later.Stats().points, 0u);
  EXPECT_EQ(later.Scans().size(), 3u);
  later.Rebuild(still);
  live.Rebuild(still);
  const MapStats a = later.Stats(), b = live.Stats();
  EXPECT_EQ(a.scans, 3);
  EXPECT_EQ(a.points, b.points);
  EXPECT_EQ(a.octomap_occupied_leaves, b.octomap_occupied_leaves);
  EXPECT_EQ(a.octomap_free_leaves, b.octomap_free_leaves);
  EXPECT_GT(a.octomap_free_leaves, 100u);
  // Without the sweeps held, the map is rebuilt from them read again (a recording): the same
  // map, and only from the sweeps the builder was given (t = 5 was not).
  at_end.keep_scans = false;
  MapBuilder streamed(RobotCalibration{}, at_end);
  for (double t : {0.0, 1.0, 2.0}) streamed.AddScan(FlatSweep(t), still);
  EXPECT_TRUE(streamed.Scans().empty());
  EXPECT_THROW(streamed.Rebuild(still), std::logic_error);
  streamed.RebuildFrom([](const std::function<void(const LidarScan&)>& each) {
    for (double t : {0.0, 1.0, 2.0, 5.0}) each(FlatSweep(t));
  }, still);
  const MapStats c = streamed.Stats();
  EXPECT_EQ(c.scans, 3);
  EXPECT_EQ(c.points, b.points);
  EXPECT_EQ(c.octomap_occupied_leaves, b.octomap_occupied_leaves);
  EXPECT_EQ(c.octomap_free_leaves, b.octomap_free_leaves);
}

// The map made while running freed at the mission's end: nothing left of it, and the rebuild
// from the sweeps read again is the map a builder that kept it rebuilds, point for point.
TEST(MapBuilder, DroppingTheRunningMapChangesNoRebuild) {
  MapSettings streamed;
  streamed.keep_scans = false;
  MapBuilder dropped(RobotCalibration{}, streamed), kept(RobotCalibration{}, streamed);
  const auto pose_at = [](double t) {
    Pose3 p;
    p.world_p_body = Eigen::Vector3d(0.3 * t, 0.0, 0.0);
    return p;
  };
  for (int k = 0; k < 5; ++k) {
    dropped.AddScan(FlatSweep(1.0 * k), pose_at);
    kept.AddScan(FlatSweep(1.0 * k), pose_at);
  }
  ASSERT_GT(dropped.Stats().points, 1000u);
  dropped.DropMap();
  EXPECT_EQ(dropped.Stats().points, 0u);
  EXPECT_TRUE(dropped.Points().empty());
  const auto sweeps = [](const std::function<void(const LidarScan&)>& each) {
    for (int k = 0; k < 5; ++k) each(FlatSweep(1.0 * k));
  };
  const auto later = [&](double t) { return pose_at(t + 0.5); };
  dropped.RebuildFrom(sweeps, later);
  kept.RebuildFrom(sweeps, later);
  EXPECT_EQ(dropped.Stats().scans, 5);
  EXPECT_EQ(dropped.Points(), kept.Points());
  EXPECT_EQ(dropped.Stats().octomap_occupied_leaves, kept.Stats().octomap_occupied_leaves);
}

// A rebuild without an OctoMap (the baseline's map) inserts its voxels on the map's worker
// thread while the caller projects the next sweeps: the same points, in the same order, as the
// rebuild that inserts them itself; and the builder maps while running as before.
TEST(MapBuilder, ARebuildWithoutAnOctomapInsertsOnItsThreadTheSamePoints) {
  MapSettings streamed;
  streamed.keep_scans = false;
  MapSettings no_octomap = streamed;
  no_octomap.octomap_every_n_scans = 0;
  MapBuilder with(RobotCalibration{}, streamed), without(RobotCalibration{}, no_octomap);
  const auto pose_at = [](double t) {
    Pose3 p;
    p.world_p_body = Eigen::Vector3d(0.4 * t, 0.01 * t * t, 0.0);
    p.world_q_body = Eigen::Quaterniond(Eigen::AngleAxisd(0.02 * t, Eigen::Vector3d::UnitZ()));
    return p;
  };
  for (int k = 0; k < 30; ++k) {
    with.AddScan(FlatSweep(0.5 * k), pose_at);
    without.AddScan(FlatSweep(0.5 * k), pose_at);
  }
  EXPECT_EQ(with.Points(), without.Points());
  const auto sweeps = [](const std::function<void(const LidarScan&)>& each) {
    for (int k = 0; k < 30; ++k) each(FlatSweep(0.5 * k));
  };
  const auto later = [&](double t) { return pose_at(1.1 * t + 0.3); };
  with.RebuildFrom(sweeps, later);
  without.RebuildFrom(sweeps, later);
  const MapStats a = with.Stats(), b = without.Stats();
  EXPECT_EQ(b.scans, 30);
  EXPECT_GT(b.points, 1000u);
  EXPECT_GT(b.voxel_s, 0.0);
  EXPECT_EQ(b.octomap_occupied_leaves, 0u);
  EXPECT_GT(a.octomap_occupied_leaves, 100u);
  EXPECT_EQ(with.Points(), without.Points());
}

// By default the OctoMap is made by the rebuild alone: nothing while running, and after the
// rebuild the very tree (the same .bt bytes) that a builder updating it while running too
// ends with.
TEST(MapBuilder, TheOctomapIsMadeByTheRebuildAloneAndIsTheSame) {
  const auto dir = std::filesystem::temp_directory_path() / "pipeslam_octomap_rebuild_test";
  std::filesystem::create_directories(dir);
  const auto pose_at = [](double t) {
    Pose3 p;
    p.world_p_body = Eigen::Vector3d(0.5 * t, 0.0, 0.0);
    return p;
  };
  MapSettings both;
  both.octomap_while_running = true;
  MapBuilder by_rebuild(RobotCalibration{}, MapSettings{}), by_both(RobotCalibration{}, both);
  for (int k = 0; k < 7; ++k) {
    by_rebuild.AddScan(FlatSweep(1.0 * k), pose_at);
    by_both.AddScan(FlatSweep(1.0 * k), pose_at);
  }
  EXPECT_EQ(by_rebuild.Stats().octomap_occupied_leaves + by_rebuild.Stats().octomap_free_leaves,
            0u);
  EXPECT_GT(by_both.Stats().octomap_occupied_leaves, 100u);
  const auto later = [&](double t) { return pose_at(t + 0.25); };
  by_rebuild.Rebuild(later);
  by_both.Rebuild(later);
  EXPECT_GT(by_rebuild.Stats().octomap_occupied_leaves, 100u);
  EXPECT_EQ(by_rebuild.Stats().octomap_occupied_leaves, by_both.Stats().octomap_occupied_leaves);
  EXPECT_EQ(by_rebuild.Stats().octomap_free_leaves, by_both.Stats().octomap_free_leaves);
  by_rebuild.WriteOctomap(dir / "rebuild.bt");
  by_both.WriteOctomap(dir / "both.bt");
  const auto bytes = [](const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), {});
  };
  EXPECT_EQ(bytes(dir / "rebuild.bt"), bytes(dir / "both.bt"));
  std::filesystem::remove_all(dir);
}

TEST(MapBuilder, WritesReadableFilesAtomicallyEvenWhenEmpty) {
  const auto dir = std::filesystem::temp_directory_path() / "pipeslam_map_test";
  std::filesystem::remove_all(dir);
  MapBuilder empty(RobotCalibration{}, MapSettings{});
  empty.WritePcd(dir / "map" / "empty.pcd");
  empty.WriteOctomap(dir / "map" / "empty.bt");
  MapBuilder map(RobotCalibration{}, MapSettings{});
  map.AddScan(FlatSweep(0.0), [](double) { return Pose3{}; });
  map.Rebuild([](double) { return Pose3{}; });  // the OctoMap is made there
  map.WritePcd(dir / "map" / "cloud.pcd");
  map.WritePly(dir / "map" / "cloud.ply");
  map.WriteOctomap(dir / "map" / "octomap.bt");
  const auto head = [](const std::filesystem::path& p) {
    std::ifstream in(p);
    std::string line;
    std::getline(in, line);
    return line;
  };
  EXPECT_EQ(head(dir / "map" / "cloud.ply"), "ply");
  EXPECT_NE(head(dir / "map" / "cloud.pcd").find("PCD"), std::string::npos);
  EXPECT_NE(head(dir / "map" / "empty.pcd").find("PCD"), std::string::npos);
  EXPECT_NE(head(dir / "map" / "octomap.bt").find("Octomap"), std::string::npos);
  const MapStats written = map.Stats();
  const MapStats read = MapBuilder::ReadOctomapStats(dir / "map" / "octomap.bt");
  EXPECT_GT(read.octomap_occupied_leaves, 100u);
  EXPECT_EQ(read.octomap_occupied_leaves, written.octomap_occupied_leaves);
  EXPECT_EQ(read.octomap_free_leaves, written.octomap_free_leaves);
  EXPECT_THROW(MapBuilder::ReadOctomapStats(dir / "map" / "cloud.ply"), std::runtime_error);
  for (const auto& e : std::filesystem::directory_iterator(dir / "map")) {
    EXPECT_EQ(e.path().string().find(".tmp."), std::string::npos) << e.path();
  }
  // A folder that cannot be created: a clear error naming the file, nothing left behind.
  EXPECT_THROW(map.WritePcd("/proc/no/such/cloud.pcd"), std::runtime_error);
  std::filesystem::remove_all(dir);
}

// PCL throws on a failed fallocate (a full disk) with a message that names no file. Under a
// file-size limit of 2 KB the same failure is reproducible: the error must name the file and
// leave neither it nor its temporary behind.
TEST(MapBuilder, AFailedWriteNamesTheFileAndLeavesNothing) {
  const auto dir = std::filesystem::temp_directory_path() / "pipeslam_map_full";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  MapBuilder map(RobotCalibration{}, MapSettings{});
  map.AddScan(FlatSweep(0.0), [](double) { return Pose3{}; });
  ASSERT_GT(map.Stats().points, 1000u);
  const auto old_handler = std::signal(SIGXFSZ, SIG_IGN);
  rlimit saved{};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &saved), 0);
  rlimit small = saved;
  small.rlim_cur = 2048;
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &small), 0);
  for (const char* name : {"cloud.pcd", "cloud.ply"}) {
    std::string message;
    try {
      if (std::string(name).find(".pcd") != std::string::npos) {
        map.WritePcd(dir / name);
      } else {
        map.WritePly(dir / name);
      }
    } catch (const std::runtime_error& e) {
      message = e.what();
    }
    EXPECT_NE(message.find((dir / name).string()), std::string::npos) << name << ": '" << message << "'";
  }
  setrlimit(RLIMIT_FSIZE, &saved);
  std::signal(SIGXFSZ, old_handler);
  EXPECT_TRUE(std::filesystem::is_empty(dir));
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace pipeslam

namespace pipeslam {
namespace {

// Points on a cylinder of radius 0.5 around the x axis from x = 0 to 20, every 2 cm (off the
// reconstruction grid, as measured points are).
std::vector<Eigen::Vector3f> CylinderPoints() {
  std::vector<Eigen::Vector3f> points;
  for (double x = 0.0037; x <= 20.0; x += 0.02) {
    for (int k = 0; k < 157; ++k) {
      const double a = 2.0 * M_PI * (k + 0.31) / 157;
      points.push_back(Eigen::Vector3d(x, 0.5 * std::cos(a), 0.5 * std::sin(a)).cast<float>());
    }
  }
  return points;
}

TEST(SurfaceMesh, ReconstructsTheAnalyticPipeClosedInsideTheData) {
  std::vector<Eigen::Vector3f> axis;
  for (double x = 0.0; x <= 20.0; x += 0.5) axis.push_back(Eigen::Vector3f(x, 0, 0));
  SurfaceMeshSettings settings;
  const auto tiles = ReconstructSurface(CylinderPoints(), axis, settings);
  ASSERT_GE(tiles.size(), 8u);  // 20 m over 10 m tiles, and the axis planes y = 0, z = 0
  double area = 0.0;
  long interior_edges = 0, open_interior_edges = 0;
  for (const SurfaceTile& t : tiles) {
    area += t.Area();
    for (const auto& v : t.vertices) {
      ASSERT_NEAR(Eigen::Vector2f(v.y(), v.z()).norm(), 0.5, 0.01);  // on the wall
      ASSERT_GE(v.x(), t.index[0] * 10.0f - 1e-3f);                   // inside its tile
      ASSERT_LE(v.x(), (t.index[0] + 1) * 10.0f + 1e-3f);
    }
    // Every edge away from the tile's and the data's ends is shared by exactly two triangles,
    // in opposite directions (a consistently oriented, closed surface).
    std::map<std::pair<std::uint32_t, std::uint32_t>, int> directed;
    for (const auto& tri : t.triangles) {
      for (int k = 0; k < 3; ++k) ++directed[{tri[k], tri[(k + 1) % 3]}];
      // Facing the free space: towards the axis.
      const Eigen::Vector3f c = (t.vertices[tri[0]] + t.vertices[tri[1]] + t.vertices[tri[2]]) / 3;
      const Eigen::Vector3f n = (t.vertices[tri[1]] - t.vertices[tri[0]]).cross(t.vertices[tri[2]] - t.vertices[tri[0]]);
      if (n.squaredNorm() > 1e-12f) {
        ASSERT_LT(n.dot(Eigen::Vector3f(0, c.y(), c.z())), 0.0f);
      }
    }
    for (const auto& [e, count] : directed) {
      // Edges on a tile's faces (the tube is cut by the tile grid at x = 10, y = 0 and z = 0)
      // and at the data's two ends are boundary edges; all others must be closed.
      const Eigen::Vector3f m = 0.5f * (t.vertices[e.first] + t.vertices[e.second]);
      bool near_face = m.x() < 0.3f || m.x() > 19.7f;
      for (int k = 0; k < 3; ++k) {
        near_face = near_face || m[k] - t.index[k] * 10.0f < 0.15f || (t.index[k] + 1) * 10.0f - m[k] < 0.15f;
      }
      if (near_face) continue;
      ++interior_edges;
      EXPECT_EQ(count, 1);
      if (!directed.count({e.second, e.first})) ++open_interior_edges;
    }
  }
  EXPECT_GT(interior_edges, 10000);
  EXPECT_EQ(open_interior_edges, 0);
  // Area of the analytic tube, 2 pi r L, within 2 % (the data ends half a cell short).
  EXPECT_NEAR(area, 2.0 * M_PI * 0.5 * 20.0, 0.02 * 2.0 * M_PI * 0.5 * 20.0);
  settings.decimate_cell_m = 0.15;
  double decimated_area = 0.0;
  std::size_t full = 0, fewer = 0;
  for (const auto& t : tiles) full += t.triangles.size();
  for (const auto& t : ReconstructSurface(CylinderPoints(), axis, settings)) {
    decimated_area += t.Area();
    fewer += t.triangles.size();
  }
  EXPECT_LT(fewer, full / 2);
  // Vertex clustering is crude: cut corners lose area (measured: 9 % at 15 cm on this tube).
  EXPECT_NEAR(decimated_area, area, 0.10 * area);
  EXPECT_TRUE(ReconstructSurface({}, axis, settings).empty());
}

// Tiles are shared out to threads: the result must not depend on how many.
TEST(SurfaceMesh, TheSameMeshOnOneThreadAndOnThree) {
  std::vector<Eigen::Vector3f> axis;
  for (double x = 0.0; x <= 20.0; x += 0.5) axis.push_back(Eigen::Vector3f(x, 0, 0));
  SurfaceMeshSettings one, three;
  one.threads = 1;
  three.threads = 3;
  const auto a = ReconstructSurface(CylinderPoints(), axis, one);
  const auto b = ReconstructSurface(CylinderPoints(), axis, three);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].index, b[i].index);
    EXPECT_EQ(a[i].triangles, b[i].triangles);
    ASSERT_EQ(a[i].vertices.size(), b[i].vertices.size());
    for (std::size_t k = 0; k < a[i].vertices.size(); ++k) ASSERT_EQ(a[i].vertices[k], b[i].vertices[k]);
  }
}

// A surface tile's PLY names its vertices in 16 bits when they fit and in 32 when not; either
// way ReadPly gives back the very vertices and triangles.
TEST(SurfaceMesh, TilePlyIndicesAre16BitsWhereTheyFitAndReadBack) {
  const auto dir = std::filesystem::temp_directory_path() / "pipeslam_tile_ply_test";
  std::filesystem::create_directories(dir);
  for (const std::uint32_t n : {300u, 70000u}) {
    SurfaceTile tile;
    for (std::uint32_t i = 0; i < n; ++i)
      tile.vertices.emplace_back(0.01f * static_cast<float>(i),
                                 std::sin(0.1f * static_cast<float>(i)), 0.5f);
    for (std::uint32_t i = 0; i + 2 < n; i += 2) tile.triangles.push_back({i, n - 1 - i, i + 1});
    const auto path = dir / ("tile_" + std::to_string(n) + ".ply");
    WriteTilePly(tile, path);
    std::ifstream in(path, std::ios::binary);
    std::string head(400, '\0');
    in.read(head.data(), static_cast<std::streamsize>(head.size()));
    EXPECT_NE(head.find(n <= 65536 ? "list uchar ushort vertex_indices"
                                   : "list uchar uint vertex_indices"),
              std::string::npos)
        << n;
    const FloatMesh back = ReadPly(path);
    EXPECT_EQ(back.vertices, tile.vertices) << n;
    EXPECT_EQ(back.triangles, tile.triangles) << n;
    EXPECT_EQ(std::filesystem::file_size(path), head.find("end_header\n") + 11 + 12 * n +
                                                    tile.triangles.size() * (n <= 65536 ? 7 : 13));
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace pipeslam
