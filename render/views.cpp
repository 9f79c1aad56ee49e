#include "views.h"
#include "pipe_fit.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>

#include <vtkActor.h>
#include <vtkAxis.h>
#include <vtkCamera.h>
#include <vtkCellArray.h>
#include <vtkChartXY.h>
#include <vtkContextActor.h>
#include <vtkContextScene.h>
#include <vtkDoubleArray.h>
#include <vtkFloatArray.h>
#include <vtkGenericOpenGLRenderWindow.h>
#include <vtkLookupTable.h>
#include <vtkNew.h>
#include <vtkPlot.h>
#include <vtkPlotBar.h>
#include <vtkPointData.h>
#include <vtkPolyDataNormals.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderer.h>
#include <vtkScalarBarActor.h>
#include <vtkStringArray.h>
#include <vtkTable.h>
#include <vtkTextActor.h>
#include <vtkTextProperty.h>
#include <vtkWindowToImageFilter.h>
#include <vtkCoordinate.h>
#include <vtkImageData.h>
#include <vtkActor2D.h>
#include <vtkImageMapper.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <map>
#include <mutex>
#include <stdexcept>

#include "label_layout.h"
#include "osmesa_window.h"

namespace pipeslam {

namespace {

const double kBackground[3] = {0.08, 0.09, 0.12};

// Font sizes follow the picture's height so that a thumbnail and a 1080p overview read alike.
int TitleFont(const ViewOptions& o) { return std::clamp(o.height_px / 36, 9, 30); }
int SmallFont(const ViewOptions& o) { return std::clamp(o.height_px / 50, 8, 22); }

struct Bounds {
  Eigen::Vector3d min = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d max = -Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  void Add(const Eigen::Vector3d& p) {
    min = min.cwiseMin(p);
    max = max.cwiseMax(p);
  }
  bool Empty() const { return !(min.x() <= max.x()); }
  Eigen::Vector3d Center() const { return 0.5 * (min + max); }
  Eigen::Vector3d Size() const { return max - min; }
};

// Blue (small error) to red (large), on a log scale so that a 5 cm and a 500 m error are both
// told apart on one bar.
vtkSmartPointer<vtkLookupTable> ErrorLookupTable(double lo, double hi, bool log_scale) {
  auto lut = vtkSmartPointer<vtkLookupTable>::New();
  lut->SetNumberOfTableValues(256);
  lut->SetHueRange(0.667, 0.0);
  lut->SetSaturationRange(0.85, 0.85);
  lut->SetValueRange(1.0, 1.0);
  if (log_scale) lut->SetScaleToLog10();
  lut->SetTableRange(lo, hi);
  lut->Build();
  return lut;
}

vtkSmartPointer<vtkTextActor> Text(const std::string& text, int size, double x, double y,
                                   const double rgb[3], bool normalized = false) {
  auto actor = vtkSmartPointer<vtkTextActor>::New();
  actor->SetInput(text.c_str());
  actor->GetTextProperty()->SetFontSize(size);
  actor->GetTextProperty()->SetColor(rgb[0], rgb[1], rgb[2]);
  if (normalized) {
    actor->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
  }
  actor->SetPosition(x, y);
  return actor;
}

vtkSmartPointer<vtkActor> PolylineActor(const std::vector<Eigen::Vector3d>& points,
                                        const std::vector<double>* values, vtkLookupTable* lut,
                                        const double rgb[3], float width_px) {
  vtkNew<vtkPoints> pts;
  pts->SetDataTypeToDouble();
  pts->SetNumberOfPoints(static_cast<vtkIdType>(points.size()));
  for (std::size_t i = 0; i < points.size(); ++i) pts->SetPoint(static_cast<vtkIdType>(i), points[i].data());
  vtkNew<vtkCellArray> lines;
  lines->InsertNextCell(static_cast<vtkIdType>(points.size()));
  for (std::size_t i = 0; i < points.size(); ++i) lines->InsertCellPoint(static_cast<vtkIdType>(i));
  vtkNew<vtkPolyData> poly;
  poly->SetPoints(pts);
  poly->SetLines(lines);
  vtkNew<vtkPolyDataMapper> mapper;
  mapper->SetInputData(poly);
  if (values && lut) {
    vtkNew<vtkDoubleArray> scalars;
    scalars->SetNumberOfValues(static_cast<vtkIdType>(values->size()));
    for (std::size_t i = 0; i < values->size(); ++i) {
      scalars->SetValue(static_cast<vtkIdType>(i), (*values)[i]);
    }
    poly->GetPointData()->SetScalars(scalars);
    mapper->SetLookupTable(lut);
    mapper->SetScalarRange(lut->GetTableRange());
    mapper->ScalarVisibilityOn();
  } else {
    mapper->ScalarVisibilityOff();
  }
  auto actor = vtkSmartPointer<vtkActor>::New();
  actor->SetMapper(mapper);
  actor->GetProperty()->SetColor(rgb[0], rgb[1], rgb[2]);
  actor->GetProperty()->SetLineWidth(width_px);
  actor->GetProperty()->LightingOff();
  return actor;
}

// Every stride-th point, so that at most max_points are drawn (a 4 km map has millions).
vtkSmartPointer<vtkActor> CloudActor(const std::vector<Eigen::Vector3f>& points,
                                     const std::vector<float>& values, const std::vector<char>& keep,
                                     vtkLookupTable* lut, float point_px) {
  vtkNew<vtkPoints> pts;
  vtkNew<vtkFloatArray> scalars;
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!keep[i]) continue;
    pts->InsertNextPoint(points[i].data());
    scalars->InsertNextValue(values[i]);
  }
  vtkNew<vtkCellArray> verts;
  verts->AllocateEstimate(pts->GetNumberOfPoints(), 1);
  for (vtkIdType i = 0; i < pts->GetNumberOfPoints(); ++i) verts->InsertNextCell(1, &i);
  vtkNew<vtkPolyData> poly;
  poly->SetPoints(pts);
  poly->SetVerts(verts);
  poly->GetPointData()->SetScalars(scalars);
  vtkNew<vtkPolyDataMapper> mapper;
  mapper->SetInputData(poly);
  mapper->SetLookupTable(lut);
  mapper->SetScalarRange(lut->GetTableRange());
  mapper->SetResolveCoincidentTopologyToPolygonOffset();
  auto actor = vtkSmartPointer<vtkActor>::New();
  actor->SetMapper(mapper);
  actor->GetProperty()->SetPointSize(point_px);
  actor->GetProperty()->LightingOff();
  return actor;
}

vtkSmartPointer<vtkActor> MeshActor(const std::vector<const SceneMesh*>& tiles) {
  vtkNew<vtkPoints> pts;
  vtkNew<vtkCellArray> polys;
  for (const SceneMesh* tile : tiles) {
    const vtkIdType base = pts->GetNumberOfPoints();
    for (const Eigen::Vector3f& v : tile->vertices) pts->InsertNextPoint(v.data());
    for (const auto& t : tile->triangles) {
      const vtkIdType ids[3] = {base + t[0], base + t[1], base + t[2]};
      polys->InsertNextCell(3, ids);
    }
  }
  vtkNew<vtkPolyData> poly;
  poly->SetPoints(pts);
  poly->SetPolys(polys);
  vtkNew<vtkPolyDataMapper> mapper;
  mapper->SetInputData(poly);
  mapper->ScalarVisibilityOff();
  auto actor = vtkSmartPointer<vtkActor>::New();
  actor->SetMapper(mapper);
  // Inside a pipe the headlight meets the wall at grazing angles: mostly ambient, so that the
  // wall reads as a surface rather than a black hole.
  actor->GetProperty()->SetColor(0.66, 0.63, 0.57);
  actor->GetProperty()->SetAmbient(0.55);
  actor->GetProperty()->SetDiffuse(0.6);
  actor->GetProperty()->BackfaceCullingOff();
  return actor;
}

