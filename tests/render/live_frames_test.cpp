// Live frames: one per interval of mission time from the map increments, latest.json naming
// the newest, rendered with no display.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>

#include "golden_scene.h"
#include "image.h"
#include "live_frames.h"

namespace pipeslam {
namespace {

// One increment per simulated second, the points of 0.5 m of the golden pipe each (46 s).
std::size_t FeedGoldenPipe(LiveFrameWriter& writer, const RunScene& scene) {
  const std::size_t per = scene.map_points.size() / 46;
  for (int k = 0; k < 46; ++k) {
    MapIncrement inc;
    inc.stamp_s = k;
    inc.scan_index = k;
    inc.new_points.assign(scene.map_points.begin() + k * per, scene.map_points.begin() + (k + 1) * per);
    inc.region_min = inc.region_max = inc.new_points.front();
    for (const auto& p : inc.new_points) {
      inc.region_min = inc.region_min.cwiseMin(p);
      inc.region_max = inc.region_max.cwiseMax(p);
    }
    writer.OnMapIncrement(inc);
  }
  return per;
}

TEST(LiveFrames, OneFramePerIntervalOfMissionTime) {
  unsetenv("DISPLAY");
  const auto dir = std::filesystem::temp_directory_path() / "pipeslam_live_test";
  std::filesystem::remove_all(dir);
  LiveFrameSettings settings;
  settings.interval_s = 10.0;
  settings.max_wall_share = 1.0;  // never skip here
  settings.width_px = 320;
  settings.height_px = 180;
  LiveFrameWriter writer(dir, settings);
  const RunScene scene = testing::MakeGoldenScene(true);
  const std::size_t per = FeedGoldenPipe(writer, scene);
  // Frames at t = 0, 10, 20, 30, 40.
  EXPECT_EQ(writer.Frames(), 5);
  ASSERT_EQ(writer.Files().size(), 5u);
  std::ifstream in(dir / "latest.json");
  const auto latest = nlohmann::json::parse(in);
  EXPECT_EQ(latest["frame"], writer.Files().back());
  EXPECT_DOUBLE_EQ(latest["stamp_s"].get<double>(), 40.0);
  EXPECT_EQ(latest["map_points"].get<std::size_t>(), 41 * per);
  const Image last = ReadPng(dir / writer.Files().back());
  EXPECT_EQ(last.width, 320);
  EXPECT_EQ(last.height, 180);
  // Later frames differ from the first: the map grew.
  const Image first = ReadPng(dir / writer.Files().front());
  EXPECT_GT(CompareImages(last, first, 24).differing_share, 0.01);
  std::filesystem::remove_all(dir);
}

// A frame the budget skipped at the end of a mission would leave the stream on a stale picture
// (a 49 s room run stood on frame 8): Finish() draws the map as it ended.
TEST(LiveFrames, TheMapAsTheMissionEndedGetsAFrame) {
  unsetenv("DISPLAY");
  const auto dir = std::filesystem::temp_directory_path() / "pipeslam_live_finish_test";
  std::filesystem::remove_all(dir);
  LiveFrameSettings settings;
  settings.interval_s = 10.0;
  settings.max_wall_share = 0.0;  // after the first frame, every one is skipped
  settings.free_render_s = 0.0;
  settings.width_px = 320;
  settings.height_px = 180;
  LiveFrameWriter writer(dir, settings);
  const RunScene scene = testing::MakeGoldenScene(true);
  const std::size_t per = FeedGoldenPipe(writer, scene);
  EXPECT_EQ(writer.Frames(), 1);
  EXPECT_GT(writer.Skipped(), 0);
  writer.Finish();
  EXPECT_EQ(writer.Frames(), 2);
  std::ifstream in(dir / "latest.json");
  const auto latest = nlohmann::json::parse(in);
  EXPECT_EQ(latest["frame"], writer.Files().back());
  EXPECT_DOUBLE_EQ(latest["stamp_s"].get<double>(), 45.0);
  EXPECT_EQ(latest["map_points"].get<std::size_t>(), 46 * per);
  writer.Finish();  // nothing new since: no frame
  EXPECT_EQ(writer.Frames(), 2);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace pipeslam
