#include "live_frames.h"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>

#include "core/atomic_file.h"
#include "views.h"

namespace pipeslam {

LiveFrameWriter::LiveFrameWriter(std::filesystem::path dir, LiveFrameSettings settings)
    : dir_(std::move(dir)), settings_(std::move(settings)) {}

void LiveFrameWriter::OnMapIncrement(const MapIncrement& increment) {
  points_.insert(points_.end(), increment.new_points.begin(), increment.new_points.end());
  if (!increment.new_points.empty()) {
    path_.push_back((0.5f * (increment.region_min + increment.region_max)).cast<double>());
  }
  if (increment.stamp_s - last_frame_s_ >= settings_.interval_s && !path_.empty()) {
    WriteFrame(increment.stamp_s);
    last_frame_s_ = increment.stamp_s;
  }
}

void LiveFrameWriter::WriteFrame(double stamp_s) {
  const auto start = std::chrono::steady_clock::now();
  const Eigen::Vector3f focus = path_.back().cast<float>();
  const float r2 = static_cast<float>(settings_.window_m * settings_.window_m);
  RunScene scene;
  char title[160];
  std::snprintf(title, sizeof(title), "%s, mission time %.0f s, %zu map points", settings_.title.c_str(),
                stamp_s, points_.size());
  scene.title = title;
  for (const Eigen::Vector3f& p : points_) {
    if ((p - focus).squaredNorm() <= r2) scene.map_points.push_back(p);
  }
  ViewOptions options;
  options.kind = ViewKind::kMap;
  options.width_px = settings_.width_px;
  options.height_px = settings_.height_px;
  options.coloring = MapColoring::kHeight;
  options.max_points = 400000;
  const Image image = RenderView(scene, options);
  char name[64];
  std::snprintf(name, sizeof(name), "frame_%06d.png", frames_);
  WritePng(image, dir_ / name);
  const nlohmann::json latest = {{"frame", name}, {"stamp_s", stamp_s}, {"index", frames_},
                                 {"map_points", points_.size()}};
  WriteFileAtomically(dir_ / "latest.json", latest.dump() + "\n");
  files_.push_back(name);
  ++frames_;
  render_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace pipeslam