vtkSmartPointer<vtkScalarBarActor> ColorBar(vtkLookupTable* lut, const std::string& title,
                                            const ViewOptions& options) {
  auto bar = vtkSmartPointer<vtkScalarBarActor>::New();
  bar->SetLookupTable(lut);
  bar->SetTitle(title.c_str());
  bar->SetNumberOfLabels(5);
  bar->SetLabelFormat("%-#6.3g");
  bar->UnconstrainedFontSizeOn();
  bar->GetTitleTextProperty()->SetFontSize(SmallFont(options) + 2);
  bar->GetLabelTextProperty()->SetFontSize(SmallFont(options));
  bar->GetTitleTextProperty()->ItalicOff();
  bar->GetLabelTextProperty()->ItalicOff();
  bar->GetTitleTextProperty()->ShadowOff();
  bar->GetLabelTextProperty()->ShadowOff();
  bar->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
  bar->GetPositionCoordinate()->SetValue(0.87, 0.12);
  bar->SetWidth(0.08);
  bar->SetHeight(0.75);
  return bar;
}

const double kWhite[3] = {0.95, 0.95, 0.95};
const double kGrey[3] = {0.62, 0.66, 0.72};
const double kLabel[3] = {1.0, 0.86, 0.45};
// The interior's chainage ruler: magenta, a hue no colour scale of these views uses.
const double kRuler[3] = {1.0, 0.35, 1.0};

std::pair<double, double> ErrorRange(const RunScene& scene) {
  double lo = std::numeric_limits<double>::infinity(), hi = 0.0;
  for (const SceneTrajectory& t : scene.trajectories) {
    if (!t.colored_by_error) continue;
    for (double e : t.error_m) {
      lo = std::min(lo, e);
      hi = std::max(hi, e);
    }
  }
  if (!(hi > 0.0)) return {0.001, 1.0};
  lo = std::max(lo, std::max(1e-3, hi * 1e-4));
  if (hi <= lo) hi = lo * 10.0;
  return {lo, hi};
}

void AddTrajectories(vtkRenderer* renderer, const RunScene& scene, vtkLookupTable* lut) {
  for (const SceneTrajectory& t : scene.trajectories) {
    if (t.world_p.size() < 2) continue;
    const bool colored = t.colored_by_error && t.error_m.size() == t.world_p.size();
    renderer->AddActor(PolylineActor(t.world_p, colored ? &t.error_m : nullptr,
                                     colored ? lut : nullptr, kWhite, t.line_width_px));
  }
}

std::string Legend(const RunScene& scene) {
  std::string legend;
  for (const SceneTrajectory& t : scene.trajectories) {
    char line[160];
    std::snprintf(line, sizeof(line), "%s%s (%.0f px%s)", legend.empty() ? "" : "\n", t.name.c_str(),
                  t.line_width_px, t.colored_by_error ? ", coloured by APE" : ", white");
    legend += line;
  }
  return legend;
}

void NoMapYet(vtkRenderer* renderer, const ViewOptions& options) {
  auto text = Text("no map yet", std::max(24, options.height_px / 12), 0.5, 0.5, kGrey, true);
  text->GetTextProperty()->SetJustificationToCentered();
  text->GetTextProperty()->SetVerticalJustificationToCentered();
  renderer->AddActor2D(text);
}

// --- overview: the whole network from above -------------------------------------------------

// The junctions' and openings' names beside their points, none over another, the colour bar,
// the title or the legend (label_layout.h). Needs the camera set.
void AddPlaceNames(vtkRenderer* renderer, const RunScene& scene, const ViewOptions& options,
                   bool color_bar, long legend_lines) {
  const double w = options.width_px, h = options.height_px;
  std::vector<PixelRect> reserved;
  reserved.push_back({{0.0, h - 2.0 * TitleFont(options)}, {w, h}});
  reserved.push_back({{0.0, 0.0}, {w, 12.0 + 1.3 * SmallFont(options) * legend_lines}});
  if (color_bar) reserved.push_back({{0.86 * w, 0.10 * h}, {w, 0.93 * h}});
  std::vector<vtkSmartPointer<vtkTextActor>> texts;
  std::vector<LabelBox> boxes;
  for (const SceneLabel& label : scene.labels) {
    auto text = vtkSmartPointer<vtkTextActor>::New();
    text->SetInput(label.text.c_str());
    text->GetTextProperty()->SetFontSize(SmallFont(options));
    text->GetTextProperty()->SetColor(kLabel[0], kLabel[1], kLabel[2]);
    double bbox[4] = {0.0, 0.0, 0.0, 0.0};  // x min, x max, y min, y max
    text->GetBoundingBox(renderer, bbox);
    vtkNew<vtkCoordinate> where;
    where->SetCoordinateSystemToWorld();
    where->SetValue(label.world_p.x(), label.world_p.y(), label.world_p.z());
    const double* px = where->GetComputedDoubleDisplayValue(renderer);
    boxes.push_back({{px[0], px[1]}, {bbox[1] - bbox[0], bbox[3] - bbox[2]}});
    texts.push_back(text);
  }
  const std::vector<Eigen::Vector2d> corners = PlaceLabels(boxes, w, h, reserved);
  for (std::size_t i = 0; i < texts.size(); ++i) {
    texts[i]->SetPosition(corners[i].x(), corners[i].y());
    renderer->AddActor2D(texts[i]);
  }
}

void BuildOverview(vtkRenderer* renderer, const RunScene& scene, const ViewOptions& options) {
  Bounds bounds;
  for (const auto& line : scene.network) for (const auto& p : line) bounds.Add(p);
  for (const auto& t : scene.trajectories) for (const auto& p : t.world_p) bounds.Add(p);
  for (const auto& l : scene.labels) bounds.Add(l.world_p);
  // The pipes are drawn below everything else (seen from above, the trajectories run inside
  // them).
  const double below = (bounds.Empty() ? 0.0 : bounds.Size().z()) + 5.0;
  for (const auto& line : scene.network) {
    if (line.size() < 2) continue;
    auto pipe = PolylineActor(line, nullptr, nullptr, kGrey, 7.0f);
    pipe->SetPosition(0.0, 0.0, -below);
    renderer->AddActor(pipe);
  }
  const auto [lo, hi] = ErrorRange(scene);
  auto lut = ErrorLookupTable(lo, hi, hi / lo > 20.0);
  AddTrajectories(renderer, scene, lut);
  bool any_error = false;
  for (const auto& t : scene.trajectories) any_error = any_error || (t.colored_by_error && !t.error_m.empty());
  if (any_error) renderer->AddActor2D(ColorBar(lut, "APE (m)", options));
  renderer->AddActor2D(Text(scene.title + "  -  network overview", TitleFont(options), 12, options.height_px - 1.6 * TitleFont(options), kWhite));
  const std::string legend = Legend(scene);
  renderer->AddActor2D(Text(legend, SmallFont(options), 12, 12, kWhite));

  vtkCamera* camera = renderer->GetActiveCamera();
  camera->ParallelProjectionOn();
  if (bounds.Empty()) bounds.Add(Eigen::Vector3d::Zero());
  const Eigen::Vector3d c = bounds.Center();
  const Eigen::Vector3d size = bounds.Size().cwiseMax(Eigen::Vector3d::Constant(1.0));
  camera->SetFocalPoint(c.x(), c.y(), c.z());
  camera->SetPosition(c.x(), c.y(), c.z() + size.norm() + 10.0);
  camera->SetViewUp(0.0, 1.0, 0.0);
  const double aspect = static_cast<double>(options.width_px) / options.height_px;
  // The colour bar takes the right 12 %, the title and legend a band at top and bottom.
  camera->SetParallelScale(0.5 * std::max(size.y() * 1.35, size.x() / (0.80 * aspect)));
  camera->SetFocalPoint(c.x() + 0.04 * size.x(), c.y(), c.z());
  camera->SetPosition(c.x() + 0.04 * size.x(), c.y(), c.z() + size.norm() + 20.0);
  renderer->ResetCameraClippingRange();
  AddPlaceNames(renderer, scene, options, any_error, std::count(legend.begin(), legend.end(), '\n') + 1);
}

// --- map coloring shared by the map and interior views -----------------------------------------

struct CloudColoring {
  std::vector<float> values;
  vtkSmartPointer<vtkLookupTable> lut;
  std::string title;
};

