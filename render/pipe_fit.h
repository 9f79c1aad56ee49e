// The pipe as the Leader's map measured it: each map point located along the route (chainage,
// angle around the axis) and set against a circle fitted to its metre of the map, so that the
// views and the mesh tiles colour the wall by what an inspector looks for (a deposit inside the
// fitted pipe, a dent or ovality) rather than by the trajectory's offset from the truth.
// Plain data and Eigen only (views.cpp draws with it; mesh tiles carry its colours).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <vector>

#include "run_scene.h"

namespace pipeslam {

// The route at chainage s, interpolated between its samples (throws without a route).
SceneRouteSample RouteAt(const std::vector<SceneRouteSample>& route, double s);

// The trajectory's offset (estimate less truth) at a chainage: the map lies in the estimate's
// frame, the route in the truth's. Zero when the scene has no map trajectory with its truth.
Eigen::Vector3d TrajectoryOffsetAt(const RunScene& scene, double s);

// A map point in the pipe fitted to the map: its chainage, its angle around the axis (0 at the
// crown, clockwise looking along the route: 90 deg on the right, 180 at the invert) and its
// radial deviation (positive outside the fitted circle, negative inside: a deposit); NaN
// deviation where its metre had too few points or points on too little of the circle.
struct PipeSection {
  double s_m = std::numeric_limits<double>::quiet_NaN();
  double angle_rad = 0.0;
  float deviation_m = std::numeric_limits<float>::quiet_NaN();
};

// A 1 m stretch's fitted circle, in its section frame (up, right) about the offset route.
struct SectionFit {
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  double radius_m = 0.0;
};
constexpr double kSectionBinM = 1.0;

// The kept map points (keep[i]) between chainages s_lo and s_hi, binned by chainage (1 m bins;
// the route shifted into the map's frame by offset_at(chainage)); each bin's cross-section (the
// plane across the route's tangent, each point at its own chainage so that a bend's curvature
// inside a bin does not bend the circle) gets a circle by an algebraic (Kasa) least-squares
// fit, refitted once without the points beyond 3 robust sigmas of it. fits: each bin's circle.
std::vector<PipeSection> PipeSections(const RunScene& scene, const std::vector<char>& keep,
                                      const std::function<Eigen::Vector3d(double)>& offset_at,
                                      double s_lo, double s_hi,
                                      std::map<long, SectionFit>* fits = nullptr);

// The section frame at chainage s: the offset route's centre, the up and right axes of
// PipeSections.
struct SectionFrame {
  Eigen::Vector3d center, up, right;
};
SectionFrame SectionFrameAt(const RunScene& scene, double s, const Eigen::Vector3d& offset);

// Deviations beyond this are not the pipe's wall (a branch's opening, a junction's far side):
// left uncoloured.
constexpr double kWallDeviationLimitM = 0.15;

// Each mesh tile's vertices against the pipe fitted to the map around them (PipeSections over
// the tile's stretch of the route, the trajectory's offset taken there): fills every tile's
// deviation_m, NaN where no circle was fitted or the vertex is off the route's pipe.
void MeasureTilesAgainstThePipe(const RunScene& scene, std::vector<SceneMesh>& tiles);

// The deviation's colour (sRGB, 0-255), the same scale as the pictures' colour bar: blue inside
// the fitted pipe (-8 cm), green at it, red outside it (+8 cm); grey for NaN.
std::array<std::uint8_t, 3> DeviationColour(double deviation_m);
constexpr double kDeviationColourRangeM = 0.08;

}  // namespace pipeslam
