// Rendering regression tests: each view of a fixed analytic scene against a golden PNG under
// tests/render/golden. Tolerance: a pixel differs when a channel is off by more than 24 of 255;
// at most 1 % of the pixels may differ (llvmpipe is deterministic on one machine; the margin
// covers another CPU's vector width). A failing comparison writes the actual image and a diff
// image (differing pixels red) to PIPESLAM_ARTIFACTS_DIR. Goldens are rewritten only on
// purpose: `cmake --build build/release --target update-goldens`.
#include "views.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>

#include "golden_scene.h"
#include "image.h"

namespace pipeslam {
namespace {

constexpr int kChannelThreshold = 24;
constexpr double kMaxDifferingShare = 0.01;

const std::filesystem::path kGoldenDir = std::filesystem::path(PIPESLAM_SOURCE_DIR) / "tests/render/golden";
const std::filesystem::path kArtifacts = PIPESLAM_ARTIFACTS_DIR;

class Render : public ::testing::Test {
 protected:
  // The product path must never need X: every test renders with DISPLAY unset.
  void SetUp() override { unsetenv("DISPLAY"); }
};

void ExpectMatchesGolden(const Image& actual, const std::string& name) {
  const auto golden_path = kGoldenDir / (name + ".png");
  if (std::getenv("PIPESLAM_UPDATE_GOLDENS")) {
    WritePng(actual, golden_path);
    std::printf("golden rewritten: %s\n", golden_path.c_str());
    return;
  }
  ASSERT_TRUE(std::filesystem::exists(golden_path)) << golden_path << " missing; run the update-goldens target";
  const Image golden = ReadPng(golden_path);
  const ImageComparison c = CompareImages(actual, golden, kChannelThreshold);
  const bool ok = c.same_size && c.differing_share <= kMaxDifferingShare;
  if (!ok) {
    std::filesystem::create_directories(kArtifacts);
    WritePng(actual, kArtifacts / (name + "_actual.png"));
    if (c.same_size) WritePng(c.diff, kArtifacts / (name + "_diff.png"));
  }
  EXPECT_TRUE(c.same_size) << name << ": " << actual.width << "x" << actual.height << " vs golden "
                           << golden.width << "x" << golden.height;
  EXPECT_LE(c.differing_share, kMaxDifferingShare)
      << name << ": " << 100.0 * c.differing_share << " % of pixels differ (max channel difference "
      << c.max_channel_difference << "); actual and diff in " << kArtifacts;
}

ViewOptions Options(ViewKind kind) {
  ViewOptions o;
  o.kind = kind;
  o.width_px = 480;
  o.height_px = 270;
  return o;
}

// Share of pixels that are not the background: a picture that draws nothing fails here even
// if its golden were wrong too.
const std::uint8_t kDark[3] = {20, 23, 31};  // the 3D views' background
const std::uint8_t kWhite[3] = {255, 255, 255};  // the plots'

double DrawnShare(const Image& image, const std::uint8_t* bg = kDark) {
  std::size_t drawn = 0;
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width; ++x) {
      const std::uint8_t* p = image.Pixel(x, y);
      drawn += std::abs(p[0] - bg[0]) + std::abs(p[1] - bg[1]) + std::abs(p[2] - bg[2]) > 30;
    }
  }
  return static_cast<double>(drawn) / (image.width * image.height);
}

// Pixels where red clearly dominates, and where blue does: the error colour bar's two ends.
std::pair<int, int> RedAndBlue(const Image& image) {
  int red = 0, blue = 0;
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width; ++x) {
      const std::uint8_t* p = image.Pixel(x, y);
      red += p[0] > 180 && p[1] < 80 && p[2] < 80;
      blue += p[2] > 180 && p[0] < 80 && p[1] < 120;
    }
  }
  return {red, blue};
}