// The smallest of 0.1, 0.2, 0.5, 1, 2, 5, 10, ... at or above v (v >= 0.1; at most 1e5).
double RoundUpToOneTwoFive(double v) {
  for (double decade = 0.1; decade < 1e5; decade *= 10.0) {
    for (const double step : {1.0, 2.0, 5.0}) {
      if (step * decade >= v) return step * decade;
    }
  }
  return 1e5;
}

CloudColoring ColorCloud(const RunScene& scene, const ViewOptions& options,
                         const std::vector<char>& keep) {
  CloudColoring c;
  const bool distance = scene.map_surface_distance_m.size() == scene.map_points.size() &&
                        options.coloring != MapColoring::kHeight;
  c.lut = vtkSmartPointer<vtkLookupTable>::New();
  c.lut->SetNumberOfTableValues(256);
  if (distance) {
    c.values = scene.map_surface_distance_m;
    // From 0 to 10 cm, the LiDAR's noise at the blue end and ghosting red; a map placed by a
    // trajectory that is off by more (kunming's Leader by 0.3 m, within its 0.5 m) would read
    // red from end to end, so the range grows to the drawn points' 95th percentile, rounded up
    // to 1, 2 or 5 of a decade: the bar then shows how far off, and where.
    std::vector<float> drawn;
    for (std::size_t i = 0; i < c.values.size(); ++i) {
      if (keep[i]) drawn.push_back(c.values[i]);
    }
    double top = 0.10;
    if (!drawn.empty()) {
      const std::size_t k = (drawn.size() - 1) * 95 / 100;
      std::nth_element(drawn.begin(), drawn.begin() + static_cast<std::ptrdiff_t>(k), drawn.end());
      top = RoundUpToOneTwoFive(std::max<double>(0.10, drawn[k]));
    }
    c.lut->SetHueRange(0.667, 0.0);
    c.lut->SetTableRange(0.0, top);
    c.title = "off true wall (m)";
  } else {
    c.values.resize(scene.map_points.size());
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (std::size_t i = 0; i < scene.map_points.size(); ++i) {
      c.values[i] = scene.map_points[i].z();
      if (!keep[i]) continue;
      lo = std::min<double>(lo, c.values[i]);
      hi = std::max<double>(hi, c.values[i]);
    }
    if (!(hi > lo)) hi = lo + 1.0;
    c.lut->SetHueRange(0.75, 0.08);
    c.lut->SetTableRange(lo, hi);
    c.title = "height z (m)";
  }
  c.lut->Build();
  return c;
}

std::vector<char> Thin(std::size_t n, std::size_t candidates, std::size_t max_points,
                       const std::vector<char>& candidate) {
  const std::size_t stride = std::max<std::size_t>(1, (candidates + max_points - 1) / std::max<std::size_t>(1, max_points));
  std::vector<char> keep(n, 0);
  std::size_t k = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!candidate[i]) continue;
    keep[i] = (k++ % stride) == 0;
  }
  return keep;
}

// --- map: the whole cloud, oblique ---------------------------------------------------------------

void BuildMap(vtkRenderer* renderer, const RunScene& scene, const ViewOptions& options) {
  renderer->AddActor2D(Text(scene.title + "  -  map", TitleFont(options), 12, options.height_px - 1.6 * TitleFont(options), kWhite));
  if (scene.map_points.empty()) {
    NoMapYet(renderer, options);
    return;
  }
  const std::vector<char> all(scene.map_points.size(), 1);
  const std::vector<char> keep = Thin(all.size(), all.size(), options.max_points, all);
  const CloudColoring coloring = ColorCloud(scene, options, keep);
  renderer->AddActor(CloudActor(scene.map_points, coloring.values, keep, coloring.lut, 2.0f));
  renderer->AddActor2D(ColorBar(coloring.lut, coloring.title, options));
  char caption[128];
  std::snprintf(caption, sizeof(caption), "%zu map points", scene.map_points.size());
  renderer->AddActor2D(Text(caption, SmallFont(options), 12, 12, kWhite));
  Bounds bounds;
  for (const auto& p : scene.map_points) bounds.Add(p.cast<double>());
  const Eigen::Vector3d c = bounds.Center();
  vtkCamera* camera = renderer->GetActiveCamera();
  const Eigen::Vector3d size = bounds.Size();
  // Long networks are flat: look down steeply; a room or a short pipe from a lower angle.
  const Eigen::Vector3d direction = size.z() * 10.0 < std::max(size.x(), size.y())
                                        ? Eigen::Vector3d(0.25, -0.45, 1.0).normalized()
                                        : Eigen::Vector3d(0.55, -0.75, 0.65).normalized();
  camera->SetFocalPoint(c.x(), c.y(), c.z());
  camera->SetPosition(c.x() + direction.x(), c.y() + direction.y(), c.z() + direction.z());
  camera->SetViewUp(0.0, 0.0, 1.0);
  renderer->ResetCamera();
  camera->Zoom(1.15);
  renderer->ResetCameraClippingRange();
}

// --- interior: inside the pipe at a chainage, looking along the route ----------------------------



// The colours of the deviation from the fitted pipe (the interior and the unrolled wall).
vtkSmartPointer<vtkLookupTable> DeviationLut() {
  // The tiles' scale (DeviationColour): blue inside the fitted pipe (a deposit), red outside it,
  // the LiDAR's noise near green, grey where nothing was fitted.
  auto lut = vtkSmartPointer<vtkLookupTable>::New();
  constexpr int kValues = 256;
  lut->SetNumberOfTableValues(kValues);
  lut->SetTableRange(-kDeviationColourRangeM, kDeviationColourRangeM);
  for (int i = 0; i < kValues; ++i) {
    const double deviation = kDeviationColourRangeM * (2.0 * (i + 0.5) / kValues - 1.0);
    const std::array<std::uint8_t, 3> c = DeviationColour(deviation);
    lut->SetTableValue(i, c[0] / 255.0, c[1] / 255.0, c[2] / 255.0, 1.0);
  }
  const std::array<std::uint8_t, 3> grey = DeviationColour(std::numeric_limits<double>::quiet_NaN());
  lut->SetNanColor(grey[0] / 255.0, grey[1] / 255.0, grey[2] / 255.0, 1.0);
  return lut;
}


// The wall as the map measured it, for the view inside the pipe: a tube of cells 10 deg around
// the pipe (and along it as long as a dozen points need), each at the fitted circle of its
// metre moved out by the median deviation of the map points in it (the LiDAR's 3 cm noise over a
// dozen points: about 1 cm; no smoothing across cells, which would fade a deposit), coloured by
// that deviation. A cell with too few points, or
// whose points stand far off the circle (a branch opening there), is left open: the points
// still show what is there. Marching tetrahedra at 12.5 cm (the tiles) faceted a 1 m pipe.
struct WallCells {
  int rings = 0, around = 0;
  std::vector<Eigen::Vector3d> vertex;  // per cell (ring-major); NaN where the cell is open
  std::vector<double> deviation_m;      // NaN where open
};

