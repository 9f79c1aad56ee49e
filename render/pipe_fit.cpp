#include "pipe_fit.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <unordered_map>

namespace pipeslam {

SceneRouteSample RouteAt(const std::vector<SceneRouteSample>& route, double s) {
  if (route.empty()) throw std::runtime_error("the interior view needs the route (none in this scene)");
  if (s <= route.front().s_m) return route.front();
  if (s >= route.back().s_m) return route.back();
  const auto it = std::lower_bound(route.begin(), route.end(), s,
                                   [](const SceneRouteSample& a, double v) { return a.s_m < v; });
  const SceneRouteSample& b = *it;
  const SceneRouteSample& a = *(it - 1);
  const double u = (s - a.s_m) / std::max(1e-9, b.s_m - a.s_m);
  SceneRouteSample r;
  r.s_m = s;
  r.center = a.center + u * (b.center - a.center);
  r.tangent = (a.tangent + u * (b.tangent - a.tangent)).normalized();
  r.up = (a.up + u * (b.up - a.up)).normalized();
  r.radius_m = a.radius_m + u * (b.radius_m - a.radius_m);
  return r;
}

Eigen::Vector3d TrajectoryOffsetAt(const RunScene& scene, double s) {
  if (scene.map_trajectory < 0) return Eigen::Vector3d::Zero();
  const SceneTrajectory& t = scene.trajectories[static_cast<std::size_t>(scene.map_trajectory)];
  if (t.chainage_m.empty() || t.truth_p.size() != t.world_p.size() || t.chainage_m.size() != t.world_p.size()) {
    return Eigen::Vector3d::Zero();
  }
  std::size_t best = 0;
  for (std::size_t i = 1; i < t.chainage_m.size(); ++i) {
    if (std::abs(t.chainage_m[i] - s) < std::abs(t.chainage_m[best] - s)) best = i;
  }
  return t.world_p[best] - t.truth_p[best];
}

SectionFrame SectionFrameAt(const RunScene& scene, double s, const Eigen::Vector3d& offset) {
  const SceneRouteSample r = RouteAt(scene.route, s);
  const Eigen::Vector3d t = r.tangent.normalized();
  Eigen::Vector3d u = r.up - r.up.dot(t) * t;
  if (u.norm() < 1e-6) u = t.unitOrthogonal();
  u.normalize();
  return {r.center + offset, u, t.cross(u)};
}

namespace {

// The route every 0.5 m over a stretch (the scene's own samples may be far apart on a long
// route), each shifted into the map's frame, and a point's place against it.
class RouteLocator {
 public:
  RouteLocator(const RunScene& scene, const std::function<Eigen::Vector3d(double)>& offset_at,
               double s_lo, double s_hi)
      : scene_(scene), offset_at_(offset_at) {
    const double first = std::max(0.0, s_lo - 1.0), last = std::min(scene.route.back().s_m, s_hi + 1.0);
    for (double s = first; s <= last; s += 0.5) {
      samples_.push_back(RouteAt(scene.route, s));
      samples_.back().center += offset_at(s);
    }
  }
  bool Empty() const { return samples_.empty(); }

  // The point's chainage (its nearest sample's, moved along the tangent) and its place in the
  // section there (up, right) about the offset route.
  std::pair<double, Eigen::Vector2d> Locate(const Eigen::Vector3d& p) const {
    const SceneRouteSample* best = &samples_.front();
    double best_d = std::numeric_limits<double>::infinity();
    for (const SceneRouteSample& r : samples_) {
      const double d = (p - r.center).squaredNorm();
      if (d < best_d) best_d = d, best = &r;
    }
    const double s = std::clamp(best->s_m + (p - best->center).dot(best->tangent), 0.0, scene_.route.back().s_m);
    const SectionFrame f = SectionFrameAt(scene_, s, offset_at_(s));
    const Eigen::Vector3d d = p - f.center;
    return {s, Eigen::Vector2d(d.dot(f.up), d.dot(f.right))};
  }