TEST_F(Render, OverviewMatchesGolden) {
  ASSERT_EQ(std::getenv("DISPLAY"), nullptr);
  const Image image = RenderView(testing::MakeGoldenScene(true), Options(ViewKind::kOverview));
  EXPECT_EQ(image.width, 480);
  EXPECT_EQ(image.height, 270);
  EXPECT_GT(DrawnShare(image), 0.02);
  const auto [red, blue] = RedAndBlue(image);
  EXPECT_GT(red, 20);  // the estimate's large error at the far end, and the colour bar
  EXPECT_GT(blue, 20);
  ExpectMatchesGolden(image, "overview");
}

TEST_F(Render, InteriorOnTheStraightAndInTheBendMatchGoldens) {
  const RunScene scene = testing::MakeGoldenScene(true);
  ViewOptions o = Options(ViewKind::kInterior);
  o.chainage_m = 4.0;
  const Image straight = RenderView(scene, o);
  EXPECT_GT(DrawnShare(straight), 0.5);  // inside a pipe the wall fills the picture
  ExpectMatchesGolden(straight, "interior_straight");
  o.chainage_m = 13.0;
  ExpectMatchesGolden(RenderView(scene, o), "interior_bend");
}

// Inside a pipe the map is coloured by its deviation from the pipe fitted to the map itself, so
// that a deposit shows and the trajectory's offset does not: the golden pipe's map shifted by
// 0.3 m (the estimate it was projected with is off by as much), with a 6 cm deposit on the
// invert from 6 to 8 m. By distance to the true wall every point is red; by deviation from the
// fitted pipe the deposit is blue and the rest is not red.
// The golden pipe's map shifted by `offset` (and its estimate with it) with a 6 cm deposit on
// the invert from 6 to 8 m.
RunScene SceneWithADeposit(const Eigen::Vector3d& offset) {
  RunScene scene = testing::MakeGoldenScene(true);
  SceneTrajectory& estimate = scene.trajectories[1];
  estimate.truth_p = scene.trajectories[0].world_p;
  estimate.world_p = estimate.truth_p;
  for (auto& p : estimate.world_p) p += offset;
  scene.map_trajectory = 1;
  for (std::size_t i = 0; i < scene.map_points.size(); ++i) {
    Eigen::Vector3d p = scene.map_points[i].cast<double>();
    if (p.x() > 6.0 && p.x() < 8.0 && p.z() < -0.42) p.z() += 0.06;  // the deposit, inward
    scene.map_points[i] = (p + offset).cast<float>();
    scene.map_surface_distance_m[i] = static_cast<float>(offset.norm());
  }
  scene.mesh_tiles.clear();
  return scene;
}

// The wall surface of the interior view, from a map placed with a perfectly known trajectory
// (points on the true wall with the scene's 2 cm noise): its vertices lie on the true wall to
// within 1 cm rms, on the straight and in the bend. The tiles' marching tetrahedra at 12.5 cm
// were what the view drew before, facets visible at any error.
TEST_F(Render, InteriorWallSurfaceLiesOnTheTrueWall) {
  RunScene scene = testing::MakeGoldenScene(true);
  scene.map_trajectory = -1;  // the map in the truth's frame
  const double length = scene.route.back().s_m;
  for (const double chainage : {2.0, 12.0}) {
    ViewOptions o = Options(ViewKind::kInterior);
    o.chainage_m = chainage;
    const std::vector<Eigen::Vector3d> wall = InteriorWallVertices(scene, o);
    ASSERT_GT(wall.size(), 500u) << "at chainage " << chainage;
    double sum2 = 0.0, worst = 0.0;
    for (const Eigen::Vector3d& v : wall) {
      double nearest = std::numeric_limits<double>::infinity(), radius = 0.0;
      for (double s = 0.0; s <= length; s += 0.005) {
        const SceneRouteSample r = testing::GoldenRouteAt(s);
        const double d = (v - r.center).norm();
        if (d < nearest) nearest = d, radius = r.radius_m;
      }
      const double e = nearest - radius;
      sum2 += e * e;
      worst = std::max(worst, std::abs(e));
    }
    const double rms = std::sqrt(sum2 / wall.size());
    EXPECT_LT(rms, 0.01) << "at chainage " << chainage << " (worst " << worst << " m)";
  }
}