WallCells ComputeWallCells(const RunScene& scene, const std::vector<PipeSection>& sections,
                           const std::map<long, SectionFit>& fits,
                           const std::function<Eigen::Vector3d(double)>& offset_at, double s_lo,
                           double s_hi) {
  WallCells out;
  constexpr int kAround = 36;
  constexpr int kMinPoints = 4;
  // Long enough cells for about a dozen points each at the map's density here (the loaded map
  // is thinned), between 0.1 and 1 m.
  std::size_t in_range = 0;
  for (const PipeSection& p : sections) in_range += std::isfinite(p.s_m) && p.s_m >= s_lo && p.s_m < s_hi;
  const double per_m = in_range / std::max(1.0, s_hi - s_lo);
  const double kCellM = std::clamp(12.0 * kAround / std::max(per_m, 1.0), 0.1, 1.0);
  const int rings = std::max(0, static_cast<int>(std::floor((s_hi - s_lo) / kCellM)));
  if (rings < 2 || fits.empty()) return out;
  std::vector<std::vector<float>> cells(static_cast<std::size_t>(rings) * kAround);
  for (const PipeSection& p : sections) {
    if (!std::isfinite(p.s_m) || !std::isfinite(p.deviation_m) || p.s_m < s_lo) continue;
    const int ring = static_cast<int>((p.s_m - s_lo) / kCellM);
    if (ring >= rings) continue;
    const int a = std::clamp(static_cast<int>(p.angle_rad / (2.0 * M_PI) * kAround), 0, kAround - 1);
    cells[static_cast<std::size_t>(ring) * kAround + a].push_back(p.deviation_m);
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> deviation(cells.size(), nan);
  for (std::size_t c = 0; c < cells.size(); ++c) {
    std::vector<float>& v = cells[c];
    if (static_cast<int>(v.size()) < kMinPoints) continue;
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    const double median = v[v.size() / 2];
    if (std::abs(median) < 0.15) deviation[c] = median;
  }
  auto at = [&](int ring, int a) { return deviation[static_cast<std::size_t>(ring) * kAround + ((a + kAround) % kAround)]; };
  // Small gaps (a cell or two the sweeps' pattern left empty) closed from their neighbours: a
  // cell with at least three of its eight neighbours known takes their mean, a few passes.
  for (int pass = 0; pass < 3; ++pass) {
    std::vector<double> filled = deviation;
    for (int ring = 0; ring < rings; ++ring) {
      for (int a = 0; a < kAround; ++a) {
        if (std::isfinite(at(ring, a))) continue;
        double sum = 0.0;
        int n = 0;
        for (int dr = -1; dr <= 1; ++dr) {
          for (int da = -1; da <= 1; ++da) {
            if ((dr == 0 && da == 0) || ring + dr < 0 || ring + dr >= rings) continue;
            const double v = at(ring + dr, a + da);
            if (std::isfinite(v)) sum += v, ++n;
          }
        }
        if (n >= 3) filled[static_cast<std::size_t>(ring) * kAround + a] = sum / n;
      }
    }
    deviation.swap(filled);
  }
  out.rings = rings;
  out.around = kAround;
  out.vertex.assign(cells.size(), Eigen::Vector3d::Constant(nan));
  out.deviation_m.assign(cells.size(), nan);
  for (int ring = 0; ring < rings; ++ring) {
    const double s = s_lo + (ring + 0.5) * kCellM;
    const auto fit = fits.find(static_cast<long>(std::floor(s / kSectionBinM)));
    if (fit == fits.end()) continue;
    const SectionFrame f = SectionFrameAt(scene, s, offset_at(s));
    for (int a = 0; a < kAround; ++a) {
      const std::size_t c = static_cast<std::size_t>(ring) * kAround + a;
      if (!std::isfinite(deviation[c])) continue;
      const double angle = (a + 0.5) * 2.0 * M_PI / kAround;
      const double r = fit->second.radius_m + deviation[c];
      const Eigen::Vector2d xy = fit->second.centre + r * Eigen::Vector2d(std::cos(angle), std::sin(angle));
      out.vertex[c] = f.center + f.up * xy.x() + f.right * xy.y();
      out.deviation_m[c] = deviation[c];
    }
  }
  return out;
}

vtkSmartPointer<vtkActor> WallSurfaceActor(const WallCells& wall, vtkLookupTable* lut) {
  const int rings = wall.rings, kAround = wall.around;
  if (rings < 2) return nullptr;
  vtkNew<vtkPoints> points;
  vtkNew<vtkFloatArray> values;
  std::vector<vtkIdType> id(wall.vertex.size(), -1);
  for (std::size_t c = 0; c < wall.vertex.size(); ++c) {
    if (!std::isfinite(wall.deviation_m[c])) continue;
    id[c] = points->InsertNextPoint(wall.vertex[c].data());
    values->InsertNextValue(static_cast<float>(wall.deviation_m[c]));
  }
  vtkNew<vtkCellArray> triangles;
  for (int ring = 0; ring + 1 < rings; ++ring) {
    for (int a = 0; a < kAround; ++a) {
      const vtkIdType q[4] = {id[static_cast<std::size_t>(ring) * kAround + a],
                              id[static_cast<std::size_t>(ring) * kAround + (a + 1) % kAround],
                              id[static_cast<std::size_t>(ring + 1) * kAround + (a + 1) % kAround],
                              id[static_cast<std::size_t>(ring + 1) * kAround + a]};
      if (q[0] < 0 || q[1] < 0 || q[2] < 0 || q[3] < 0) continue;
      const vtkIdType t0[3] = {q[0], q[1], q[2]}, t1[3] = {q[0], q[2], q[3]};
      triangles->InsertNextCell(3, t0);
      triangles->InsertNextCell(3, t1);
    }
  }
  if (triangles->GetNumberOfCells() == 0) return nullptr;
  vtkNew<vtkPolyData> poly;
  poly->SetPoints(points);
  poly->SetPolys(triangles);
  poly->GetPointData()->SetScalars(values);
  vtkNew<vtkPolyDataNormals> normals;
  normals->SetInputData(poly);
  normals->SplittingOff();
  normals->ConsistencyOn();
  vtkNew<vtkPolyDataMapper> mapper;
  mapper->SetInputConnection(normals->GetOutputPort());
  mapper->SetLookupTable(lut);
  mapper->SetScalarRange(lut->GetTableRange());
  mapper->SetScalarModeToUsePointData();
  mapper->ScalarVisibilityOn();
  auto actor = vtkSmartPointer<vtkActor>::New();
  actor->SetMapper(mapper);
  actor->GetProperty()->SetAmbient(0.35);
  actor->GetProperty()->SetDiffuse(0.8);
  actor->GetProperty()->BackfaceCullingOff();
  return actor;
}

// Dark rings on the wall at each whole metre ahead (and thin lines along it every 30 deg), at the
// fitted circles: a tube of one colour has no depth to the eye without them.
vtkSmartPointer<vtkActor> WallGridActor(const RunScene& scene, const std::map<long, SectionFit>& fits,
                                        const std::function<Eigen::Vector3d(double)>& offset_at,
                                        double s_lo, double s_hi) {
  vtkNew<vtkPoints> points;
  vtkNew<vtkCellArray> lines;
  auto wall_at = [&](double s, double angle, Eigen::Vector3d* out) {
    const auto fit = fits.find(static_cast<long>(std::floor(s / kSectionBinM)));
    if (fit == fits.end()) return false;
    const SectionFrame f = SectionFrameAt(scene, s, offset_at(s));
    // A hair inside the wall, so that the surface does not hide the line.
    const double r = 0.985 * fit->second.radius_m;
    const Eigen::Vector2d xy = fit->second.centre + r * Eigen::Vector2d(std::cos(angle), std::sin(angle));
    *out = f.center + f.up * xy.x() + f.right * xy.y();
    return true;
  };
  auto add = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    const vtkIdType ids[2] = {points->InsertNextPoint(a.data()), points->InsertNextPoint(b.data())};
    lines->InsertNextCell(2, ids);
  };
  constexpr int kSegments = 72;
  for (double s = std::ceil(s_lo); s <= s_hi; s += 1.0) {
    for (int k = 0; k < kSegments; ++k) {
      Eigen::Vector3d a, b;
      if (wall_at(s, k * 2.0 * M_PI / kSegments, &a) && wall_at(s, (k + 1) * 2.0 * M_PI / kSegments, &b)) add(a, b);
    }
  }
  for (int k = 0; k < 12; ++k) {
    const double angle = k * 2.0 * M_PI / 12.0;
    for (double s = s_lo; s + 0.25 <= s_hi; s += 0.25) {
      Eigen::Vector3d a, b;
      if (wall_at(s, angle, &a) && wall_at(s + 0.25, angle, &b)) add(a, b);
    }
  }
  if (lines->GetNumberOfCells() == 0) return nullptr;
  vtkNew<vtkPolyData> poly;
  poly->SetPoints(points);
  poly->SetLines(lines);
  vtkNew<vtkPolyDataMapper> mapper;
  mapper->SetInputData(poly);
  auto actor = vtkSmartPointer<vtkActor>::New();
  actor->SetMapper(mapper);
  actor->GetProperty()->SetColor(0.08, 0.1, 0.12);
  actor->GetProperty()->SetLineWidth(1.5f);
  actor->GetProperty()->LightingOff();
  return actor;
}


