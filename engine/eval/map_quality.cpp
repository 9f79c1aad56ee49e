#include "eval/map_quality.h"

#include <embree3/rtcore.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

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
    if (d2 < q->best2) {
      q->best2 = d2;
      args->query->radius = static_cast<float>(std::sqrt(d2));
      return true;  // the search radius shrank
    }
    return false;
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
  RTCPointQuery query;
  query.x = static_cast<float>(q.p.x());
  query.y = static_cast<float>(q.p.y());
  query.z = static_cast<float>(q.p.z());
  query.time = 0.0f;
  query.radius = std::numeric_limits<float>::infinity();
  RTCPointQueryContext context;
  rtcInitPointQueryContext(&context);
  rtcPointQuery(impl_->scene, &query, &context, &Impl::Callback, &q);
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
  std::vector<double> d;
  d.reserve(map_points.size());
  double sum = 0.0, sum2 = 0.0;
  std::size_t ghosts = 0;
  for (const auto& p : map_points) {
    const double e = truth.Distance(p.cast<double>());
    d.push_back(e);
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
    pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
    const Eigen::Vector3d shift = map_points.front().cast<double>();
    for (const auto& p : map_points) {
      const Eigen::Vector3f s = (p.cast<double>() - shift).cast<float>();
      cloud->push_back(pcl::PointXYZ(s.x(), s.y(), s.z()));
    }
    pcl::KdTreeFLANN<pcl::PointXYZ> tree;
    tree.setInputCloud(cloud);
    std::vector<int> index(1);
    std::vector<float> dist2(1);
    const float r2 = static_cast<float>(settings.coverage_radius_m * settings.coverage_radius_m);
    std::size_t covered = 0;
    for (const auto& w : wall_samples) {
      const Eigen::Vector3f s = (w - shift).cast<float>();
      if (tree.nearestKSearch(pcl::PointXYZ(s.x(), s.y(), s.z()), 1, index, dist2) > 0 &&
          dist2[0] <= r2) {
        ++covered;
      }
    }
    q.coverage = static_cast<double>(covered) / wall_samples.size();
  }
  return q;
}

}  // namespace pipeslam
