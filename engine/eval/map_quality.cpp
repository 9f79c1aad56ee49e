#include "eval/map_quality.h"

#include <embree3/rtcore.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <tuple>
#include <unordered_map>

#include "core/parallel_for.h"
#include "eval/trajectory_metrics.h"
#include "mapping/kd_tree.h"

namespace pipeslam {
namespace {

// Closest point to p on triangle (a, b, c), by the Voronoi regions of its vertices and edges.
Eigen::Vector3d ClosestOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                  const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) return a + ab * (d1 / (d1 - d3));
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) return a + ac * (d2 / (d2 - d6));
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
    return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
  }
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

}  // namespace

struct SurfaceDistance::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> vertices;  // shifted
  std::vector<Eigen::Vector3i> triangles;

  struct Query {
    const Impl* self;
    Eigen::Vector3d p;
    double best2 = std::numeric_limits<double>::max();
    Eigen::Vector3d best = Eigen::Vector3d::Zero();  // shifted
    unsigned triangle = 0;
  };

  static bool Callback(RTCPointQueryFunctionArguments* args) {
    auto* q = static_cast<Query*>(args->userPtr);
    const Eigen::Vector3i& t = q->self->triangles[args->primID];
    const auto& v = q->self->vertices;
    const Eigen::Vector3d c = ClosestOnTriangle(q->p, v[t[0]], v[t[1]], v[t[2]]);
    const double d2 = (c - q->p).squaredNorm();
    if (d2 >= q->best2) return false;
    q->best2 = d2;
    q->best = c;
    q->triangle = args->primID;
    const float d = static_cast<float>(std::sqrt(d2));
    if (d >= args->query->radius) return false;  // beyond the sphere: only an upper bound
    args->query->radius = d;
    return true;  // the search radius shrank
  }
  // The nearest triangle to q.p within limit (infinity: anywhere) into q; false when none is.
  bool Search(Query& q, float limit) const;
};

SurfaceDistance::SurfaceDistance(const TriangleMesh& mesh) : impl_(std::make_unique<Impl>()) {
  if (mesh.triangles.empty()) throw std::invalid_argument("the true surface has no triangles");
  Eigen::Vector3d lo = mesh.vertices.front(), hi = lo;
  for (const auto& v : mesh.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  impl_->offset = 0.5 * (lo + hi);
  for (const auto& v : mesh.vertices) impl_->vertices.push_back(v - impl_->offset);
  impl_->triangles = mesh.triangles;
  impl_->device = rtcNewDevice("threads=1");
  impl_->scene = rtcNewScene(impl_->device);
  RTCGeometry geom = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0,
                                                         RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                                                         impl_->vertices.size()));
  for (std::size_t i = 0; i < impl_->vertices.size(); ++i) {
    for (int k = 0; k < 3; ++k) vb[3 * i + k] = static_cast<float>(impl_->vertices[i][k]);
  }
  auto* ib = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0,
                                                            RTC_FORMAT_UINT3, 3 * sizeof(unsigned),
                                                            impl_->triangles.size()));
  for (std::size_t i = 0; i < impl_->triangles.size(); ++i) {
    for (int k = 0; k < 3; ++k) ib[3 * i + k] = static_cast<unsigned>(impl_->triangles[i][k]);
  }
  rtcCommitGeometry(geom);
  rtcAttachGeometry(impl_->scene, geom);
  rtcReleaseGeometry(geom);
  rtcCommitScene(impl_->scene);
}

SurfaceDistance::~SurfaceDistance() {
  if (impl_->scene) rtcReleaseScene(impl_->scene);
  if (impl_->device) rtcReleaseDevice(impl_->device);
}

double SurfaceDistance::Distance(const Eigen::Vector3d& p) const {
  return (Closest(p) - p).norm();
}

std::optional<double> SurfaceDistance::DistanceWithin(const Eigen::Vector3d& p,
                                                      double limit_m) const {
  Impl::Query q{impl_.get(), p - impl_->offset};
  if (!impl_->Search(q, static_cast<float>(limit_m))) return std::nullopt;
  return (q.best + impl_->offset - p).norm();  // as Distance() computes it
}