 private:
  const RunScene& scene_;
  std::function<Eigen::Vector3d(double)> offset_at_;
  std::vector<SceneRouteSample> samples_;
};

std::vector<PipeSection> SectionsOf(const RunScene& scene, const std::vector<std::uint32_t>& candidates,
                                    const std::function<Eigen::Vector3d(double)>& offset_at,
                                    double s_lo, double s_hi, std::map<long, SectionFit>* fits) {
  std::vector<PipeSection> out(scene.map_points.size());
  const RouteLocator route(scene, offset_at, s_lo, s_hi);
  if (route.Empty()) return out;
  constexpr double kBin = kSectionBinM;
  struct Member {
    std::size_t point;
    Eigen::Vector2d section;
  };
  std::map<long, std::vector<Member>> bins;
  for (const std::uint32_t i : candidates) {
    const auto [s, xy] = route.Locate(scene.map_points[i].cast<double>());
    if (s < s_lo || s > s_hi) continue;
    out[i].s_m = s;
    const double angle = std::atan2(xy.y(), xy.x());
    out[i].angle_rad = angle < 0.0 ? angle + 2.0 * M_PI : angle;
    bins[static_cast<long>(std::floor(s / kBin))].push_back({i, xy});
  }
  for (const auto& [bin, members] : bins) {
    if (members.size() < 40) continue;
    std::vector<Eigen::Vector2d> xy(members.size());
    for (std::size_t k = 0; k < members.size(); ++k) xy[k] = members[k].section;
    std::vector<char> use(members.size(), 1);
    Eigen::Vector2d centre = Eigen::Vector2d::Zero();
    double radius = 0.0;
    bool fitted = false;
    for (int pass = 0; pass < 2; ++pass) {
      Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
      Eigen::Vector3d b = Eigen::Vector3d::Zero();
      int sectors = 0, n = 0;
      for (std::size_t k = 0; k < xy.size(); ++k) {
        if (!use[k]) continue;
        const Eigen::Vector3d row(xy[k].x(), xy[k].y(), 1.0);
        a += row * row.transpose();
        b -= row * xy[k].squaredNorm();
        sectors |= 1 << std::clamp(static_cast<int>((std::atan2(xy[k].y(), xy[k].x()) + M_PI) / (M_PI / 4.0)), 0, 7);
        ++n;
      }
      int covered = 0;
      for (int k = 0; k < 8; ++k) covered += (sectors >> k) & 1;
      if (n < 40 || covered < 5) break;
      const Eigen::Vector3d x = a.ldlt().solve(b);
      centre = {-0.5 * x(0), -0.5 * x(1)};
      const double r2 = centre.squaredNorm() - x(2);
      if (!(r2 > 0.0)) break;
      radius = std::sqrt(r2);
      fitted = true;
      if (pass == 1) break;
      std::vector<double> residual;
      for (std::size_t k = 0; k < xy.size(); ++k) residual.push_back(std::abs((xy[k] - centre).norm() - radius));
      std::vector<double> sorted = residual;
      std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
      const double cut = std::max(0.02, 3.0 * 1.4826 * sorted[sorted.size() / 2]);
      for (std::size_t k = 0; k < xy.size(); ++k) use[k] = residual[k] <= cut;
    }
    if (!fitted) continue;
    if (fits) (*fits)[bin] = {centre, radius};
    for (std::size_t k = 0; k < members.size(); ++k) {
      out[members[k].point].deviation_m = static_cast<float>((xy[k] - centre).norm() - radius);
    }
  }
  return out;
}

}  // namespace

std::vector<PipeSection> PipeSections(const RunScene& scene, const std::vector<char>& keep,
                                      const std::function<Eigen::Vector3d(double)>& offset_at,
                                      double s_lo, double s_hi, std::map<long, SectionFit>* fits) {
  std::vector<std::uint32_t> candidates;
  for (std::size_t i = 0; i < scene.map_points.size(); ++i) {
    if (keep[i]) candidates.push_back(static_cast<std::uint32_t>(i));
  }
  return SectionsOf(scene, candidates, offset_at, s_lo, s_hi, fits);
}


void MeasureTilesAgainstThePipe(const RunScene& scene, std::vector<SceneMesh>& tiles) {
  for (SceneMesh& tile : tiles) {
    tile.deviation_m.assign(tile.vertices.size(), std::numeric_limits<float>::quiet_NaN());
  }
  if (scene.route.empty() || scene.map_points.empty()) return;
  const double length = scene.route.back().s_m;
  if (RouteAt(scene.route, 0.5 * length).radius_m <= 0.0) return;  // a room: no bore to fit
  // The route every 0.5 m in the map's frame, for each tile's stretch of it.
  std::vector<double> sample_s;
  std::vector<Eigen::Vector3d> offsets, centres;
  double radius = 0.0;
  for (double s = 0.0; s <= length; s += 0.5) {
    const SceneRouteSample r = RouteAt(scene.route, s);
    sample_s.push_back(s);
    offsets.push_back(TrajectoryOffsetAt(scene, s));
    centres.push_back(r.center + offsets.back());
    radius = std::max(radius, r.radius_m);
  }
  const auto offset_at = [&](double s) {
    const std::size_t i = std::min(offsets.size() - 1, static_cast<std::size_t>(std::max(0.0, s / 0.5 + 0.5)));
    return offsets[i];
  };
  // The map's points in 10 m cubes, so that a tile gathers its own without a pass over all.
  constexpr double kCube = 10.0;
  struct KeyHash {
    std::size_t operator()(const std::array<long, 3>& k) const {
      return static_cast<std::size_t>(k[0] * 73856093l ^ k[1] * 19349663l ^ k[2] * 83492791l);
    }
  };
  auto key_of = [&](const Eigen::Vector3d& p) {
    return std::array<long, 3>{static_cast<long>(std::floor(p.x() / kCube)), static_cast<long>(std::floor(p.y() / kCube)),
                               static_cast<long>(std::floor(p.z() / kCube))};
  };
  std::unordered_map<std::array<long, 3>, std::vector<std::uint32_t>, KeyHash> cubes;
  for (std::size_t i = 0; i < scene.map_points.size(); ++i) {
    cubes[key_of(scene.map_points[i].cast<double>())].push_back(static_cast<std::uint32_t>(i));
  }
  const Eigen::Vector3d margin = Eigen::Vector3d::Constant(radius + 0.5);
  for (SceneMesh& tile : tiles) {
    if (tile.vertices.empty()) continue;
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
    for (const Eigen::Vector3f& v : tile.vertices) {
      lo = lo.cwiseMin(v.cast<double>());
      hi = hi.cwiseMax(v.cast<double>());
    }
    lo -= margin;
    hi += margin;
    // The tile's stretch of the route, a couple of metres wider.
    double s_lo = std::numeric_limits<double>::infinity(), s_hi = -s_lo;
    for (std::size_t k = 0; k < centres.size(); ++k) {
      if ((centres[k].array() >= lo.array()).all() && (centres[k].array() <= hi.array()).all()) {
        s_lo = std::min(s_lo, sample_s[k]);
        s_hi = std::max(s_hi, sample_s[k]);
      }
    }
    if (!(s_lo <= s_hi)) continue;  // not on the route (a branch the mission did not drive)
    s_lo = std::max(0.0, s_lo - 2.0);
    s_hi = std::min(length, s_hi + 2.0);
    std::vector<std::uint32_t> candidates;
    const std::array<long, 3> a = key_of(lo), b = key_of(hi);
    for (long x = a[0]; x <= b[0]; ++x) {
      for (long y = a[1]; y <= b[1]; ++y) {
        for (long z = a[2]; z <= b[2]; ++z) {
          const auto it = cubes.find({x, y, z});
          if (it == cubes.end()) continue;
          for (const std::uint32_t i : it->second) {
            const Eigen::Vector3d p = scene.map_points[i].cast<double>();
            if ((p.array() >= lo.array()).all() && (p.array() <= hi.array()).all()) candidates.push_back(i);
          }
        }
      }
    }
    std::map<long, SectionFit> fits;
    SectionsOf(scene, candidates, offset_at, s_lo, s_hi, &fits);
    if (fits.empty()) continue;
    const RouteLocator route(scene, offset_at, s_lo, s_hi);
    for (std::size_t v = 0; v < tile.vertices.size(); ++v) {
      const auto [s, xy] = route.Locate(tile.vertices[v].cast<double>());
      const auto fit = fits.find(static_cast<long>(std::floor(s / kSectionBinM)));
      if (fit == fits.end()) continue;
      const double deviation = (xy - fit->second.centre).norm() - fit->second.radius_m;
      if (std::abs(deviation) <= kWallDeviationLimitM) tile.deviation_m[v] = static_cast<float>(deviation);
    }
  }
}

std::array<std::uint8_t, 3> DeviationColour(double deviation_m) {
  if (!std::isfinite(deviation_m)) return {140, 140, 140};
  // Hue from blue (2/3) at -range to red (0) at +range, full saturation and value: the pictures'
  // vtkLookupTable (DeviationLut in views.cpp) with the same hue range.
  const double u = std::clamp((deviation_m + kDeviationColourRangeM) / (2.0 * kDeviationColourRangeM), 0.0, 1.0);
  const double hue = (2.0 / 3.0) * (1.0 - u) * 6.0;  // in sixths of the circle
  const int sector = std::min(5, static_cast<int>(hue));
  const double f = hue - sector;
  double r = 0, g = 0, b = 0;
  switch (sector) {
    case 0: r = 1; g = f; break;
    case 1: r = 1 - f; g = 1; break;
    case 2: g = 1; b = f; break;
    case 3: g = 1 - f; b = 1; break;
    default: r = f; b = 1; break;
  }
  return {static_cast<std::uint8_t>(std::lround(255 * r)), static_cast<std::uint8_t>(std::lround(255 * g)),
          static_cast<std::uint8_t>(std::lround(255 * b))};
}

}  // namespace pipeslam