TEST_F(Render, InteriorShowsADepositAndNotTheTrajectoryOffset) {
  const Eigen::Vector3d offset(0.2, 0.15, 0.15);
  const RunScene scene = SceneWithADeposit(offset);
  ViewOptions o = Options(ViewKind::kInterior);
  o.width_px = 640;
  o.height_px = 360;
  o.chainage_m = 3.0;
  // Red and blue pixels left of the colour bar.
  auto count = [&](const Image& image) {
    std::pair<int, int> rb{0, 0};
    for (int y = 0; y < image.height; ++y) {
      for (int x = 0; x < image.width * 8 / 10; ++x) {
        const std::uint8_t* p = image.Pixel(x, y);
        rb.first += p[0] > 180 && p[1] < 80 && p[2] < 80;
        rb.second += p[2] > 180 && p[0] < 80 && p[1] < 120;
      }
    }
    return rb;
  };
  o.coloring = MapColoring::kSurfaceDistance;
  const Image by_distance = RenderView(scene, o);
  const int error_blue = count(by_distance).second;
  // By distance to the true wall every point is 0.29 m off, the deposit's too: one colour, the
  // bar's 0.29 of 0.5 m (not blue, not red).
  EXPECT_LT(error_blue, 100) << "by distance to the true wall the deposit does not show";
  o.coloring = MapColoring::kAuto;
  const Image fitted = RenderView(scene, o);
  const auto [red, blue] = count(fitted);
  EXPECT_GT(blue, 100) << "the deposit shows";
  EXPECT_LT(red, blue / 5) << "the offset does not";
  EXPECT_GT(CompareImages(by_distance, fitted, kChannelThreshold).differing_share, 0.2);
  o.coloring = MapColoring::kPipeDeviation;
  EXPECT_EQ(CompareImages(RenderView(scene, o), fitted, 0).differing_share, 0.0) << "auto is the fitted pipe";
}

// The interior has a chainage ruler on the floor ahead (magenta, a hue no colour scale uses),
// in the map's frame: with the map 0.2 m to one side of the truth, the ruler moves with it.
TEST_F(Render, InteriorHasAChainageRulerOnTheMapsFloor) {
  ViewOptions o = Options(ViewKind::kInterior);
  o.width_px = 640;
  o.height_px = 360;
  o.chainage_m = 3.0;
  auto ruler = [&](const Eigen::Vector3d& offset) {
    const Image image = RenderView(SceneWithADeposit(offset), o);
    long n = 0;
    double sum_x = 0.0;
    for (int y = image.height / 2; y < image.height; ++y) {
      for (int x = 0; x < image.width * 8 / 10; ++x) {
        const std::uint8_t* p = image.Pixel(x, y);
        if (p[0] > 200 && p[1] < 150 && p[2] > 200) ++n, sum_x += x;
      }
    }
    return std::pair<long, double>{n, n > 0 ? sum_x / n : 0.0};
  };
  const auto [n, x] = ruler(Eigen::Vector3d::Zero());
  EXPECT_GT(n, 300) << "no ruler below the horizon";
  // The camera moves with the map too: the ruler stays where the floor is in the picture.
  const auto [n_off, x_off] = ruler(Eigen::Vector3d(0.0, 0.2, 0.0));
  EXPECT_GT(n_off, 300);
  EXPECT_NEAR(x_off, x, 0.05 * o.width_px);
}

