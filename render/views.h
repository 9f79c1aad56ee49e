// The standard pictures of a run, rendered offscreen (OSMesa, no display): the network overview,
// the view inside the pipe at a chainage, the map, and the error plots (like EVO's).
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "image.h"
#include "run_scene.h"

namespace pipeslam {

// kUnrolled: the pipe's wall unrolled along chainage (angle around the axis against chainage,
// from chainage_m over unrolled_length_m), coloured by the deviation from the fitted pipe, like
// the "unfolded" view of sewer inspection software.
enum class ViewKind { kOverview, kInterior, kMap, kApePlot, kUnrolled };
// "overview", "interior", "map", "ape-plot", "unrolled"; nullopt for anything else.
std::optional<ViewKind> ParseViewKind(const std::string& name);
const char* ViewKindName(ViewKind kind);

// kPipeDeviation: each point's radial distance from the pipe fitted to the map itself, metre by
// metre along the route (what an inspector looks for: ovality, dents, deposits), free of the
// trajectory's offset, which dominates the distance to the true wall.
enum class MapColoring { kAuto, kHeight, kSurfaceDistance, kPipeDeviation };

struct ViewOptions {
  ViewKind kind = ViewKind::kOverview;
  int width_px = 1280, height_px = 720;
  double chainage_m = 0.0;                   // interior view
  double interior_range_m = 40.0;            // interior view: map drawn this far from the camera
  double unrolled_length_m = 100.0;          // unrolled view: the chainage it spans
  // auto: the map view by distance to the true surface when known, the interior view inside a
  // pipe by deviation from the locally fitted pipe.
  MapColoring coloring = MapColoring::kAuto;
  std::size_t max_points = 1500000;          // clouds are thinned to this for drawing
};

// Throws std::runtime_error when no offscreen context can be made or the size is absurd. An
// empty map renders a "no map yet" picture rather than failing.
Image RenderView(const RunScene& scene, const ViewOptions& options);

// The vertices of the wall surface the interior view draws in a pipe (cells 10 deg around the
// axis, at the fitted circle moved by the points' median deviation): empty where the view draws
// the tiles' mesh instead (a room, or too few points). For tests of the surface's accuracy.
std::vector<Eigen::Vector3d> InteriorWallVertices(const RunScene& scene, const ViewOptions& options);

}  // namespace pipeslam