// A chainage ruler on the floor ahead of the interior camera, in the map's frame: a spine along
// the invert and a tick across it every metre (see the loop for the labels).
void AddChainageRuler(vtkRenderer* renderer, const RunScene& scene, const ViewOptions& options,
                      double from_s, double to_s) {
  vtkNew<vtkPoints> points;
  vtkNew<vtkCellArray> lines;
  // height: above the invert, as a share of the radius (the map's surface is a few cm rough).
  auto floor_at = [&](double s, double across, double height = 0.1) {
    const SceneRouteSample at = RouteAt(scene.route, s);
    const Eigen::Vector3d left = at.up.cross(at.tangent).normalized();
    const double r = at.radius_m;
    const Eigen::Vector3d floor = r > 0.0 ? Eigen::Vector3d(at.center - at.up * ((1.0 - height) * r))
                                          : Eigen::Vector3d(at.center + at.up * 0.01);
    return Eigen::Vector3d(floor + left * across + TrajectoryOffsetAt(scene, s));
  };
  auto add_line = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    const vtkIdType ids[2] = {points->InsertNextPoint(a.data()), points->InsertNextPoint(b.data())};
    lines->InsertNextCell(2, ids);
  };
  const double radius = RouteAt(scene.route, from_s).radius_m;
  const double half = radius > 0.0 ? 0.2 * radius : 0.15;
  const double step = 0.5;
  for (double s = from_s; s + step <= to_s; s += step) add_line(floor_at(s, 0.0), floor_at(s + step, 0.0));
  // Ticks every metre, the whole fives longer; a tick is labelled with its chainage where the
  // label clears the one before it on the screen (perspective crowds the far ones together).
  const int font = SmallFont(options);
  double last_label_y = -1e9;
  for (double s = std::ceil(from_s); s <= to_s; s += 1.0) {
    const bool five = std::fmod(s, 5.0) == 0.0;
    const double w = five ? 1.6 * half : half;
    add_line(floor_at(s, -w), floor_at(s, w));
    const Eigen::Vector3d end = floor_at(s, -w);  // the right-hand end, seen from behind
    vtkNew<vtkCoordinate> where;
    where->SetCoordinateSystemToWorld();
    where->SetValue(end.x(), end.y(), end.z());
    const int* px = where->GetComputedDisplayValue(renderer);
    if (px[0] < 0 || px[1] < 0 || px[0] >= options.width_px || px[1] >= options.height_px) continue;
    if (std::abs(px[1] - last_label_y) < 1.3 * font) continue;
    last_label_y = px[1];
    char text[32];
    std::snprintf(text, sizeof(text), "%.0f m", s);
    auto label = Text(text, font, px[0] + 6, px[1] - 0.4 * font, kRuler);
    label->GetTextProperty()->SetBold(true);
    renderer->AddActor2D(label);
  }
  vtkNew<vtkPolyData> poly;
  poly->SetPoints(points);
  poly->SetLines(lines);
  vtkNew<vtkPolyDataMapper> mapper;
  mapper->SetInputData(poly);
  vtkNew<vtkActor> actor;
  actor->SetMapper(mapper);
  actor->GetProperty()->SetColor(kRuler[0], kRuler[1], kRuler[2]);
  actor->GetProperty()->SetLineWidth(3.0f);
  actor->GetProperty()->LightingOff();
  renderer->AddActor(actor);
}

// Where the interior view looks from, and the map points it draws (near the eye, not behind).
struct InteriorSetup {
  double length = 0.0, lift = 0.0, ahead_s = 0.0;
  SceneRouteSample at;
  Eigen::Vector3d eye = Eigen::Vector3d::Zero(), look = Eigen::Vector3d::Zero();
  std::vector<char> near;
  std::size_t candidates = 0;
};

InteriorSetup SetUpInterior(const RunScene& scene, const ViewOptions& options) {
  InteriorSetup v;
  v.length = scene.route.empty() ? 0.0 : scene.route.back().s_m;
  if (options.chainage_m < 0.0 || options.chainage_m > v.length) {
    char what[128];
    std::snprintf(what, sizeof(what), "chainage %.2f m is off the route (0 to %.2f m)",
                  options.chainage_m, v.length);
    throw std::runtime_error(what);
  }
  v.at = RouteAt(scene.route, options.chainage_m);
  v.ahead_s = std::min(v.length, options.chainage_m + 2.0);
  const SceneRouteSample ahead = RouteAt(scene.route, v.ahead_s);
  // Flat floor (room): eye at 0.5 m; in a pipe on the axis, slightly above.
  v.lift = v.at.radius_m > 0.0 ? 0.15 * v.at.radius_m : 0.5;
  v.eye = v.at.center + v.at.up * v.lift;
  v.look = ahead.center + ahead.up * v.lift;
  // Into the map's frame: the estimated pose at this chainage, offset as the truth is from the
  // centreline there.
  v.eye += TrajectoryOffsetAt(scene, options.chainage_m);
  v.look += TrajectoryOffsetAt(scene, v.ahead_s);
  if ((v.look - v.eye).norm() < 0.5) v.look = v.eye + v.at.tangent;
  const double range2 = options.interior_range_m * options.interior_range_m;
  v.near.assign(scene.map_points.size(), 0);
  for (std::size_t i = 0; i < scene.map_points.size(); ++i) {
    const Eigen::Vector3d d = scene.map_points[i].cast<double>() - v.eye;
    // Behind the camera is never seen.
    if (d.squaredNorm() <= range2 && d.dot(v.at.tangent) > -1.0) v.near[i] = 1, ++v.candidates;
  }
  return v;
}

bool PipeColoring(const InteriorSetup& v, const ViewOptions& options) {
  return v.at.radius_m > 0.0 &&
         (options.coloring == MapColoring::kAuto || options.coloring == MapColoring::kPipeDeviation);
}

// The wall ahead (ComputeWallCells) from the near points, each against its metre's fitted
// circle; `sections` gets every near point's section (for the points' colours).
WallCells InteriorWall(const RunScene& scene, const ViewOptions& options, const InteriorSetup& v,
                       std::vector<PipeSection>* sections, std::map<long, SectionFit>* fits) {
  const Eigen::Vector3d offset = v.eye - (v.at.center + v.at.up * v.lift);
  const auto offset_at = [&](double) { return offset; };
  *sections = PipeSections(scene, v.near, offset_at, options.chainage_m - options.interior_range_m,
                           options.chainage_m + options.interior_range_m, fits);
  return ComputeWallCells(scene, *sections, *fits, offset_at, std::max(0.0, options.chainage_m - 1.0),
                          std::min(v.length, options.chainage_m + options.interior_range_m));
}

