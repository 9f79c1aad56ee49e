#include "geometry/route_path.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "world/network_validation.h"

namespace pipeslam {
namespace {

struct Corner {
  Eigen::Vector3d p;
  double fillet_radius_m = 0.0;  // 0: pass straight through
};

Eigen::Vector3d UpOf(const Eigen::Vector3d& t) {
  Eigen::Vector3d u = Eigen::Vector3d::UnitZ() - t.z() * t;
  return u.normalized();
}

PathPoint MakePoint(double s, const Eigen::Vector3d& c, const Eigen::Vector3d& t, double radius,
                    bool in_turn) {
  PathPoint p;
  p.s_m = s;
  p.center = c;
  p.tangent = t.normalized();
  p.up = UpOf(p.tangent);
  p.left = p.up.cross(p.tangent);
  p.radius_m = radius;
  p.in_turn = in_turn;
  return p;
}

std::vector<PathPoint> SampleCorners(const std::vector<Corner>& corners, double radius) {
  std::vector<PathPoint> out;
  double s = 0.0;
  Eigen::Vector3d last = corners.front().p;
  const Eigen::Vector3d first_dir = (corners[1].p - corners[0].p).normalized();
  out.push_back(MakePoint(0.0, last, first_dir, radius, false));
  for (std::size_t k = 1; k + 1 < corners.size(); ++k) {
    const Eigen::Vector3d a = (corners[k].p - corners[k - 1].p).normalized();
    const Eigen::Vector3d b = (corners[k + 1].p - corners[k].p).normalized();
    const double phi = std::acos(std::clamp(a.dot(b), -1.0, 1.0));
    const double R = corners[k].fillet_radius_m;
    if (R <= 0.0 || phi < 1e-4) continue;
    const double tangent = R * std::tan(0.5 * phi);
    const Eigen::Vector3d start = corners[k].p - tangent * a;
    const Eigen::Vector3d centre = start + R * (b - a.dot(b) * a).normalized();
    const Eigen::Vector3d axis = a.cross(b).normalized();
    s += (start - last).norm();
    out.push_back(MakePoint(s, start, a, radius, false));
    out.back().in_turn = true;
    const int steps = std::max(2, static_cast<int>(std::ceil(phi / (1.0 * M_PI / 180.0))));
    for (int j = 1; j <= steps; ++j) {
      const Eigen::AngleAxisd rot(phi * j / steps, axis);
      s += R * phi / steps;
      out.push_back(MakePoint(s, centre + rot * (start - centre), rot * a, radius, j < steps));
    }
    last = out.back().center;
  }
  s += (corners.back().p - last).norm();
  out.push_back(MakePoint(s, corners.back().p,
                          (corners.back().p - corners[corners.size() - 2].p).normalized(), radius,
                          false));
  return out;
}

}  // namespace

Pose3 PoseOnFloor(const FloorContact& f, double axle_height_m) {
  Pose3 p;
  p.world_p_body = f.point + axle_height_m * f.normal;
  Eigen::Matrix3d r;
  r.col(0) = f.forward;
  r.col(1) = f.normal.cross(f.forward);
  r.col(2) = f.normal;
  p.world_q_body = Eigen::Quaterniond(r);
  return p;
}

RoutePath RoutePath::FromWorld(const World& world) {
  const Route& route = world.MissionRoute();
  std::vector<Corner> corners;
  double radius = 0.0;
  if (world.kind == World::Kind::kPipes) {
    const PipeNetwork& net = world.network;
    for (std::size_t k = 0; k < route.via_nodes.size(); ++k) {
      const NetworkNode& node = net.nodes[route.via_nodes[k]];
      Corner c{node.world_p, 0.0};
      if (node.type == NodeType::kBend) c.fillet_radius_m = node.bend_radius_m;
      corners.push_back(c);
    }
    const NodeBranches b = BranchesAt(net, route.via_nodes[0]);
    const double pipe_radius = 0.5 * net.pipes[b.pipes[0]].inner_diameter_m;
    radius = world.floor_below_axis_m > 0.0 ? world.floor_below_axis_m : pipe_radius;
    // A turn inside a junction: a tight fillet that stays inside the junction's mitred region.
    for (std::size_t k = 1; k + 1 < corners.size(); ++k) {
      const NetworkNode& node = net.nodes[route.via_nodes[k]];
      if (node.type != NodeType::kTee && node.type != NodeType::kFourWay) continue;
      corners[k].fillet_radius_m = 0.8 * pipe_radius;
    }
  } else {
    for (const auto& w : route.waypoints) corners.push_back({w, route.corner_radius_m});
    corners.front().fillet_radius_m = corners.back().fillet_radius_m = 0.0;
    for (std::size_t k = 1; k + 1 < corners.size(); ++k) {
      // Shrink a fillet that would not fit between its neighbours.
      const double in = (corners[k].p - corners[k - 1].p).norm();
      const double out = (corners[k + 1].p - corners[k].p).norm();
      const Eigen::Vector3d a = (corners[k].p - corners[k - 1].p).normalized();
      const Eigen::Vector3d b = (corners[k + 1].p - corners[k].p).normalized();
      const double half = 0.5 * std::acos(std::clamp(a.dot(b), -1.0, 1.0));
      const double fit = 0.45 * std::min(in, out) / std::max(std::tan(half), 1e-6);
      corners[k].fillet_radius_m = std::min(corners[k].fillet_radius_m, fit);
    }
  }
  RoutePath path;
  path.samples_ = SampleCorners(corners, radius);
  path.Finish();
  return path;
}

void RoutePath::Finish() {
  for (std::size_t i = 0; i + 1 < samples_.size(); ++i) {
    PathPoint& a = samples_[i];
    const PathPoint& b = samples_[i + 1];
    const double ds = b.s_m - a.s_m;
    const Eigen::Vector3d floor_a = a.center - a.radius_m * a.up;
    const Eigen::Vector3d floor_b = b.center - b.radius_m * b.up;
    const double floor_ds = (floor_b - floor_a).norm();
    a.floor_scale = ds > 1e-12 ? floor_ds / ds : 1.0;
    const double turn = std::atan2(a.tangent.cross(b.tangent).dot(a.up), a.tangent.dot(b.tangent));
    a.kappa_g = floor_ds > 1e-12 ? turn / floor_ds : 0.0;
  }
  samples_.back().floor_scale = samples_[samples_.size() - 2].floor_scale;
}

std::size_t RoutePath::Interval(double s_m) const {
  const std::size_t last = samples_.size() - 2;
  std::size_t i = std::min(hint_.load(std::memory_order_relaxed), last);
  if (samples_[i].s_m <= s_m && s_m <= samples_[i + 1].s_m) return i;
  if (i + 1 <= last && samples_[i + 1].s_m <= s_m && s_m <= samples_[i + 2].s_m) {
    hint_.store(i + 1, std::memory_order_relaxed);
    return i + 1;
  }
  const auto it = std::upper_bound(samples_.begin(), samples_.end(), s_m,
                                   [](double v, const PathPoint& p) { return v < p.s_m; });
  i = it == samples_.begin() ? 0 : static_cast<std::size_t>(it - samples_.begin()) - 1;
  i = std::min(i, last);
  hint_.store(i, std::memory_order_relaxed);
  return i;
}

PathPoint RoutePath::At(double s_m) const {
  s_m = std::clamp(s_m, 0.0, Length());
  const std::size_t i = Interval(s_m);
  const PathPoint& a = samples_[i];
  const PathPoint& b = samples_[i + 1];
  const double span = b.s_m - a.s_m;
  const double w = span > 1e-12 ? (s_m - a.s_m) / span : 0.0;
  PathPoint p = a;
  p.s_m = s_m;
  p.center = a.center + w * (b.center - a.center);
  p.tangent = ((1.0 - w) * a.tangent + w * b.tangent).normalized();
  p.up = UpOf(p.tangent);
  p.left = p.up.cross(p.tangent);
  return p;
}

FloorContact RoutePath::Floor(double s_m, double lateral_m) const {
  const PathPoint p = At(s_m);
  FloorContact f;
  f.forward = p.tangent;
  if (p.radius_m == 0.0) {
    f.point = p.center + lateral_m * p.left;
    f.normal = p.up;
    f.lateral = p.left;
    return f;
  }
  const double a = lateral_m / p.radius_m;
  const Eigen::Vector3d radial = -std::cos(a) * p.up + std::sin(a) * p.left;
  f.point = p.center + p.radius_m * radial;
  f.normal = -radial;
  f.lateral = std::sin(a) * p.up + std::cos(a) * p.left;
  return f;
}

double RoutePath::Project(const Eigen::Vector3d& world_p, double s_hint, double window_m) const {
  const double lo = std::max(0.0, s_hint - window_m);
  const double hi = std::min(Length(), s_hint + window_m);
  std::size_t i = Interval(lo);
  double best_s = s_hint;
  double best_d = std::numeric_limits<double>::infinity();
  for (; i + 1 < samples_.size() && samples_[i].s_m <= hi; ++i) {
    const PathPoint& a = samples_[i];
    const PathPoint& b = samples_[i + 1];
    const Eigen::Vector3d fa = a.center - a.radius_m * a.up;
    const Eigen::Vector3d fb = b.center - b.radius_m * b.up;
    const Eigen::Vector3d ab = fb - fa;
    const double len2 = ab.squaredNorm();
    const double w = len2 > 0.0 ? std::clamp((world_p - fa).dot(ab) / len2, 0.0, 1.0) : 0.0;
    const double d = (fa + w * ab - world_p).squaredNorm();
    if (d < best_d) {
      best_d = d;
      best_s = a.s_m + w * (b.s_m - a.s_m);
    }
  }
  return std::clamp(best_s, lo, hi);
}

}  // namespace pipeslam
