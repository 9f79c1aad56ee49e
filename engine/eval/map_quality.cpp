#include "eval/map_quality.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "core/parallel_for.h"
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
  };

  static bool Callback(RTCPointQueryFunctionArguments* args) {
    auto* q = static_cast<Query*>(args->userPtr);
    const Eigen::Vector3i& t = q->self->triangles[args->primID];
    const auto& v = q->self->vertices;
    const double d2 = (ClosestOnTriangle(q->p, v[t[0]], v[t[1]], v[t[2]]) - q->p).squaredNorm();
    if (d2 >= q->best2) return false;
    q->best2 = d2;
    const float d = static_cast<float>(std::sqrt(d2));
    if (d >= args->query->radius) return false;  // beyond the sphere: only an upper bound
    args->query->radius = d;
    return true;  // the search radius shrank
  }
};

SurfaceDistance::SurfaceDistance(const SurfaceMesh& mesh) : impl_(std::make_unique<Impl>()) {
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
  Impl::Query q{impl_.get(), p - impl_->offset};
  // Embree visits every BVH node that overlaps the search sphere, in no particular order, so an
  // unbounded query from a point far off the surface tests many triangles before the radius
  // shrinks. Start small and widen: a distance found within the radius is the nearest.
  float radius = 0.25f;
  for (;;) {
    RTCPointQuery query;
    query.x = static_cast<float>(q.p.x());
    query.y = static_cast<float>(q.p.y());
    query.z = static_cast<float>(q.p.z());
    query.time = 0.0f;
    query.radius = radius;
    RTCPointQueryContext context;
    rtcInitPointQueryContext(&context);
    rtcPointQuery(impl_->scene, &query, &context, &Impl::Callback, &q);
    const double r = radius;
    if (q.best2 <= r * r || !std::isfinite(radius)) break;
    // A triangle met beyond the radius still bounds the answer from above.
    radius = q.best2 < std::numeric_limits<double>::max() ? static_cast<float>(std::sqrt(q.best2)) * 1.0001f
                                                           : radius * 4.0f;
    if (radius > 1e6f) radius = std::numeric_limits<float>::infinity();
  }
  return std::sqrt(q.best2);
}

MapQuality EvaluateMap(const std::vector<Eigen::Vector3f>& map_points, const SurfaceDistance& truth,
                       const std::vector<Eigen::Vector3d>& wall_samples,
                       const MapQualitySettings& settings) {
  MapQuality q;
  q.points = map_points.size();
  q.wall_samples = wall_samples.size();
  q.ghost_threshold_m = 3.0 * settings.lidar_sigma_m + settings.ghost_margin_m;
  if (map_points.empty()) return q;
  // Point queries on a committed Embree scene may run concurrently: split the points.
  std::vector<double> d(map_points.size());
  const unsigned threads = std::max(1u, std::min(settings.threads, static_cast<unsigned>(d.size() / 10000 + 1)));
  ParallelFor(threads, [&](unsigned t) {
    for (std::size_t i = t; i < d.size(); i += threads) d[i] = truth.Distance(map_points[i].cast<double>());
  });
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
  if (!wall_samples.empty()) {
    // Map points are near the origin's kilometres: search in a frame shifted to their centre.
    const Eigen::Vector3d shift = map_points.front().cast<double>();
    std::vector<Eigen::Vector3f> local;
    local.reserve(map_points.size());
    for (const auto& p : map_points) local.push_back((p.cast<double>() - shift).cast<float>());
    const KdTree3f tree(local);
    const auto radius = static_cast<float>(settings.coverage_radius_m);
    std::size_t covered = 0;
    for (const auto& w : wall_samples) covered += tree.AnyWithin((w - shift).cast<float>(), radius);
    q.coverage = static_cast<double>(covered) / wall_samples.size();
  }
  return q;
}

}  // namespace pipeslam