// The wall unrolled over the first straight (0 to 12 m): the deposit is blue to cyan at the
// invert (the middle rows) over 6 to 8 m and nowhere else, in a map offset by 0.3 m. (It reads
// about 4 cm, not 6: a deposit over 60 deg of the circumference pulls the fitted circle.)
TEST_F(Render, UnrolledWallShowsTheDepositAtTheInvert) {
  const RunScene scene = SceneWithADeposit(Eigen::Vector3d(0.2, 0.15, 0.15));
  ViewOptions o = Options(ViewKind::kUnrolled);
  o.width_px = 960;
  o.height_px = 540;
  o.chainage_m = 0.0;
  o.unrolled_length_m = 12.0;
  const Image image = RenderView(scene, o);
  EXPECT_EQ(image.width, 960);
  // The picture's layout (views.cpp BuildUnrolled): x from 60 to 778 px for 0 to 12 m, y from
  // 45 (the crown) to 510 px (the crown again), the invert in the middle.
  auto blue_share = [&](double s_from, double s_to, int y_from, int y_to) {
    int blue = 0, all = 0;
    for (int y = y_from; y < y_to; ++y) {
      for (int x = 60 + static_cast<int>(718 * s_from / 12.0); x < 60 + static_cast<int>(718 * s_to / 12.0); ++x) {
        const std::uint8_t* p = image.Pixel(x, y);
        blue += p[2] > 150 && p[0] < 90;  // blue to cyan: inside the fitted pipe by 3 cm or more
        ++all;
      }
    }
    return static_cast<double>(blue) / all;
  };
  EXPECT_GT(blue_share(6.3, 7.7, 265, 290), 0.6) << "the deposit at the invert";
  EXPECT_LT(blue_share(1.0, 5.0, 265, 290), 0.1) << "the invert before it";
  EXPECT_LT(blue_share(6.3, 7.7, 60, 120), 0.1) << "the crown above it";
  // A room has no bore to unroll; a chainage off the route is refused.
  o.chainage_m = 99.0;
  EXPECT_THROW(RenderView(scene, o), std::runtime_error);
}

TEST_F(Render, MapBySurfaceDistanceAndByHeightMatchGoldens) {
  const RunScene scene = testing::MakeGoldenScene(true);
  ViewOptions o = Options(ViewKind::kMap);
  const Image distance = RenderView(scene, o);
  EXPECT_GT(DrawnShare(distance), 0.05);
  ExpectMatchesGolden(distance, "map_distance");
  o.coloring = MapColoring::kHeight;
  const Image height = RenderView(scene, o);
  EXPECT_GT(CompareImages(height, distance, kChannelThreshold).differing_share, 0.02);
  ExpectMatchesGolden(height, "map_height");
}

// A map placed by a trajectory 0.1-0.4 m off (kunming's Leader is 0.3 m off, within its 0.5 m):
// with the colour bar fixed at 10 cm every point read red; its range now follows the drawn
// points' 95th percentile (0.5 m here), so the points spread over the bar and most are not red.
TEST_F(Render, MapColourRangeFollowsHowFarTheMapIsOff) {
  RunScene scene = testing::MakeGoldenScene(true);
  for (std::size_t i = 0; i < scene.map_points.size(); ++i) {
    scene.map_surface_distance_m[i] = 0.1f + 0.3f * static_cast<float>(i) / scene.map_points.size();
  }
  scene.mesh_tiles.clear();
  const Image image = RenderView(scene, Options(ViewKind::kMap));
  int red = 0, coloured = 0;
  for (int y = 40; y < image.height - 40; ++y) {
    for (int x = 0; x < image.width * 85 / 100; ++x) {  // left of the colour bar
      const std::uint8_t* p = image.Pixel(x, y);
      const int hi = std::max({p[0], p[1], p[2]}), lo = std::min({p[0], p[1], p[2]});
      if (hi - lo < 100) continue;  // grey: background, text, the trajectories' white
      ++coloured;
      red += p[0] > 180 && p[1] < 100 && p[2] < 100;
    }
  }
  ASSERT_GT(coloured, 1000);
  EXPECT_LT(static_cast<double>(red) / coloured, 0.3);
}

// Dark pixels (text, axes) within `margin` pixels of the picture's right or bottom edge: text
// running off the picture (the statistics table was cut at "me..." and "cooperative Le").
int DarkPixelsAtTheEdges(const Image& image, int margin) {
  int dark = 0;
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width; ++x) {
      if (x < image.width - margin && y < image.height - margin) continue;
      const std::uint8_t* p = image.Pixel(x, y);
      dark += p[0] < 120 && p[1] < 120 && p[2] < 120;
    }
  }
  return dark;
}

TEST_F(Render, ApePlotMatchesGolden) {
  ViewOptions o = Options(ViewKind::kApePlot);
  o.width_px = 800;
  o.height_px = 450;
  const Image image = RenderView(testing::MakeGoldenScene(false), o);
  EXPECT_GT(DrawnShare(image, kWhite), 0.02);
  EXPECT_EQ(DarkPixelsAtTheEdges(image, 3), 0);
  ExpectMatchesGolden(image, "ape_plot");
}