bool SurfaceDistance::Impl::Search(Query& q, float limit) const {
  // Embree visits every BVH node that overlaps the search sphere, in no particular order, so an
  // unbounded query from a point far off the surface tests many triangles before the radius
  // shrinks. Start small and widen: a distance found within the radius is the nearest.
  float radius = std::min(0.25f, limit);
  for (;;) {
    RTCPointQuery query;
    query.x = static_cast<float>(q.p.x());
    query.y = static_cast<float>(q.p.y());
    query.z = static_cast<float>(q.p.z());
    query.time = 0.0f;
    query.radius = radius;
    RTCPointQueryContext context;
    rtcInitPointQueryContext(&context);
    rtcPointQuery(scene, &query, &context, &Impl::Callback, &q);
    const double r = radius;
    if (q.best2 <= r * r || !std::isfinite(radius)) return true;
    if (radius >= limit) return false;  // nothing within the limit
    // A triangle met beyond the radius still bounds the answer from above.
    radius = q.best2 < std::numeric_limits<double>::max() ? static_cast<float>(std::sqrt(q.best2)) * 1.0001f
                                                           : radius * 4.0f;
    if (radius > 1e6f) radius = std::numeric_limits<float>::infinity();
    radius = std::min(radius, limit);
  }
}

Eigen::Vector3d SurfaceDistance::Closest(const Eigen::Vector3d& p, Eigen::Vector3d* normal) const {
  Impl::Query q{impl_.get(), p - impl_->offset};
  impl_->Search(q, std::numeric_limits<float>::infinity());
  if (normal) {
    const Eigen::Vector3i& t = impl_->triangles[q.triangle];
    const auto& v = impl_->vertices;
    const Eigen::Vector3d n = (v[t[1]] - v[t[0]]).cross(v[t[2]] - v[t[0]]);
    *normal = n.norm() > 0.0 ? Eigen::Vector3d(n.normalized()) : Eigen::Vector3d::Zero();
  }
  return q.best + impl_->offset;
}

namespace {

// rmse, mean, p95, max and ghosting of every map point's distance d.
void FillDistanceFigures(std::vector<double>& d, MapQuality& q) {
  double sum = 0.0, sum2 = 0.0;
  std::size_t ghosts = 0;
  for (const double e : d) {
    sum += e;
    sum2 += e * e;
    ghosts += e > q.ghost_threshold_m;
  }
  const double n = static_cast<double>(d.size());
  q.mean_m = sum / n;
  q.rmse_m = std::sqrt(sum2 / n);
  q.ghosting = ghosts / n;
  const std::size_t k95 = std::min(d.size() - 1, static_cast<std::size_t>(std::ceil(0.95 * n)) - 1);
  std::nth_element(d.begin(), d.begin() + static_cast<long>(k95), d.end());
  q.p95_m = d[k95];
  q.max_m = *std::max_element(d.begin(), d.end());
}

// The same when only every stride-th far point was measured (far: the far points' indices, in
// order; the others' d is -1): each measured one stands for itself and the stride - 1 after
// it. Every far point is a ghost; every near one is nearer than every far one.
void FillSampledDistanceFigures(const std::vector<double>& d, const std::vector<std::size_t>& far,
                                std::size_t stride, MapQuality& q) {
  std::vector<double> near;
  near.reserve(d.size() - far.size());
  std::vector<std::pair<double, std::size_t>> measured;  // distance, the far points it stands for
  double sum = 0.0, sum2 = 0.0;
  std::size_t ghosts = far.size();
  for (std::size_t k = 0, i = 0; i < d.size(); ++i) {
    if (k < far.size() && far[k] == i) {
      if (k % stride == 0) measured.emplace_back(d[i], std::min(stride, far.size() - k));
      ++k;
      continue;
    }
    near.push_back(d[i]);
    sum += d[i];
    sum2 += d[i] * d[i];
    ghosts += d[i] > q.ghost_threshold_m;
  }
  double max = near.empty() ? 0.0 : *std::max_element(near.begin(), near.end());
  for (const auto& [e, weight] : measured) {
    sum += weight * e;
    sum2 += weight * e * e;
    max = std::max(max, e);
  }
  const double n = static_cast<double>(d.size());
  q.mean_m = sum / n;
  q.rmse_m = std::sqrt(sum2 / n);
  q.ghosting = ghosts / n;
  q.max_m = max;
  const std::size_t k95 = std::min(d.size() - 1, static_cast<std::size_t>(std::ceil(0.95 * n)) - 1);
  if (k95 < near.size()) {
    std::nth_element(near.begin(), near.begin() + static_cast<long>(k95), near.end());
    q.p95_m = near[k95];
    return;
  }
  // Among the far points: walk their measured distances in order, each weighing its share.
  std::sort(measured.begin(), measured.end());
  std::size_t below = near.size();
  q.p95_m = measured.back().first;
  for (const auto& [e, weight] : measured) {
    below += weight;
    if (below > k95) {
      q.p95_m = e;
      break;
    }
  }
}

}  // namespace

