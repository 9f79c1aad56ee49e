// Live frames for the web stream: subscribes to the map builder's increments while a mission
// runs and, every interval of mission time, renders the newest part of the map (the points
// within window_m of the latest scan, with the mapped robot's path so far) to
// <dir>/frame_NNNNNN.png, then points <dir>/latest.json at it.
#pragma once

#include <Eigen/Core>
#include <array>
#include <chrono>
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "mapping/map_increment.h"

namespace pipeslam {

struct LiveFrameSettings {
  double interval_s = 30.0;  // mission time between frames
  // A frame is skipped while drawing has taken more than this share of the wall time since the
  // first increment: the stream must never slow the mission down noticeably.
  double max_wall_share = 0.05;
  double free_render_s = 2.0;  // drawing time allowed before the share applies (short missions)
  double window_m = 30.0;
  int width_px = 960, height_px = 540;
  std::string title = "live";
};

class LiveFrameWriter : public MapListener {
 public:
  LiveFrameWriter(std::filesystem::path dir, LiveFrameSettings settings);
  void OnMapIncrement(const MapIncrement& increment) override;
  // The mission is over: the map as it ended gets a frame (whatever the budget skipped since
  // the last one), so that the stream never stands on a stale picture. Then the points the frames
  // were drawn from are freed (a kunming mission's are some 0.1 GB).
  void Finish();

  // Told the file name of each frame once it is in place (the web stream announces it).
  void OnFrame(std::function<void(const std::string&)> callback) { on_frame_ = std::move(callback); }
  int Frames() const { return frames_; }
  int Skipped() const { return skipped_; }
  double RenderSeconds() const { return render_s_; }
  // Files written so far, relative to dir.
  const std::vector<std::string>& Files() const { return files_; }

 private:
  void WriteFrame(double stamp_s);

  std::filesystem::path dir_;
  LiveFrameSettings settings_;
  std::map<std::array<int, 3>, std::vector<Eigen::Vector3f>> cells_;  // points by 10 m cube
  std::size_t point_count_ = 0;
  std::vector<Eigen::Vector3d> path_;  // centres of the increments' regions
  std::chrono::steady_clock::time_point first_increment_;
  int skipped_ = 0;
  double last_frame_s_ = -1e300;
  double last_increment_s_ = -1e300, last_written_s_ = -1e300;
  int frames_ = 0;
  double render_s_ = 0.0;
  std::vector<std::string> files_;
  std::function<void(const std::string&)> on_frame_;
};

}  // namespace pipeslam
