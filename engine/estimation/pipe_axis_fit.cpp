#include "estimation/pipe_axis_fit.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <vector>

namespace pipeslam {
namespace {

// Two unit vectors completing a to an orthonormal basis.
void Basis(const Eigen::Vector3d& a, Eigen::Vector3d* e1, Eigen::Vector3d* e2) {
  const Eigen::Vector3d helper = std::abs(a.z()) < 0.9 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitY();
  *e1 = a.cross(helper).normalized();
  *e2 = a.cross(*e1);
}

struct WallPoint {
  Eigen::Vector3d p;     // body frame
  Eigen::Vector3d beam;  // the unit beam it came along (the beam table's)
};

struct CylinderFit {
  Eigen::Vector3d a, c;
  double radius = 0.0, rms = 0.0, share = 0.0;
  Eigen::Matrix<double, 5, 5> H = Eigen::Matrix<double, 5, 5>::Zero();
};

// Robust Gauss-Newton on (axis tilt about e1 and e2, axis point across the axis, radius):
// r_i = |(p_i - c) - ((p_i - c) . a) a| - radius - b_i, Huber weights. Returns false if it
// diverged. b_i is the distance's bias from the range noise: a point moved by e along its beam
// u is, to second order, off the axis by
//   R + e (n . u) + e^2 (|u_perp|^2 - (n . u)^2) / (2 R)
// (n the wall's normal, u_perp u across the axis), so on a curved wall the noise pushes the
// points outward by sigma^2 (|u_perp|^2 - (n . u)^2) / (2 R) on average, more where the beam
// meets the wall obliquely across the pipe. That accounts for a sixth of the 0.7 mrad tilt in
// pitch that either half of a sweep shows (pipe_axis_fit.h); the rest is not modelled.
bool FitCylinder(const std::vector<WallPoint>& points, const PipeAxisFitSettings& settings,
                 CylinderFit* fit) {
  const double var = settings.range_sigma_m * settings.range_sigma_m;
  Eigen::Vector3d& a = fit->a;
  Eigen::Vector3d& c = fit->c;
  double& radius = fit->radius;
  Eigen::Matrix<double, 5, 5>& H = fit->H;
  Eigen::Vector3d e1, e2;
  int inliers = 0;
  for (int it = 0; it < settings.iterations; ++it) {
    Basis(a, &e1, &e2);
    H.setZero();
    Eigen::Matrix<double, 5, 1> g = Eigen::Matrix<double, 5, 1>::Zero();
    double sum_sq = 0.0;
    inliers = 0;
    for (const auto& [p, u] : points) {
      const Eigen::Vector3d q = p - c;
      const double along = q.dot(a);
      const Eigen::Vector3d w = q - along * a;
      const double dist = w.norm();
      if (dist < 1e-9) continue;
      const Eigen::Vector3d wn = w / dist;
      const double u_n = u.dot(wn);
      const double u_perp_sq = 1.0 - u.dot(a) * u.dot(a);
      const double r = dist - radius - var * (u_perp_sq - u_n * u_n) / (2.0 * radius);
      Eigen::Matrix<double, 5, 1> J;
      J << -along * wn.dot(e1), -along * wn.dot(e2), -wn.dot(e1), -wn.dot(e2), -1.0;
      const double abs_r = std::abs(r);
      const double weight = abs_r <= settings.huber_m ? 1.0 : settings.huber_m / abs_r;
      H += weight * J * J.transpose();
      g += weight * J * r;
      if (abs_r <= 3.0 * settings.huber_m) {
        sum_sq += r * r;
        ++inliers;
      }
    }
    fit->rms = inliers > 0 ? std::sqrt(sum_sq / inliers) : 1e9;
    const Eigen::Matrix<double, 5, 1> step = -H.ldlt().solve(g);
    if (!step.allFinite()) return false;
    a = (a + step[0] * e1 + step[1] * e2).normalized();
    c += step[2] * e1 + step[3] * e2;
    radius += step[4];
    if (step.head<4>().norm() < 1e-9) break;
  }
  if (a.x() < 0.0) a = -a;
  c -= c.dot(a) * a;  // the axis point nearest the body origin
  fit->share = points.empty() ? 0.0 : static_cast<double>(inliers) / points.size();
  return true;
}

}  // namespace

PipeAxisFitResult FitPipeAxis(const LidarScan& scan, const LidarBeamTable& beams,
                              const RobotCalibration& robot, const PipeAxisFitSettings& settings,
                              PipeAxisPart part) {
  PipeAxisFitResult result;
  if (scan.range_2mm.size() != static_cast<std::size_t>(scan.channels) * scan.columns) {
    result.refused = "sweep of " + std::to_string(scan.range_2mm.size()) + " ranges is not " +
                     std::to_string(scan.channels) + " x " + std::to_string(scan.columns);
    return result;
  }
  std::vector<WallPoint> points;
  points.reserve(static_cast<std::size_t>(scan.channels) * scan.columns / settings.column_step + 1);
  for (int ch = 0; ch < scan.channels; ++ch) {
    for (int c = 0; c < scan.columns; c += settings.column_step) {
      const std::uint16_t raw = scan.range_2mm[static_cast<std::size_t>(ch) * scan.columns + c];
      if (raw == 0) continue;
      const double range = 0.002 * raw;
      if (range > settings.max_range_m) continue;
      const Eigen::Vector3d p = robot.body_p_lidar + range * beams.At(ch, c);
      if ((part == PipeAxisPart::kAhead && p.x() < 0.0) ||
          (part == PipeAxisPart::kBehind && p.x() >= 0.0)) {
        continue;
      }
      points.push_back({p, beams.At(ch, c)});
    }
  }
  if (static_cast<int>(points.size()) < settings.min_points) {
    result.refused = "too few wall points (" + std::to_string(points.size()) + ")";
    return result;
  }
  // Start: the axis along the body's x; its point and the radius from an algebraic circle fit
  // of the points seen along that axis (Kasa: x^2 + y^2 + D x + E y + F = 0).
  CylinderFit fit;
  fit.a = Eigen::Vector3d::UnitX();
  Eigen::Vector3d e1, e2;
  Basis(fit.a, &e1, &e2);
  Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (const WallPoint& w : points) {
    const double u = w.p.dot(e1), v = w.p.dot(e2);
    const Eigen::Vector3d row(u, v, 1.0);
    M += row * row.transpose();
    b -= row * (u * u + v * v);
  }
  const Eigen::Vector3d def = M.ldlt().solve(b);
  fit.c = -0.5 * (def[0] * e1 + def[1] * e2);
  fit.radius = std::sqrt(std::max(1e-6, 0.25 * (def[0] * def[0] + def[1] * def[1]) - def[2]));
  if (!FitCylinder(points, settings, &fit)) {
    result.refused = "the fit diverged";
    return result;
  }
  const Eigen::Vector3d& a = fit.a;
  const Eigen::Vector3d& c = fit.c;
  const double radius = fit.radius, rms = fit.rms, share = fit.share;
  const Eigen::Matrix<double, 5, 5>& H = fit.H;
  if (!(radius >= settings.min_radius_m && radius <= settings.max_radius_m)) {
    result.refused = "radius " + std::to_string(radius) + " m is not a pipe's";
    return result;
  }
  if (rms > settings.max_rms_m || share < settings.min_inlier_share) {
    result.refused = "not one straight pipe (rms " + std::to_string(rms) + " m, " +
                     std::to_string(static_cast<int>(100 * share)) + " % inliers)";
    return result;
  }
  // One straight pipe: the wall ahead of the sensor and the wall behind it have the same axis.
  // A bend or a junction within the fit's range bends one half of it. (A half sweep's own
  // pieces are too short to test this way; the caller knows whether its wall was seen straight.)
  if (part == PipeAxisPart::kWhole) {
    std::vector<WallPoint> ahead, behind;
    for (const WallPoint& w : points) (w.p.dot(a) >= 0.0 ? ahead : behind).push_back(w);
    CylinderFit front = fit, back = fit;
    if (static_cast<int>(std::min(ahead.size(), behind.size())) < settings.min_points / 2 ||
        !FitCylinder(ahead, settings, &front) || !FitCylinder(behind, settings, &back)) {
      result.refused = "too little wall on one side";
      return result;
    }
    const double kink = std::acos(std::clamp(front.a.dot(back.a), -1.0, 1.0));
    const double shift = (front.c - back.c).norm();
    if (kink > settings.max_half_angle_rad || shift > settings.max_half_offset_m) {
      result.refused = "the walls ahead and behind disagree (" + std::to_string(1e3 * kink) +
                       " mrad, " + std::to_string(1e3 * shift) + " mm)";
      return result;
    }
  }
  // Covariance of the four observed parameters, the residual scaled to the fit's own rms.
  const Eigen::Matrix<double, 5, 5> cov = (H / (rms * rms)).inverse();
  PipeAxisObservation o;
  o.body_axis = a;
  o.body_axis_point = c;
  o.radius_m = radius;
  o.rms_m = rms;
  o.points = static_cast<int>(points.size());
  o.direction_sigma_rad = std::sqrt(std::max(cov(0, 0), cov(1, 1)));
  o.offset_sigma_m = std::sqrt(std::max(cov(2, 2), cov(3, 3)));
  result.axis = o;
  return result;
}

}  // namespace pipeslam