// Three constant errors with names as long as a real run's, drawn as the ape-plot view: the
// median pixel row of each curve in the left line chart (APE over time), by the series'
// colours (views.cpp kSeriesColors; the curve spans the chart, the legend's swatch is short).
std::array<double, 3> ApeCurveRows(const std::array<double, 3>& errors, const char* title,
                                   Image* image) {
  ViewOptions options = Options(ViewKind::kApePlot);
  options.width_px = 1280;
  options.height_px = 720;
  RunScene scene;
  scene.title = title;
  const char* names[3] = {"baseline (IMU + odometry)", "cooperative Leader", "cooperative Follower"};
  for (int k = 0; k < 3; ++k) {
    SceneTrajectory t;
    t.name = names[k];
    for (int i = 0; i <= 400; ++i) {
      t.stamp_s.push_back(10.0 * i);
      t.chainage_m.push_back(0.5 * i);
      t.world_p.push_back(Eigen::Vector3d(0.5 * i, 0.0, 0.0));
      t.error_m.push_back(errors[k]);
    }
    scene.trajectories.push_back(t);
  }
  *image = RenderView(scene, options);
  const int colors[3][3] = {{235, 110, 60}, {70, 150, 235}, {120, 200, 90}};
  std::array<double, 3> row{};
  for (int k = 0; k < 3; ++k) {
    std::vector<int> rows;
    for (int y = static_cast<int>(0.06 * options.height_px);
         y < static_cast<int>(0.53 * options.height_px); ++y) {
      for (int x = 0; x < options.width_px / 2; ++x) {
        const std::uint8_t* p = image->Pixel(x, y);
        if (std::abs(p[0] - colors[k][0]) + std::abs(p[1] - colors[k][1]) + std::abs(p[2] - colors[k][2]) < 40) {
          rows.push_back(y);
        }
      }
    }
    EXPECT_GT(rows.size(), 200u) << names[k] << ": its curve is not in the chart";
    if (rows.empty()) continue;
    std::nth_element(rows.begin(), rows.begin() + rows.size() / 2, rows.end());
    row[k] = rows[rows.size() / 2];
  }
  return row;
}

// Errors spanning decades go on a log axis, and each curve must sit where its value is: three
// constant errors of 0.1, 1 and 10 m with names as long as a real run's. On a log axis the 1 m
// curve lies halfway between the other two (VTK's own log axis drew kunming's 0.2 m Leader at
// 1-2 m and its 33 m baseline past 100 m). The table names every method in full.
TEST_F(Render, ApePlotPutsCurvesAtTheirValuesOnALogAxis) {
  Image image;
  const std::array<double, 3> row = ApeCurveRows({0.1, 1.0, 10.0}, "three decades", &image);
  EXPECT_EQ(DarkPixelsAtTheEdges(image, 3), 0);
  EXPECT_GT(row[0], row[1] + 40) << "0.1 m below 1 m";
  EXPECT_GT(row[1], row[2] + 40) << "1 m below 10 m";
  EXPECT_NEAR(row[1], 0.5 * (row[0] + row[2]), 3.0) << "1 m halfway between 0.1 and 10 m on a log axis";
}

// A 2 km baseline beside a few-centimetre cooperative estimate (kunming since stop 45): the
// axis reaches down until the smallest median is a decade above its floor, so that 0.02 m and
// 0.2 m are a decade apart on it (with the floor at 0.1 m, as five decades under 2 km put it,
// 0.02 m lay on the floor, 0.3 decades under 0.2 m).
TEST_F(Render, ApePlotShowsTheSmallestErrorAboveTheFloor) {
  Image image;
  const std::array<double, 3> row = ApeCurveRows({2000.0, 0.2, 0.02}, "a 2 km baseline", &image);
  // log10: 2000 m at 3.30, 0.2 m at -0.70, 0.02 m at -1.70: one decade against four.
  EXPECT_NEAR((row[2] - row[1]) / (row[1] - row[0]), 0.25, 0.04);
}