void BuildInterior(vtkRenderer* renderer, const RunScene& scene, const ViewOptions& options) {
  const InteriorSetup v = SetUpInterior(scene, options);
  const double length = v.length;
  const SceneRouteSample& at = v.at;
  const Eigen::Vector3d& eye = v.eye;
  const std::vector<char>& near = v.near;
  const std::size_t candidates = v.candidates;
  const double range2 = options.interior_range_m * options.interior_range_m;
  vtkCamera* camera = renderer->GetActiveCamera();
  camera->SetPosition(eye.data());
  camera->SetFocalPoint(v.look.data());
  camera->SetViewUp(at.up.data());
  camera->SetViewAngle(75.0);
  camera->SetClippingRange(0.02, options.interior_range_m * 1.5);

  std::vector<const SceneMesh*> tiles;
  for (const SceneMesh& tile : scene.mesh_tiles) {
    bool close = false;
    for (std::size_t i = 0; i < tile.vertices.size() && !close; i += 64) {
      close = (tile.vertices[i].cast<double>() - eye).squaredNorm() <= 4.0 * range2;
    }
    if (close) tiles.push_back(&tile);
  }
  char caption[192];
  std::snprintf(caption, sizeof(caption), "%s  -  inside the pipe at chainage %.1f m of %.1f m",
                scene.title.c_str(), options.chainage_m, length);
  renderer->AddActor2D(Text(caption, TitleFont(options), 12, options.height_px - 1.6 * TitleFont(options), kWhite));
  if (candidates == 0 && tiles.empty()) {
    NoMapYet(renderer, options);
    return;
  }
  const bool pipe = PipeColoring(v, options);
  // In a pipe: every near point against its metre's fitted circle; the wall ahead drawn from
  // them (WallSurfaceActor), the tiles' mesh where that cannot be built.
  std::vector<PipeSection> sections;
  vtkSmartPointer<vtkActor> wall;
  if (pipe && candidates > 0) {
    std::map<long, SectionFit> fits;
    wall = WallSurfaceActor(InteriorWall(scene, options, v, &sections, &fits), DeviationLut());
    if (wall) {
      const Eigen::Vector3d offset = eye - (at.center + at.up * v.lift);
      auto grid = WallGridActor(scene, fits, [&](double) { return offset; }, std::max(0.0, options.chainage_m - 1.0),
                                std::min(length, options.chainage_m + options.interior_range_m));
      if (grid) renderer->AddActor(grid);
    }
  }
  if (wall) {
    renderer->AddActor(wall);
  } else if (!tiles.empty()) {
    renderer->AddActor(MeshActor(tiles));
  }
  if (candidates > 0) {
    const std::vector<char> keep = Thin(near.size(), candidates, options.max_points, near);
    CloudColoring coloring;
    if (pipe) {
      coloring.values.resize(sections.size());
      for (std::size_t i = 0; i < sections.size(); ++i) coloring.values[i] = sections[i].deviation_m;
      coloring.lut = DeviationLut();
      coloring.title = "off fitted pipe (m)";
    } else {
      coloring = ColorCloud(scene, options, keep);
    }
    renderer->AddActor(CloudActor(scene.map_points, coloring.values, keep, coloring.lut, 3.0f));
    renderer->AddActor2D(ColorBar(coloring.lut, coloring.title, options));
  }
  const auto [lo, hi] = ErrorRange(scene);
  AddTrajectories(renderer, scene, ErrorLookupTable(lo, hi, hi / lo > 20.0));
  AddChainageRuler(renderer, scene, options, options.chainage_m,
                   std::min(length, options.chainage_m + options.interior_range_m));
  renderer->AddActor2D(Text(Legend(scene), SmallFont(options), 12, 12, kWhite));
}

// --- plots like EVO's -------------------------------------------------------------------------

const unsigned char kSeriesColors[][3] = {{235, 110, 60}, {70, 150, 235}, {120, 200, 90}, {200, 120, 220}};

void AddChart(vtkRenderWindow* window, const double viewport[4], vtkSmartPointer<vtkChartXY> chart) {
  vtkNew<vtkRenderer> renderer;
  renderer->SetViewport(viewport[0], viewport[1], viewport[2], viewport[3]);
  renderer->SetBackground(1.0, 1.0, 1.0);
  vtkNew<vtkContextActor> actor;
  actor->GetScene()->AddItem(chart);
  actor->GetScene()->SetRenderer(renderer);
  renderer->AddActor(actor);
  window->AddRenderer(renderer);
}

// Errors spanning more than 50x are plotted on a log axis. VTK's own log axis misplaces curves
// (its float shift-and-scale of the data meets the log transform: a Leader's decimetres were
// drawn as metres, and its baseline's tens of metres past a hundred), so the plot draws log10
// of the error on a linear axis whose ticks are labelled with the decades' values.
struct ErrorAxis {
  bool log = false;
  double floor_m = 1e-4;  // errors below are drawn at it (log only)
  double lo = 0.0, hi = 1.0;  // the axis range, in plotted units
  double Plotted(double e) const { return log ? std::log10(std::max(e, floor_m)) : e; }
};

ErrorAxis ChooseErrorAxis(const RunScene& scene) {
  double lo = std::numeric_limits<double>::infinity(), hi = 0.0;
  double smallest_median = std::numeric_limits<double>::infinity();
  for (const SceneTrajectory& t : scene.trajectories) {
    std::vector<double> finite;
    for (double e : t.error_m) {
      if (!std::isfinite(e)) continue;
      lo = std::min(lo, std::max(e, 1e-4));
      hi = std::max(hi, e);
      finite.push_back(e);
    }
    if (finite.empty()) continue;
    std::nth_element(finite.begin(), finite.begin() + finite.size() / 2, finite.end());
    smallest_median = std::min(smallest_median, std::max(finite[finite.size() / 2], 1e-4));
  }
  ErrorAxis a;
  if (!(hi > 0.0)) return a;
  if (hi / lo <= 50.0) {
    a.hi = hi * 1.05;
    return a;
  }
  // Whole decades around the data, at most five below the largest error, or as many as it
  // takes to show the most accurate trajectory's median a decade above the floor (a 2 km
  // baseline beside a 7 cm cooperative estimate: otherwise the latter lies on the floor).
  a.log = true;
  a.hi = std::ceil(std::log10(hi) - 1e-9);
  const double median_decade = std::floor(std::log10(smallest_median) + 1e-9) - 1.0;
  a.lo = std::max(std::floor(std::log10(lo) + 1e-9), std::min(a.hi - 5.0, median_decade));
  if (a.hi <= a.lo) a.hi = a.lo + 1.0;
  a.floor_m = std::pow(10.0, a.lo);
  return a;
}

void LabelErrorAxis(vtkAxis* axis, const ErrorAxis& a) {
  axis->SetBehavior(vtkAxis::FIXED);
  axis->SetRange(a.lo, a.hi);
  if (!a.log) return;
  axis->SetTitle("APE (m, log scale)");
  vtkNew<vtkDoubleArray> positions;
  vtkNew<vtkStringArray> labels;
  for (int k = static_cast<int>(std::lround(a.lo)); k <= static_cast<int>(std::lround(a.hi)); ++k) {
    positions->InsertNextValue(k);
    char text[32];
    std::snprintf(text, sizeof(text), "%g", std::pow(10.0, k));
    labels->InsertNextValue(text);
  }
  axis->SetCustomTickPositions(positions, labels);
}

vtkSmartPointer<vtkChartXY> LineChart(const RunScene& scene, bool over_chainage, int* plotted) {
  auto chart = vtkSmartPointer<vtkChartXY>::New();
  chart->SetTitle(over_chainage ? "APE over chainage" : "APE over time");
  chart->GetTitleProperties()->SetFontSize(16);
  chart->SetShowLegend(true);
  chart->GetAxis(vtkAxis::BOTTOM)->SetTitle(over_chainage ? "chainage (m)" : "time (s)");
  chart->GetAxis(vtkAxis::LEFT)->SetTitle("APE (m)");
  const ErrorAxis axis = ChooseErrorAxis(scene);
  int color = 0;
  *plotted = 0;
  for (const SceneTrajectory& t : scene.trajectories) {
    const std::vector<double>& x = over_chainage ? t.chainage_m : t.stamp_s;
    if (t.error_m.empty() || x.size() != t.error_m.size()) continue;
    vtkNew<vtkTable> table;
    vtkNew<vtkDoubleArray> xs, ys;
    xs->SetName(over_chainage ? "chainage" : "time");
    ys->SetName(t.name.c_str());
    // At most 4000 points a curve, each the largest error of its stretch.
    for (std::size_t i : ErrorPeaks(t.error_m, 4000)) {
      xs->InsertNextValue(x[i]);
      ys->InsertNextValue(axis.Plotted(t.error_m[i]));
    }
    table->AddColumn(xs);
    table->AddColumn(ys);
    vtkPlot* line = chart->AddPlot(vtkChart::LINE);
    line->SetInputData(table, 0, 1);
    const unsigned char* rgb = kSeriesColors[color++ % 4];
    line->SetColor(rgb[0], rgb[1], rgb[2], 255);
    line->SetWidth(2.0);
    ++*plotted;
  }
  LabelErrorAxis(chart->GetAxis(vtkAxis::LEFT), axis);
  return chart;
}

