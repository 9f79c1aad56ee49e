#include "geometry/ray_caster.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace pipeslam {

struct RayCaster::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
};

namespace {

void FillRay(RTCRayHit& rh, const Eigen::Vector3f& o, const Eigen::Vector3f& d, float tmax) {
  rh.ray.org_x = o.x();
  rh.ray.org_y = o.y();
  rh.ray.org_z = o.z();
  rh.ray.dir_x = d.x();
  rh.ray.dir_y = d.y();
  rh.ray.dir_z = d.z();
  rh.ray.tnear = 0.0f;
  rh.ray.tfar = tmax;
  rh.ray.time = 0.0f;
  rh.ray.mask = 0xFFFFFFFF;
  rh.ray.id = 0;
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
}

}  // namespace

RayCaster::RayCaster(const TriangleMesh& mesh) : impl_(std::make_unique<Impl>()) {
  if (mesh.triangles.empty()) throw std::invalid_argument("RayCaster: empty mesh");
  Eigen::Vector3d lo = mesh.vertices.front(), hi = lo;
  for (const auto& v : mesh.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  impl_->offset = 0.5 * (lo + hi);
  impl_->device = rtcNewDevice("threads=1");
  if (impl_->device == nullptr) throw std::runtime_error("Embree: cannot create device");
  impl_->scene = rtcNewScene(impl_->device);
  rtcSetSceneBuildQuality(impl_->scene, RTC_BUILD_QUALITY_HIGH);
  RTCGeometry geom = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(
      geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), mesh.vertices.size()));
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Eigen::Vector3d v = mesh.vertices[i] - impl_->offset;
    vb[3 * i] = static_cast<float>(v.x());
    vb[3 * i + 1] = static_cast<float>(v.y());
    vb[3 * i + 2] = static_cast<float>(v.z());
  }
  auto* ib = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0,
                                                            RTC_FORMAT_UINT3, 3 * sizeof(unsigned),
                                                            mesh.triangles.size()));
  for (std::size_t i = 0; i < mesh.triangles.size(); ++i) {
    for (int k = 0; k < 3; ++k) ib[3 * i + k] = static_cast<unsigned>(mesh.triangles[i][k]);
  }
  rtcCommitGeometry(geom);
  rtcAttachGeometry(impl_->scene, geom);
  rtcReleaseGeometry(geom);
  rtcCommitScene(impl_->scene);
  if (rtcGetDeviceError(impl_->device) != RTC_ERROR_NONE) {
    throw std::runtime_error("Embree: scene build failed");
  }
}

RayCaster::~RayCaster() {
  if (impl_->scene) rtcReleaseScene(impl_->scene);
  if (impl_->device) rtcReleaseDevice(impl_->device);
}

std::optional<double> RayCaster::Cast(const Ray& ray) const {
  const auto hit = CastHit(ray);
  if (!hit) return std::nullopt;
  return hit->distance_m;
}

std::optional<RayCaster::Hit> RayCaster::CastHit(const Ray& ray) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rh;
  FillRay(rh, (ray.origin - impl_->offset).cast<float>(), ray.direction.cast<float>(),
          static_cast<float>(ray.max_range_m));
  rtcIntersect1(impl_->scene, &context, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return std::nullopt;
  return Hit{static_cast<double>(rh.ray.tfar), static_cast<int>(rh.hit.primID)};
}

namespace {

// Traces n rays in chunks on the stack (a whole batch of Embree rays on the heap was fresh
// memory, and its page faults, on every sweep): fill(i, ray) sets up ray i, and ranges[i] gets
// its hit distance, negative where it hit nothing.
template <typename Range, typename Fill>
void TraceInChunks(RTCScene scene, RTCIntersectContext& context, std::size_t n, const Fill& fill,
                   std::vector<Range>& ranges) {
  ranges.resize(n);
  constexpr std::size_t kChunk = 256;
  RTCRayHit batch[kChunk];
  for (std::size_t start = 0; start < n; start += kChunk) {
    const std::size_t m = std::min(kChunk, n - start);
    for (std::size_t i = 0; i < m; ++i) fill(start + i, batch[i]);
    rtcIntersect1M(scene, &context, batch, static_cast<unsigned>(m), sizeof(RTCRayHit));
    for (std::size_t i = 0; i < m; ++i) {
      ranges[start + i] = batch[i].hit.geomID == RTC_INVALID_GEOMETRY_ID
                              ? Range{-1}
                              : static_cast<Range>(batch[i].ray.tfar);
    }
  }
}

}  // namespace

void RayCaster::CastMany(const std::vector<Ray>& rays, std::vector<double>& ranges) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  const auto fill = [&](std::size_t i, RTCRayHit& rh) {
    FillRay(rh, (rays[i].origin - impl_->offset).cast<float>(), rays[i].direction.cast<float>(),
            static_cast<float>(rays[i].max_range_m));
  };
  TraceInChunks(impl_->scene, context, rays.size(), fill, ranges);
}

void RayCaster::CastFan(const Eigen::Vector3d& origin,
                        const std::vector<Eigen::Vector3f>& directions, float max_range_m,
                        std::vector<float>& ranges) const {
  const Eigen::Vector3f o = (origin - impl_->offset).cast<float>();
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  const auto fill = [&](std::size_t i, RTCRayHit& rh) {
    FillRay(rh, o, directions[i], max_range_m);
  };
  TraceInChunks(impl_->scene, context, directions.size(), fill, ranges);
}

bool RayCaster::Blocked(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const {
  const Eigen::Vector3d d = b - a;
  const double length = d.norm();
  if (length < 1e-9) return false;
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRay ray;
  const Eigen::Vector3f o = (a - impl_->offset).cast<float>();
  const Eigen::Vector3f dir = (d / length).cast<float>();
  ray.org_x = o.x(); ray.org_y = o.y(); ray.org_z = o.z();
  ray.dir_x = dir.x(); ray.dir_y = dir.y(); ray.dir_z = dir.z();
  ray.tnear = 0.0f;
  ray.tfar = static_cast<float>(length);
  ray.time = 0.0f;
  ray.mask = 0xFFFFFFFF;
  ray.id = 0;
  ray.flags = 0;
  rtcOccluded1(impl_->scene, &context, &ray);
  return ray.tfar < 0.0f;  // Embree sets tfar to -inf on occlusion
}

}  // namespace pipeslam