TEST_F(Render, EmptyMapSaysSoInsteadOfFailing) {
  const RunScene scene = testing::MakeGoldenScene(false);
  const Image map = RenderView(scene, Options(ViewKind::kMap));
  ExpectMatchesGolden(map, "map_empty");
  ViewOptions o = Options(ViewKind::kInterior);
  o.chainage_m = 4.0;
  const Image interior = RenderView(scene, o);
  ExpectMatchesGolden(interior, "interior_empty");
  // "no map yet" is written across the middle of the picture.
  int bright = 0;
  for (int x = 0; x < interior.width; ++x) bright += interior.Pixel(x, interior.height / 2)[0] > 120;
  EXPECT_GT(bright, 10);
}

TEST_F(Render, BadRequestsAreRefusedWithAReason) {
  const RunScene scene = testing::MakeGoldenScene(true);
  ViewOptions o = Options(ViewKind::kInterior);
  o.chainage_m = 500.0;
  try {
    RenderView(scene, o);
    FAIL() << "chainage off the route was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("off the route"), std::string::npos) << e.what();
  }
  o = Options(ViewKind::kOverview);
  o.width_px = 0;
  EXPECT_THROW(RenderView(scene, o), std::runtime_error);
  EXPECT_EQ(ParseViewKind("sideways"), std::nullopt);
  EXPECT_EQ(ParseViewKind("ape-plot"), ViewKind::kApePlot);
}

TEST(Image, PngRoundTripAndComparison) {
  Image a;
  a.width = 40;
  a.height = 30;
  a.rgb.resize(40 * 30 * 3);
  for (std::size_t i = 0; i < a.rgb.size(); ++i) a.rgb[i] = static_cast<std::uint8_t>(i * 7);
  const auto dir = std::filesystem::temp_directory_path() / "pipeslam_image_test";
  std::filesystem::remove_all(dir);
  WritePng(a, dir / "a.png");
  const Image b = ReadPng(dir / "a.png");
  ASSERT_EQ(b.width, 40);
  ASSERT_EQ(b.height, 30);
  EXPECT_EQ(a.rgb, b.rgb);
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir), {}), 1);  // no temp left
  EXPECT_DOUBLE_EQ(CompareImages(a, b, 0).differing_share, 0.0);
  Image c = a;
  for (int x = 0; x < 12; ++x) c.Pixel(x, 5)[1] ^= 0x80;  // 12 of 1200 pixels
  const ImageComparison diff = CompareImages(c, a, 24);
  EXPECT_NEAR(diff.differing_share, 0.01, 1e-12);
  EXPECT_EQ(diff.diff.Pixel(3, 5)[0], 255);
  EXPECT_EQ(diff.diff.Pixel(3, 5)[1], 0);
  Image small = a;
  small.width = 20;
  EXPECT_FALSE(CompareImages(small, a, 24).same_size);
  std::ofstream(dir / "junk.png") << "this is not a png";
  try {
    ReadPng(dir / "junk.png");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("junk.png: not a PNG"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ReadPng(dir / "missing.png"), std::runtime_error);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace pipeslam

namespace pipeslam {
namespace {

// Thinning a long error series keeps every stretch's peak (a 10 000-pose run plotted at 100
// points still shows its one spike), in order, and keeps everything of a short one.
TEST(ErrorPeaks, ThinningKeepsEachStretchsLargestError) {
  std::vector<double> e(10000, 0.1);
  e[4321] = 5.0;
  const std::vector<std::size_t> kept = ErrorPeaks(e, 100);
  ASSERT_EQ(kept.size(), 100u);
  EXPECT_TRUE(std::is_sorted(kept.begin(), kept.end()));
  EXPECT_NE(std::find(kept.begin(), kept.end(), 4321u), kept.end());
  EXPECT_EQ(ErrorPeaks(std::vector<double>(7, 1.0), 100).size(), 7u);
  EXPECT_TRUE(ErrorPeaks({}, 100).empty());
}

}  // namespace
}  // namespace pipeslam
