// The inspection report of a run folder: the header from the world and the report, the route
// with chainage ticks up to its end, the observations in chainage order at the route's axis,
// an operator's text never taken for markup (HTML) or a formula (CSV), a folder without its
// results refused by name.
#include "inspection_report.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>
#include <regex>

#include "geometry/route_path.h"
#include "world/world_loader.h"
#include "world_info.h"

namespace pipeslam {
namespace {

constexpr const char* kPipeWorld =
    "format: pipeslam-world/1\nname: test-u\nkind: pipes\ninner_diameter_m: 0.6\nbend_radius_m: 0.9\n"
    "noise: paper\nnodes:\n  - {id: A, type: opening, at: [0, 0, -1.5]}\n  - {id: K1, type: bend, at: [40, 0, -1.5]}\n"
    "  - {id: B, type: opening, at: [40, 25, -1.5]}\npipes:\n  - [A, K1]\n  - [K1, B]\n"
    "routes:\n  - {name: main, via: [A, K1, B]}\n";

class InspectionReport : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("pipeslam_inspection_" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    std::ofstream(dir_ / "world.yaml") << kPipeWorld;
    const nlohmann::json report = {
        {"seed", 7},
        {"methods", {{"cooperative_leader", {{"ape", {{"rmse", 0.0123}, {"mean", 0.01}, {"median", 0.009}, {"max", 0.04}}}}},
                     {"baseline", {{"ape", {{"rmse", 0.5}, {"mean", 0.4}, {"median", 0.3}, {"max", 1.2}}}}}}},
        {"missions", {{"cooperative", {{"noise", "paper"}}}}},
        {"verdict", {{"pass", false}, {"failed", 1},
                     {"checks", {{{"check", "cooperative Leader APE rmse"}, {"value", 0.0123}, {"limit", 1.0}, {"unit", "m"},
                                  {"at_most", true}, {"pass", true}},
                                 {{"check", "map coverage (local)"}, {"value", 42.0}, {"limit", 90.0}, {"unit", "%"},
                                  {"at_most", false}, {"pass", false}}}}}}};
    std::ofstream(dir_ / "report.json") << report.dump();
    WriteManifest(true);
    input_.run_dir = dir_;
    input_.run = {{"id", "test-u-s7"}, {"status", "finished"}};
    input_.observations = nlohmann::json::array(
        {{{"id", 1}, {"chainage_m", 50.0}, {"note", "<script>alert(1)</script> crack"}, {"created_at", "2026-01-01T00:00:00Z"}},
         {{"id", 2}, {"chainage_m", 10.0}, {"note", "=1+1 \"deposit\""}, {"created_at", "2026-01-01T00:01:00Z"}}});
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  void WriteManifest(bool map) {
    nlohmann::json files = nlohmann::json::array({{{"path", "images/overview.png"}, {"kind", "image"}, {"bytes", 1}},
                                                  {{"path", "live/frame_0001.png"}, {"kind", "image/live"}, {"bytes", 1}}});
    if (map) files.push_back({{"path", "map/cloud.pcd"}, {"kind", "map/cloud"}, {"bytes", 1}});
    std::ofstream(dir_ / "manifest.json")
        << nlohmann::json({{"parameters", {{"lidar", map}}}, {"world", {{"inner_diameter_m", 0.6}, {"length_m", 64.0}}},
                           {"files", files}})
               .dump();
  }
  static int Count(const std::string& text, const std::string& what) {
    int n = 0;
    for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
    return n;
  }
  std::filesystem::path dir_;
  InspectionReportInput input_;
};

TEST_F(InspectionReport, HeaderResultsAndPictures) {
  const std::string html = InspectionReportHtml(input_);
  EXPECT_NE(html.find("<h1>Inspection report</h1>"), std::string::npos);
  EXPECT_NE(html.find("test-u"), std::string::npos);
  EXPECT_NE(html.find("inner diameter 600 mm"), std::string::npos);
  EXPECT_NE(html.find("<td>Seed</td><td>7</td>"), std::string::npos);
  EXPECT_NE(html.find("<td>Noise preset</td><td>paper</td>"), std::string::npos);
  EXPECT_NE(html.find("<td>cooperative Leader</td><td>0.0123</td>"), std::string::npos);
  EXPECT_NE(html.find("Quality verdict: FAIL (1 of 2 checks failed)"), std::string::npos);
  EXPECT_NE(html.find("&ge; 90.00 %"), std::string::npos);
  // The run's pictures, not its live frames.
  EXPECT_NE(html.find("src=\"files/images/overview.png\""), std::string::npos);
  EXPECT_EQ(html.find("frame_0001"), std::string::npos);
}

TEST_F(InspectionReport, TheRouteHasATickEveryStepToItsEnd) {
  const std::string html = InspectionReportHtml(input_);
  const double length = RoutePath::FromWorld(LoadWorldFile(dir_ / "world.yaml")).Length();
  std::smatch m;
  ASSERT_TRUE(std::regex_search(html, m, std::regex("a tick every ([0-9.]+) m")));
  const double step = std::stod(m[1]);
  EXPECT_GE(step, 1.0);
  EXPECT_EQ(Count(html, "class=\"tick\""), static_cast<int>(std::floor(length / step + 1e-9)) + 1);
  EXPECT_TRUE(html.find(">0 m</text>") != std::string::npos || html.find(">0.0 m</text>") != std::string::npos);
  // Labelled ticks: none beyond the route's end.
  const std::regex label(">([0-9.]+) m</text>");
  int labels = 0;
  for (auto it = std::sregex_iterator(html.begin(), html.end(), label); it != std::sregex_iterator(); ++it) {
    const double s = std::stod((*it)[1]);
    if (s == step * std::round(s / step)) {
      EXPECT_LE(s, length) << s;
      ++labels;
    }
  }
  EXPECT_GE(labels, 3);
  EXPECT_EQ(Count(html, "class=\"opening\""), 2);
  EXPECT_EQ(Count(html, "class=\"observation\""), 2);
}

TEST_F(InspectionReport, ObservationsInChainageOrderAndTheirTextIsNeverMarkup) {
  const std::string html = InspectionReportHtml(input_);
  EXPECT_EQ(html.find("<script>"), std::string::npos);
  EXPECT_NE(html.find("&lt;script&gt;alert(1)&lt;/script&gt; crack"), std::string::npos);
  EXPECT_LT(html.find("<td>1</td><td>10.00</td>"), html.find("<td>2</td><td>50.00</td>"));
  // A view of the map at each observation.
  EXPECT_NE(html.find("snapshot?view=interior&amp;chainage=10.00&amp;size=640x360"), std::string::npos);
  EXPECT_NE(html.find("snapshot?view=interior&amp;chainage=50.00&amp;size=640x360"), std::string::npos);
  // Without a map there is nothing to view: said, no broken images.
  WriteManifest(false);
  const std::string bare = InspectionReportHtml(input_);
  EXPECT_EQ(bare.find("snapshot?"), std::string::npos);
  EXPECT_NE(bare.find("this run has no map"), std::string::npos);
}

TEST_F(InspectionReport, ObservationsCsvAtTheRoutesAxis) {
  const std::string csv = ObservationsCsv(input_);
  const RoutePath path = RoutePath::FromWorld(LoadWorldFile(dir_ / "world.yaml"));
  const Eigen::Vector3d p10 = path.At(10.0).center, p50 = path.At(50.0).center;
  char row1[160], row2[160];
  std::snprintf(row1, sizeof(row1), "1,10.000,%.3f,%.3f,%.3f,\"'=1+1 \"\"deposit\"\"\",\"2026-01-01T00:01:00Z\"\r\n",
                p10.x(), p10.y(), p10.z());
  std::snprintf(row2, sizeof(row2), "2,50.000,%.3f,%.3f,%.3f,", p50.x(), p50.y(), p50.z());
  EXPECT_EQ(csv.rfind("observation,chainage_m,x_m,y_m,z_m,note,recorded_utc\r\n", 0), 0u) << csv;
  EXPECT_NE(csv.find(row1), std::string::npos) << csv;
  EXPECT_NE(csv.find(row2), std::string::npos) << csv;
  // 50 m along: past the bend at 40 m, on the second pipe (x = 40).
  EXPECT_NEAR(p50.x(), 40.0, 1e-6);
}

TEST_F(InspectionReport, AFolderWithoutItsResultsIsRefusedByName) {
  std::filesystem::remove(dir_ / "report.json");
  try {
    InspectionReportHtml(input_);
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()).rfind("report.json: missing", 0), 0u) << e.what();
  }
  std::filesystem::remove(dir_ / "world.yaml");
  EXPECT_THROW(ObservationsCsv(input_), std::runtime_error);
}

TEST_F(InspectionReport, ARoomHasNoPipe) {
  std::ofstream(dir_ / "world.yaml") << ReadWorldText(LoadWorld("room"));
  const std::string html = InspectionReportHtml(input_);
  EXPECT_NE(html.find("none (a room: flat floor)"), std::string::npos);
  EXPECT_NE(html.find("class=\"room\""), std::string::npos);
}

}  // namespace
}  // namespace pipeslam