vtkSmartPointer<vtkChartXY> Histogram(const SceneTrajectory& t, int color) {
  auto chart = vtkSmartPointer<vtkChartXY>::New();
  char title[160];
  std::snprintf(title, sizeof(title), "APE histogram: %s", t.name.c_str());
  chart->SetTitle(title);
  chart->GetTitleProperties()->SetFontSize(16);
  chart->GetAxis(vtkAxis::BOTTOM)->SetTitle("APE (m)");
  chart->GetAxis(vtkAxis::LEFT)->SetTitle("share of poses");
  const double hi = *std::max_element(t.error_m.begin(), t.error_m.end());
  const int bins = 40;
  const double width = hi > 0.0 ? hi / bins : 1.0;
  std::vector<double> counts(bins, 0.0);
  for (double e : t.error_m) counts[std::min(bins - 1, static_cast<int>(e / width))] += 1.0;
  vtkNew<vtkTable> table;
  vtkNew<vtkDoubleArray> xs, ys;
  xs->SetName("APE");
  ys->SetName("share");
  for (int b = 0; b < bins; ++b) {
    xs->InsertNextValue((b + 0.5) * width);
    ys->InsertNextValue(counts[b] / static_cast<double>(t.error_m.size()));
  }
  table->AddColumn(xs);
  table->AddColumn(ys);
  auto* bar = vtkPlotBar::SafeDownCast(chart->AddPlot(vtkChart::BAR));
  bar->SetInputData(table, 0, 1);
  const unsigned char* rgb = kSeriesColors[color % 4];
  bar->SetColor(rgb[0], rgb[1], rgb[2], 255);
  bar->SetWidth(static_cast<float>(width * 0.9));
  return chart;
}

void BuildApePlot(vtkRenderWindow* window, vtkRenderer* base, const RunScene& scene,
                  const ViewOptions& options) {
  base->SetViewport(0.0, 0.94, 1.0, 1.0);
  base->SetBackground(1.0, 1.0, 1.0);
  const double black[3] = {0.1, 0.1, 0.1};
  base->AddActor2D(Text(scene.title + "  -  absolute position error", TitleFont(options), 0.01, 0.25, black, true));
  std::vector<const SceneTrajectory*> with_error;
  for (const auto& t : scene.trajectories) if (!t.error_m.empty()) with_error.push_back(&t);
  if (with_error.empty()) {
    auto text = Text("no trajectory errors in this run", 24, 0.5, 0.5, black, true);
    text->GetTextProperty()->SetJustificationToCentered();
    base->SetViewport(0.0, 0.0, 1.0, 1.0);
    base->AddActor2D(text);
    return;
  }
  int plotted = 0;
  const double time_vp[4] = {0.0, 0.47, 0.5, 0.94}, chainage_vp[4] = {0.5, 0.47, 1.0, 0.94};
  AddChart(window, time_vp, LineChart(scene, false, &plotted));
  auto chainage = LineChart(scene, true, &plotted);
  if (plotted > 0) AddChart(window, chainage_vp, chainage);
  // Below the line charts: up to three histograms side by side, then the figures' table across
  // the whole width.
  constexpr double kTableTop = 0.17;
  const std::size_t histograms = std::min<std::size_t>(3, with_error.size());
  const double cell = 1.0 / static_cast<double>(histograms);
  for (std::size_t i = 0; i < histograms; ++i) {
    const double vp[4] = {cell * i, kTableTop, cell * (i + 1), 0.47};
    AddChart(window, vp, Histogram(*with_error[i], static_cast<int>(i)));
  }
  // The figures beside the pictures, like the paper's table 2: every name whole, the font as
  // large as fits the table's viewport (Courier advances 0.6 em a character).
  std::size_t name_width = 8;
  for (const SceneTrajectory* t : with_error) name_width = std::max(name_width, t->name.size());
  char line[400];
  std::snprintf(line, sizeof(line), "%-*s %8s %8s %8s %8s %8s\n", static_cast<int>(name_width), "APE (m)",
                "rmse", "mean", "median", "std", "max");
  std::string table = line;
  for (const SceneTrajectory* t : with_error) {
    std::vector<double> e = t->error_m;
    std::sort(e.begin(), e.end());
    double sum = 0.0, sum2 = 0.0;
    for (double v : e) sum += v, sum2 += v * v;
    const double n = static_cast<double>(e.size());
    const double mean = sum / n;
    const double median = e.size() % 2 ? e[e.size() / 2] : 0.5 * (e[e.size() / 2 - 1] + e[e.size() / 2]);
    std::snprintf(line, sizeof(line), "%-*s %8.4g %8.4g %8.4g %8.4g %8.4g\n", static_cast<int>(name_width),
                  t->name.c_str(), std::sqrt(sum2 / n), mean, median,
                  std::sqrt(std::max(0.0, sum2 / n - mean * mean)), e.back());
    table += line;
  }
  table += "(every pose, m)";
  const double columns = static_cast<double>(name_width + 5 * 9);
  const double rows = static_cast<double>(with_error.size() + 2);
  const double width_px = 0.92 * options.width_px, height_px = 0.9 * kTableTop * options.height_px;
  const int font = std::max(6, std::min({TitleFont(options), static_cast<int>(width_px / (0.6 * columns)),
                                         static_cast<int>(height_px / (1.25 * rows))}));
  vtkNew<vtkRenderer> stats;
  stats->SetViewport(0.0, 0.0, 1.0, kTableTop);
  stats->SetBackground(1.0, 1.0, 1.0);
  auto text = Text(table, font, 0.02, 0.5, black, true);
  text->GetTextProperty()->SetFontFamilyToCourier();
  text->GetTextProperty()->SetVerticalJustificationToCentered();
  stats->AddActor2D(text);
  window->AddRenderer(stats);
}

// --- the wall unrolled: angle around the axis against chainage ------------------------------