// How far a wall sample may lie off the true surface it was cast onto.
constexpr double kCoverageMarginM = 0.01;

MapQuality EvaluateMap(const std::vector<Eigen::Vector3f>& map_points, const SurfaceDistance& truth,
                       const std::vector<Eigen::Vector3d>& wall_samples,
                       const MapQualitySettings& settings) {
  MapQuality q;
  q.points = map_points.size();
  q.wall_samples = wall_samples.size();
  q.ghost_threshold_m = 3.0 * settings.lidar_sigma_m + settings.ghost_margin_m;
  if (map_points.empty()) return q;
  // Point queries on a committed Embree scene may run concurrently: split the points. A
  // distance beyond far_m is left at -1 at first.
  const double far_m = std::max(settings.far_m, q.ghost_threshold_m);
  std::vector<double> d(map_points.size());
  const unsigned threads =
      std::max(1u, std::min(settings.threads, static_cast<unsigned>(d.size() / 10000 + 1)));
  ParallelFor(threads, [&](unsigned t) {
    for (std::size_t i = t; i < d.size(); i += threads) {
      d[i] = truth.DistanceWithin(map_points[i].cast<double>(), far_m).value_or(-1.0);
    }
  });
  std::vector<std::size_t> far;
  for (std::size_t i = 0; i < d.size(); ++i) {
    if (d[i] < 0.0) far.push_back(i);
  }
  q.far_points = far.size();
  // Every far point measured, or every stride-th of them (the first of each run of stride).
  const std::size_t stride = far.size() <= std::max<std::size_t>(settings.far_sample, 1)
                                 ? 1
                                 : (far.size() + settings.far_sample - 1) / settings.far_sample;
  std::vector<std::size_t> measured;
  for (std::size_t k = 0; k < far.size(); k += stride) measured.push_back(far[k]);
  q.far_points_measured = measured.size();
  ParallelFor(threads, [&](unsigned t) {
    for (std::size_t k = t; k < measured.size(); k += threads) {
      d[measured[k]] = truth.Distance(map_points[measured[k]].cast<double>());
    }
  });
  // Only a point within the coverage radius of the true surface can be within it of a wall
  // sample (the samples are ray hits on that surface, to Embree's float precision: the margin
  // covers it), so the coverage's k-d tree holds those alone and finds what a tree of them all
  // would. A drifted baseline keeps a fraction of a percent of its 12 million points on kunming.
  // Taken before the figures below sort the distances.
  std::vector<Eigen::Vector3f> near_wall;
  // Map points are near the origin's kilometres: search in a frame shifted to their centre.
  const Eigen::Vector3d shift = map_points.front().cast<double>();
  if (!wall_samples.empty()) {
    const double keep_m = settings.coverage_radius_m + kCoverageMarginM;
    for (std::size_t i = 0; i < map_points.size(); ++i) {
      if (d[i] >= 0.0 && d[i] <= keep_m)
        near_wall.push_back((map_points[i].cast<double>() - shift).cast<float>());
    }
  }
  if (stride == 1) {
    FillDistanceFigures(d, q);
  } else {
    FillSampledDistanceFigures(d, far, stride, q);
  }
  std::vector<double>().swap(d);
  if (!wall_samples.empty()) {
    std::size_t covered = 0;
    if (!near_wall.empty()) {
      const KdTree3f tree(near_wall);
      const auto radius = static_cast<float>(settings.coverage_radius_m);
      for (const auto& w : wall_samples)
        covered += tree.AnyWithin((w - shift).cast<float>(), radius);
    }
    q.coverage = static_cast<double>(covered) / wall_samples.size();
  }
  return q;
}

