// Live frames for the web stream: subscribes to the map builder's increments while a mission
// runs and, every interval of mission time, renders the newest part of the map (the points
// within window_m of the latest scan, with the mapped robot's path so far) to
// <dir>/frame_NNNNNN.png, then points <dir>/latest.json at it.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include "mapping/map_increment.h"

namespace pipeslam {

struct LiveFrameSettings {
  double interval_s = 30.0;  // mission time between frames
  double window_m = 30.0;
  int width_px = 960, height_px = 540;
  std::string title = "live";
};

class LiveFrameWriter : public MapListener {
 public:
  LiveFrameWriter(std::filesystem::path dir, LiveFrameSettings settings);
  void OnMapIncrement(const MapIncrement& increment) override;

  int Frames() const { return frames_; }
  double RenderSeconds() const { return render_s_; }
  // Files written so far, relative to dir.
  const std::vector<std::string>& Files() const { return files_; }

 private:
  void WriteFrame(double stamp_s);

  std::filesystem::path dir_;
  LiveFrameSettings settings_;
  std::vector<Eigen::Vector3f> points_;
  std::vector<Eigen::Vector3d> path_;  // centres of the increments' regions
  double last_frame_s_ = -1e300;
  int frames_ = 0;
  double render_s_ = 0.0;
  std::vector<std::string> files_;
};

}  // namespace pipeslam