void BuildUnrolled(vtkRenderer* renderer, const RunScene& scene, const ViewOptions& options) {
  const double length = scene.route.empty() ? 0.0 : scene.route.back().s_m;
  if (scene.route.empty() || RouteAt(scene.route, 0.5 * length).radius_m <= 0.0) {
    throw std::runtime_error("the unrolled wall view needs a pipe (this world has no bore)");
  }
  if (options.chainage_m < 0.0 || options.chainage_m >= length) {
    char what[128];
    std::snprintf(what, sizeof(what), "chainage %.2f m is off the route (0 to %.2f m)", options.chainage_m, length);
    throw std::runtime_error(what);
  }
  const double s0 = options.chainage_m, s1 = std::min(length, s0 + std::max(1.0, options.unrolled_length_m));
  // The trajectory's offset every half metre over the window (the map is in its frame).
  std::vector<Eigen::Vector3d> offsets;
  for (double s = std::max(0.0, s0 - 1.0); s <= s1 + 1.5; s += 0.5) offsets.push_back(TrajectoryOffsetAt(scene, s));
  const double first = std::max(0.0, s0 - 1.0);
  auto offset_at = [&](double s) {
    const std::size_t i = std::min(offsets.size() - 1, static_cast<std::size_t>(std::max(0.0, (s - first) / 0.5 + 0.5)));
    return offsets[i];
  };
  // Candidates: the map points near the route over the window.
  double radius = 0.0;
  Bounds box;
  for (double s = s0; s <= s1 + 1e-9; s += 1.0) {
    const SceneRouteSample r = RouteAt(scene.route, s);
    radius = std::max(radius, r.radius_m);
    box.Add(r.center + offset_at(s));
  }
  box.Add(RouteAt(scene.route, s1).center + offset_at(s1));
  const Eigen::Vector3d margin = Eigen::Vector3d::Constant(radius + 0.5);
  std::vector<char> keep(scene.map_points.size(), 0);
  for (std::size_t i = 0; i < scene.map_points.size(); ++i) {
    const Eigen::Vector3d p = scene.map_points[i].cast<double>();
    keep[i] = (p.array() >= (box.min - margin).array()).all() && (p.array() <= (box.max + margin).array()).all();
  }
  const std::vector<PipeSection> sections = PipeSections(scene, keep, offset_at, s0, s1);
  // Cells of 0.5 m by 10 deg: the mean deviation of the points in each.
  constexpr double kCellM = 0.5;
  constexpr int kRows = 36;
  const int columns = std::max(1, static_cast<int>(std::ceil((s1 - s0) / kCellM)));
  std::vector<double> sum(static_cast<std::size_t>(columns) * kRows, 0.0);
  std::vector<int> count(sum.size(), 0);
  for (const PipeSection& p : sections) {
    if (!std::isfinite(p.s_m) || !std::isfinite(p.deviation_m)) continue;
    const int c = std::clamp(static_cast<int>((p.s_m - s0) / kCellM), 0, columns - 1);
    const int r = std::clamp(static_cast<int>(p.angle_rad / (2.0 * M_PI) * kRows), 0, kRows - 1);
    sum[static_cast<std::size_t>(r) * columns + c] += p.deviation_m;
    ++count[static_cast<std::size_t>(r) * columns + c];
  }
  // The picture: the crown at the top and the bottom, the invert in the middle.
  // The colour bar (ColorBar) sits from 0.85 of the width, its title wider than its bar.
  const int left = std::max(60, options.width_px / 16), right = static_cast<int>(0.19 * options.width_px);
  const int top = TitleFont(options) * 3, bottom = SmallFont(options) * 3;
  const int w = std::max(8, options.width_px - left - right), h = std::max(8, options.height_px - top - bottom);
  vtkSmartPointer<vtkLookupTable> lut = DeviationLut();
  vtkNew<vtkImageData> image;
  image->SetDimensions(w, h, 1);
  image->AllocateScalars(VTK_UNSIGNED_CHAR, 3);
  auto* px = static_cast<unsigned char*>(image->GetScalarPointer());
  int filled = 0;
  for (int y = 0; y < h; ++y) {
    // Image rows run bottom-up; angle 0 (the crown) at the top row.
    const int r = std::clamp(static_cast<int>((h - 1 - y) * kRows / h), 0, kRows - 1);
    for (int x = 0; x < w; ++x) {
      const int c = std::clamp(static_cast<int>(static_cast<double>(x) * columns / w), 0, columns - 1);
      const std::size_t cell = static_cast<std::size_t>(r) * columns + c;
      double rgb[3];
      if (count[cell] > 0) {
        lut->GetColor(sum[cell] / count[cell], rgb);
        ++filled;
      } else {
        rgb[0] = rgb[1] = rgb[2] = 0.3;
      }
      unsigned char* o = px + (static_cast<std::size_t>(y) * w + x) * 3;
      for (int k = 0; k < 3; ++k) o[k] = static_cast<unsigned char>(std::clamp(rgb[k] * 255.0, 0.0, 255.0));
    }
  }
  vtkNew<vtkImageMapper> mapper;
  mapper->SetInputData(image);
  mapper->SetColorWindow(255.0);
  mapper->SetColorLevel(127.5);
  vtkNew<vtkActor2D> picture;
  picture->SetMapper(mapper);
  picture->SetPosition(left, bottom);
  renderer->AddActor2D(picture);
  char caption[224];
  std::snprintf(caption, sizeof(caption), "%s  -  the wall unrolled, chainage %.1f to %.1f m (0.5 m x 10 deg cells)",
                scene.title.c_str(), s0, s1);
  renderer->AddActor2D(Text(caption, TitleFont(options), 12, options.height_px - 1.6 * TitleFont(options), kWhite));
  const char* around[] = {"crown", "right", "invert", "left", "crown"};
  for (int k = 0; k <= 4; ++k) {
    auto t = Text(around[k], SmallFont(options), left - 6, bottom + h - k * h / 4.0, kWhite);
    t->GetTextProperty()->SetJustificationToRight();
    t->GetTextProperty()->SetVerticalJustificationToCentered();
    renderer->AddActor2D(t);
  }
  const double step = (s1 - s0) > 200.0 ? 50.0 : (s1 - s0) > 50.0 ? 10.0 : (s1 - s0) > 10.0 ? 2.0 : 0.5;
  for (double s = std::ceil(s0 / step) * step; s <= s1 + 1e-9; s += step) {
    char label[32];
    std::snprintf(label, sizeof(label), "%g m", s);
    auto t = Text(label, SmallFont(options), left + (s - s0) / (s1 - s0) * w, bottom - 4, kWhite);
    t->GetTextProperty()->SetJustificationToCentered();
    t->GetTextProperty()->SetVerticalJustificationToTop();
    renderer->AddActor2D(t);
  }
  if (filled == 0) {
    auto t = Text("no map points on this stretch", std::max(18, options.height_px / 18), 0.5, 0.5, kGrey, true);
    t->GetTextProperty()->SetJustificationToCentered();
    renderer->AddActor2D(t);
  }
  renderer->AddActor2D(ColorBar(lut, "off fitted pipe (m)", options));
}

Image ReadBack(vtkRenderWindow* window, int width, int height) {
  vtkNew<vtkWindowToImageFilter> grab;
  grab->SetInput(window);
  grab->SetInputBufferTypeToRGB();
  grab->ReadFrontBufferOff();
  grab->ShouldRerenderOff();
  grab->Update();
  vtkImageData* data = grab->GetOutput();
  int dims[3];
  data->GetDimensions(dims);
  if (dims[0] != width || dims[1] != height) throw std::runtime_error("offscreen read-back: wrong size");
  Image image;
  image.width = width;
  image.height = height;
  image.rgb.resize(static_cast<std::size_t>(width) * height * 3);
  const auto* src = static_cast<const unsigned char*>(data->GetScalarPointer());
  for (int y = 0; y < height; ++y) {
    std::copy_n(src + static_cast<std::size_t>(height - 1 - y) * width * 3, width * 3, image.Pixel(0, y));
  }
  return image;
}

}  // namespace

std::optional<ViewKind> ParseViewKind(const std::string& name) {
  for (ViewKind k : {ViewKind::kOverview, ViewKind::kInterior, ViewKind::kMap, ViewKind::kApePlot, ViewKind::kUnrolled}) {
    if (name == ViewKindName(k)) return k;
  }
  return std::nullopt;
}

const char* ViewKindName(ViewKind kind) {
  switch (kind) {
    case ViewKind::kOverview: return "overview";
    case ViewKind::kInterior: return "interior";
    case ViewKind::kMap: return "map";
    case ViewKind::kApePlot: return "ape-plot";
    case ViewKind::kUnrolled: return "unrolled";
  }
  return "?";
}

std::vector<Eigen::Vector3d> InteriorWallVertices(const RunScene& scene, const ViewOptions& options) {
  const InteriorSetup v = SetUpInterior(scene, options);
  std::vector<Eigen::Vector3d> out;
  if (!PipeColoring(v, options) || v.candidates == 0) return out;
  std::vector<PipeSection> sections;
  std::map<long, SectionFit> fits;
  const WallCells wall = InteriorWall(scene, options, v, &sections, &fits);
  for (std::size_t c = 0; c < wall.vertex.size(); ++c) {
    if (std::isfinite(wall.deviation_m[c])) out.push_back(wall.vertex[c]);
  }
  return out;
}

Image RenderView(const RunScene& scene, const ViewOptions& options) {
  // One picture at a time in the process: VTK's rendering and the GLEW function table behind
  // it are not thread-safe, and the server renders snapshots while a run writes live frames.
  static std::mutex one_at_a_time;
  std::lock_guard lock(one_at_a_time);
  OffscreenWindow offscreen(options.width_px, options.height_px);
  vtkGenericOpenGLRenderWindow* window = offscreen.Window();
  vtkNew<vtkRenderer> renderer;
  renderer->SetBackground(kBackground[0], kBackground[1], kBackground[2]);
  window->AddRenderer(renderer);
  switch (options.kind) {
    case ViewKind::kOverview: BuildOverview(renderer, scene, options); break;
    case ViewKind::kInterior: BuildInterior(renderer, scene, options); break;
    case ViewKind::kMap: BuildMap(renderer, scene, options); break;
    case ViewKind::kApePlot: BuildApePlot(window, renderer, scene, options); break;
    case ViewKind::kUnrolled: BuildUnrolled(renderer, scene, options); break;
  }
  if (options.kind != ViewKind::kApePlot && options.kind != ViewKind::kUnrolled) renderer->UseFXAAOn();
  window->Render();
  return ReadBack(window, options.width_px, options.height_px);
}

}  // namespace pipeslam