namespace {

struct CellKey {
  int x, y, z;
  bool operator==(const CellKey& o) const { return x == o.x && y == o.y && z == o.z; }
};
struct CellHash {
  std::size_t operator()(const CellKey& k) const {
    return (static_cast<std::size_t>(k.x) * 73856093u) ^ (static_cast<std::size_t>(k.y) * 19349663u) ^
           (static_cast<std::size_t>(k.z) * 83492791u);
  }
};

CellKey CellOf(const Eigen::Vector3d& p, double tile) {
  return {static_cast<int>(std::floor(p.x() / tile)), static_cast<int>(std::floor(p.y() / tile)),
          static_cast<int>(std::floor(p.z() / tile))};
}

// At most `cap` distinct indices of [0, size), drawn with a fixed seed (a stride would pick the
// same beam or the same angle of a structured cloud every time), in increasing order.
std::vector<std::size_t> Subset(std::size_t size, std::size_t cap) {
  std::vector<std::size_t> all(size);
  for (std::size_t i = 0; i < size; ++i) all[i] = i;
  if (size <= cap) return all;
  std::mt19937_64 rng(size);
  for (std::size_t i = 0; i < cap; ++i) {
    std::uniform_int_distribution<std::size_t> pick(i, size - 1);
    std::swap(all[i], all[pick(rng)]);
  }
  all.resize(cap);
  std::sort(all.begin(), all.end());
  return all;
}

struct TileResult {
  std::vector<double> distances;  // of the measured points, after alignment
  std::size_t wall = 0, covered = 0;
  double correction_m = 0.0;
  bool aligned = false;
};

// Rigid alignment of one tile's points to the truth, then its distances and coverage.
TileResult EvaluateTile(
    const std::vector<Eigen::Vector3d>& points,         // the tile's, shifted
    const std::vector<Eigen::Vector3d>& neighbourhood,  // tile +- margin, shifted
    const std::vector<Eigen::Vector3d>& wall,           // the tile's, shifted
    const Eigen::Vector3d& shift, const Eigen::Isometry3d& start, const SurfaceDistance& truth,
    const MapQualitySettings& settings, const LocalMapSettings& local) {
  TileResult r;
  Eigen::Isometry3d T = start;
  if (points.size() >= local.min_points) {
    const std::vector<std::size_t> pick = Subset(points.size(), local.align_points);
    const auto sum_of_squares = [&](const Eigen::Isometry3d& at) {
      double sum2 = 0.0;
      for (const std::size_t i : pick) {
        const Eigen::Vector3d p = at * points[i];
        sum2 += (p - (truth.Closest(p + shift) - shift)).squaredNorm();
      }
      return sum2;
    };
    // Point-to-plane Gauss-Newton on the rotation vector and translation, from the start the
    // trajectory gives. The normal equations are damped by a millionth of their scale, so that the
    // unobservable directions of a straight tile (axial shift, roll) stay where they are instead of
    // making the solve singular. The pose with the least distance is kept (the identity
    // included), so an alignment never makes a tile read worse.
    Eigen::Isometry3d best = start;
    double best_sum2 = std::numeric_limits<double>::infinity();
    if (!start.matrix().isIdentity(0.0)) {
      best = Eigen::Isometry3d::Identity();
      best_sum2 = sum_of_squares(best);
    }
    bool last = false;
    for (int it = 0; it <= local.max_iterations; ++it) {
      Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
      Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
      double sum2 = 0.0;
      for (const std::size_t i : pick) {
        const Eigen::Vector3d p = T * points[i];
        Eigen::Vector3d n;
        const Eigen::Vector3d c = truth.Closest(p + shift, &n) - shift;
        if (n.squaredNorm() == 0.0) continue;
        Eigen::Matrix<double, 6, 1> J;
        J << p.cross(n), n;
        const double residual = n.dot(p - c);
        sum2 += (p - c).squaredNorm();
        H += J * J.transpose();
        g += J * residual;
      }
      if (sum2 < best_sum2) {
        best_sum2 = sum2;
        best = T;
      }
      if (last || it == local.max_iterations) break;
      H.diagonal().array() += 1e-6 * H.trace() / 6.0 + 1e-12;
      const Eigen::Matrix<double, 6, 1> x = -H.ldlt().solve(g);
      if (!x.allFinite()) break;
      Eigen::Isometry3d step = Eigen::Isometry3d::Identity();
      const double angle = x.head<3>().norm();
      if (angle > 0.0) step.linear() = Eigen::AngleAxisd(angle, x.head<3>() / angle).toRotationMatrix();
      step.translation() = x.tail<3>();
      T = step * T;
      // A bound on the motion of any point of the tile in this step; once small, the distances are
      // measured once more at the new pose and the loop ends.
      last = x.tail<3>().norm() + angle * local.tile_m < local.converged_m;
    }
    T = best;
    r.aligned = true;
    double sum2 = 0.0;
    for (const auto& p : points) sum2 += (T * p - p).squaredNorm();
    r.correction_m = std::sqrt(sum2 / static_cast<double>(points.size()));
  }
  for (const std::size_t i : Subset(points.size(), local.measure_points)) {
    r.distances.push_back(truth.Distance(T * points[i] + shift));
  }
  if (!wall.empty()) {
    std::vector<Eigen::Vector3f> aligned;
    aligned.reserve(neighbourhood.size());
    for (const auto& p : neighbourhood) aligned.push_back((T * p).cast<float>());
    const KdTree3f tree(aligned);
    const auto radius = static_cast<float>(settings.coverage_radius_m);
    r.wall = wall.size();
    for (const auto& w : wall) r.covered += tree.Size() > 0 && tree.AnyWithin(w.cast<float>(), radius);
  }
  return r;
}

// A route's chainage (along its estimate) and its nodes: a pose every node_m of it, each standing
// for the stretch around it, in coordinates relative to the first pose (for floats), with a tree
// of the nodes' true positions.
struct RouteNodes {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  std::vector<double> chainage;    // of every pose
  std::vector<std::size_t> nodes;  // pose indices
  KdTree3f truth_tree;
  double ChainageOfNearestTrueNode(const Eigen::Vector3d& p) const {
    const int k = truth_tree.Nearest((p - origin).cast<float>(), std::numeric_limits<float>::max());
    return k >= 0 ? chainage[nodes[static_cast<std::size_t>(k)]] : 0.0;
  }
};

RouteNodes NodesAlong(const MapRoute& route, double node_m) {
  RouteNodes r;
  const std::size_t n = route.estimate.size();
  r.origin = route.estimate.front().world_p_body;
  r.chainage.assign(n, 0.0);
  for (std::size_t i = 1; i < n; ++i) {
    r.chainage[i] = r.chainage[i - 1] +
                    (route.estimate[i].world_p_body - route.estimate[i - 1].world_p_body).norm();
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (r.nodes.empty() || r.chainage[i] - r.chainage[r.nodes.back()] >= node_m || i + 1 == n)
      r.nodes.push_back(i);
  }
  std::vector<Eigen::Vector3f> truth;
  for (const std::size_t i : r.nodes)
    truth.push_back((route.truth[i].world_p_body - r.origin).cast<float>());
  r.truth_tree = KdTree3f(truth);
  return r;
}

// The tiles of a local evaluation, each with its figures, the centre it is reported at and its
// chainage along the route's estimate.
struct LocalTiles {
  std::vector<TileResult> results;
  std::vector<Eigen::Vector3d> centres;
  std::vector<double> from_m, to_m;
  void Resize(std::size_t n) {
    results.assign(n, TileResult{});
    centres.assign(n, Eigen::Vector3d::Zero());
    from_m.assign(n, 0.0);
    to_m.assign(n, 0.0);
  }
};

// The rigid motion that takes some of the route's estimated poses to their truths: the rotation
// that best turns each estimated attitude into its true one (the chordal mean), then the
// translation between the centroids; in coordinates shifted by the estimated centroid
// (x_true - s = R (x - s) + t), which *shift receives, and the true centroid in *truth_mean.
Eigen::Isometry3d RigidStart(const MapRoute& route, const std::vector<std::size_t>& poses,
                             Eigen::Vector3d* shift, Eigen::Vector3d* truth_mean) {
  Eigen::Matrix3d rotations = Eigen::Matrix3d::Zero();
  Eigen::Vector3d estimate_mean = Eigen::Vector3d::Zero();
  *truth_mean = Eigen::Vector3d::Zero();
  for (const std::size_t i : poses) {
    rotations += route.truth[i].world_q_body.toRotationMatrix() *
                 route.estimate[i].world_q_body.toRotationMatrix().transpose();
    estimate_mean += route.estimate[i].world_p_body;
    *truth_mean += route.truth[i].world_p_body;
  }
  estimate_mean /= static_cast<double>(poses.size());
  *truth_mean /= static_cast<double>(poses.size());
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(rotations, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d R = svd.matrixU() * svd.matrixV().transpose();
  if (R.determinant() < 0.0) {
    Eigen::Matrix3d flip = Eigen::Matrix3d::Identity();
    flip(2, 2) = -1.0;
    R = svd.matrixU() * flip * svd.matrixV().transpose();
  }
  Eigen::Isometry3d start = Eigen::Isometry3d::Identity();
  start.linear() = R;
  start.translation() = *truth_mean - estimate_mean;
  *shift = estimate_mean;
  return start;
}

// Cubes of space (a room: its walls lie metres from the path, nearer to some other part of it
// than to where they were seen from), each aligned from where it lies.
LocalTiles CubeTiles(const std::vector<Eigen::Vector3f>& map_points, const SurfaceDistance& truth,
                     const std::vector<Eigen::Vector3d>& wall_samples, const RouteNodes& along,
                     const MapQualitySettings& settings, const LocalMapSettings& local) {
  const double tile = local.tile_m;
  std::unordered_map<CellKey, std::vector<std::size_t>, CellHash> point_cells, wall_cells;
  for (std::size_t i = 0; i < map_points.size(); ++i) {
    const Eigen::Vector3d p = map_points[i].cast<double>();
    if (p.allFinite()) point_cells[CellOf(p, tile)].push_back(i);
  }
  for (std::size_t i = 0; i < wall_samples.size(); ++i) wall_cells[CellOf(wall_samples[i], tile)].push_back(i);
  // Tiles in a fixed order, so that the figures do not depend on hashing.
  std::vector<CellKey> keys;
  for (const auto& [k, v] : point_cells) keys.push_back(k);
  for (const auto& [k, v] : wall_cells) {
    if (!point_cells.count(k)) keys.push_back(k);
  }
  std::sort(keys.begin(), keys.end(), [](const CellKey& a, const CellKey& b) {
    return std::tie(a.x, a.y, a.z) < std::tie(b.x, b.y, b.z);
  });
  // A wall sample near a tile's face may be mapped by points that fell into the next tile.
  const double margin = 1.0;
  LocalTiles out;
  out.Resize(keys.size());
  const unsigned threads = std::max(1u, std::min(settings.threads, static_cast<unsigned>(keys.size())));
  ParallelFor(threads, [&](unsigned t) {
    for (std::size_t c = t; c < keys.size(); c += threads) {
      const CellKey& k = keys[c];
      const Eigen::Vector3d lo = Eigen::Vector3d(k.x, k.y, k.z) * tile;
      const Eigen::Vector3d shift = lo + Eigen::Vector3d::Constant(0.5 * tile);
      std::vector<Eigen::Vector3d> points, neighbourhood, wall;
      if (const auto it = point_cells.find(k); it != point_cells.end()) {
        for (const std::size_t i : it->second)
          points.push_back(map_points[i].cast<double>() - shift);
      }
      for (int dx = -1; dx <= 1; ++dx) {
        for (int dy = -1; dy <= 1; ++dy) {
          for (int dz = -1; dz <= 1; ++dz) {
            const auto it = point_cells.find({k.x + dx, k.y + dy, k.z + dz});
            if (it == point_cells.end()) continue;
            for (const std::size_t i : it->second) {
              const Eigen::Vector3d p = map_points[i].cast<double>();
              if (((p - lo).array() >= -margin).all() && ((p - lo).array() <= tile + margin).all()) {
                neighbourhood.push_back(p - shift);
              }
            }
          }
        }
      }
      if (const auto it = wall_cells.find(k); it != wall_cells.end()) {
        for (const std::size_t i : it->second) wall.push_back(wall_samples[i] - shift);
      }
      out.results[c] = EvaluateTile(points, neighbourhood, wall, shift,
                                    Eigen::Isometry3d::Identity(), truth, settings, local);
      out.centres[c] = shift;
      // Where the route passes nearest the cube, for the worst tiles' chainage.
      out.from_m[c] = out.to_m[c] = along.ChainageOfNearestTrueNode(shift);
    }
  });
  return out;
}

// Stretches of the route (a pipe network): a map point belongs to the stretch of its nearest node
// on the estimate it was mapped with, a wall sample to that of its nearest node on the truth;
// each stretch is aligned starting from RigidStart of its poses.
LocalTiles RouteTiles(const std::vector<Eigen::Vector3f>& map_points, const SurfaceDistance& truth,
                      const std::vector<Eigen::Vector3d>& wall_samples, const MapRoute& route,
                      const RouteNodes& along, const MapQualitySettings& settings,
                      const LocalMapSettings& local) {
  const double tile = local.tile_m;
  const auto tile_of = [&](double c) { return static_cast<std::size_t>(std::floor(c / tile)); };
  const std::size_t tiles = tile_of(along.chainage.back()) + 1;
  std::vector<Eigen::Vector3f> node_estimate;
  for (const std::size_t i : along.nodes)
    node_estimate.push_back((route.estimate[i].world_p_body - along.origin).cast<float>());
  const KdTree3f estimate_tree(node_estimate);
  const float unbounded = std::numeric_limits<float>::max();
  const unsigned threads = std::max(1u, settings.threads);
  std::vector<int> point_node(map_points.size(), -1);
  ParallelFor(threads, [&](unsigned t) {
    for (std::size_t i = t; i < map_points.size(); i += threads) {
      const Eigen::Vector3d p = map_points[i].cast<double>() - along.origin;
      if (p.allFinite()) point_node[i] = estimate_tree.Nearest(p.cast<float>(), unbounded);
    }
  });
  std::vector<std::vector<std::size_t>> by_node(along.nodes.size());
  for (std::size_t i = 0; i < map_points.size(); ++i) {
    if (point_node[i] >= 0) by_node[static_cast<std::size_t>(point_node[i])].push_back(i);
  }
  // Each wall sample's tile found on the threads, the samples then dealt out in their order.
  std::vector<std::size_t> sample_tile(wall_samples.size());
  ParallelFor(threads, [&](unsigned t) {
    for (std::size_t i = t; i < wall_samples.size(); i += threads)
      sample_tile[i] = tile_of(along.ChainageOfNearestTrueNode(wall_samples[i]));
  });
  std::vector<std::vector<std::size_t>> wall_of(tiles), poses_of(tiles);
  for (std::size_t i = 0; i < wall_samples.size(); ++i) wall_of[sample_tile[i]].push_back(i);
  for (std::size_t i = 0; i < along.chainage.size(); ++i)
    poses_of[tile_of(along.chainage[i])].push_back(i);
  // A wall sample near a tile's end may be mapped by points of the next tile.
  const double margin = 1.0;
  LocalTiles out;
  out.Resize(tiles);
  for (std::size_t c = 0; c < tiles; ++c) {
    out.from_m[c] = static_cast<double>(c) * tile;
    out.to_m[c] = std::min(along.chainage.back(), out.from_m[c] + tile);
  }
  ParallelFor(std::min<unsigned>(threads, static_cast<unsigned>(tiles)), [&](unsigned t) {
    for (std::size_t c = t; c < tiles; c += threads) {
      if (poses_of[c].empty()) {  // a stretch the route jumped over: its wall counts as missed
        out.results[c].wall = wall_of[c].size();
        continue;
      }
      Eigen::Vector3d shift;
      const Eigen::Isometry3d start = RigidStart(route, poses_of[c], &shift, &out.centres[c]);
      std::vector<Eigen::Vector3d> points, neighbourhood, wall;
      const double lo = out.from_m[c], hi = lo + tile;
      for (std::size_t k = 0; k < along.nodes.size(); ++k) {
        const double ck = along.chainage[along.nodes[k]];
        if (ck < lo - margin || ck >= hi + margin) continue;
        const bool own = tile_of(ck) == c;
        for (const std::size_t i : by_node[k]) {
          const Eigen::Vector3d p = map_points[i].cast<double>() - shift;
          if (own) points.push_back(p);
          neighbourhood.push_back(p);
        }
      }
      for (const std::size_t i : wall_of[c]) wall.push_back(wall_samples[i] - shift);
      out.results[c] =
          EvaluateTile(points, neighbourhood, wall, shift, start, truth, settings, local);
    }
  });
  return out;
}
}  // namespace

MapRoute RouteAlong(const std::vector<StampedPose>& estimate,
                    const std::vector<StampedPose>& truth) {
  MapRoute route;
  for (const StampedPose& e : estimate) {
    if (const std::optional<Pose3> t = TruthAt(truth, e.stamp_s)) {
      route.estimate.push_back(e.pose);
      route.truth.push_back(*t);
    }
  }
  return route;
}

LocalMapQuality EvaluateMapLocal(const std::vector<Eigen::Vector3f>& map_points,
                                 const SurfaceDistance& truth,
                                 const std::vector<Eigen::Vector3d>& wall_samples,
                                 const MapRoute& route, const MapQualitySettings& settings,
                                 const LocalMapSettings& local) {
  LocalMapQuality q;
  q.tile_m = local.tile_m;
  if (route.estimate.size() != route.truth.size()) {
    throw std::invalid_argument("EvaluateMapLocal: the route has " +
                                std::to_string(route.estimate.size()) + " estimated poses and " +
                                std::to_string(route.truth.size()) + " true ones");
  }
  if (map_points.empty() || route.estimate.empty() || !(local.tile_m > 0.0)) return q;
  const RouteNodes along = NodesAlong(route, local.node_m);
  const LocalTiles tiles =
      local.by_route ? RouteTiles(map_points, truth, wall_samples, route, along, settings, local)
                     : CubeTiles(map_points, truth, wall_samples, along, settings, local);
  const std::vector<TileResult>& results = tiles.results;
  std::vector<double> all, corrections;
  std::size_t wall = 0, covered = 0, ghosts = 0;
  const double threshold = 3.0 * settings.lidar_sigma_m + settings.ghost_margin_m;
  std::vector<std::size_t> tile_ghosts(results.size(), 0);
  for (std::size_t c = 0; c < results.size(); ++c) {
    const TileResult& r = results[c];
    q.tiles += !r.distances.empty();
    q.aligned_tiles += r.aligned;
    if (r.aligned) corrections.push_back(r.correction_m);
    for (const double d : r.distances) tile_ghosts[c] += d > threshold;
    ghosts += tile_ghosts[c];
    all.insert(all.end(), r.distances.begin(), r.distances.end());
    wall += r.wall;
    covered += r.covered;
  }
  q.measured_points = all.size();
  if (!all.empty()) {
    double sum2 = 0.0;
    for (const double d : all) sum2 += d * d;
    q.rmse_m = std::sqrt(sum2 / static_cast<double>(all.size()));
    q.ghosting = static_cast<double>(ghosts) / static_cast<double>(all.size());
    const std::size_t k95 = std::min(all.size() - 1, static_cast<std::size_t>(std::ceil(0.95 * all.size())) - 1);
    std::nth_element(all.begin(), all.begin() + static_cast<long>(k95), all.end());
    q.p95_m = all[k95];
  }
  if (wall > 0) q.coverage = static_cast<double>(covered) / static_cast<double>(wall);
  if (!corrections.empty()) {
    std::sort(corrections.begin(), corrections.end());
    q.correction_median_m = corrections[corrections.size() / 2];
    q.correction_max_m = corrections.back();
  }
  std::vector<LocalMapTile> worst;
  for (std::size_t c = 0; c < results.size(); ++c) {
    const TileResult& r = results[c];
    LocalMapTile t;
    t.centre = tiles.centres[c];
    t.chainage_from_m = tiles.from_m[c];
    t.chainage_to_m = tiles.to_m[c];
    t.measured_points = r.distances.size();
    t.ghost_points = tile_ghosts[c];
    t.wall_samples = r.wall;
    t.covered_samples = r.covered;
    t.correction_m = r.correction_m;
    t.aligned = r.aligned;
    if (!all.empty())
      t.share += static_cast<double>(tile_ghosts[c]) / static_cast<double>(all.size());
    if (wall > 0) t.share += static_cast<double>(r.wall - r.covered) / static_cast<double>(wall);
    if (t.share > 0.0) worst.push_back(t);
  }
  const std::size_t keep = std::min(local.worst_tiles, worst.size());
  std::partial_sort(worst.begin(), worst.begin() + static_cast<long>(keep), worst.end(),
                    [](const LocalMapTile& a, const LocalMapTile& b) {
                      return std::tie(b.share, a.chainage_from_m) <
                             std::tie(a.share, b.chainage_from_m);
                    });
  worst.resize(keep);
  q.worst = std::move(worst);
  return q;
}

}  // namespace pipeslam
