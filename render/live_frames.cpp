#include "live_frames.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "core/atomic_file.h"
#include "views.h"

namespace pipeslam {

LiveFrameWriter::LiveFrameWriter(std::filesystem::path dir, LiveFrameSettings settings)
    : dir_(std::move(dir)), settings_(std::move(settings)) {}

namespace {

constexpr float kCell = 10.0f;

std::array<int, 3> CellOf(const Eigen::Vector3f& p) {
  return {static_cast<int>(std::floor(p.x() / kCell)), static_cast<int>(std::floor(p.y() / kCell)),
          static_cast<int>(std::floor(p.z() / kCell))};
}

}  // namespace

void LiveFrameWriter::OnMapIncrement(const MapIncrement& increment) {
  const auto now = std::chrono::steady_clock::now();
  if (point_count_ == 0 && path_.empty()) first_increment_ = now;
  for (const Eigen::Vector3f& p : increment.new_points) cells_[CellOf(p)].push_back(p);
  point_count_ += increment.new_points.size();
  if (!increment.new_points.empty()) {
    path_.push_back((0.5f * (increment.region_min + increment.region_max)).cast<double>());
    last_increment_s_ = increment.stamp_s;
  }
  if (increment.stamp_s - last_frame_s_ < settings_.interval_s || path_.empty()) return;
  const double wall_s = std::chrono::duration<double>(now - first_increment_).count();
  last_frame_s_ = increment.stamp_s;
  if (frames_ > 0 && render_s_ > std::max(settings_.free_render_s, settings_.max_wall_share * wall_s)) {
    ++skipped_;
    return;
  }
  WriteFrame(increment.stamp_s);
}

void LiveFrameWriter::Finish() {
  if (!path_.empty() && last_increment_s_ > last_written_s_) WriteFrame(last_increment_s_);
  // The last frame is written: the points it was drawn from are not needed again.
  decltype(cells_)().swap(cells_);
  decltype(path_)().swap(path_);
}

void LiveFrameWriter::WriteFrame(double stamp_s) {
  last_written_s_ = stamp_s;
  const auto start = std::chrono::steady_clock::now();
  const Eigen::Vector3f focus = path_.back().cast<float>();
  const float r2 = static_cast<float>(settings_.window_m * settings_.window_m);
  RunScene scene;
  char title[160];
  std::snprintf(title, sizeof(title), "%s, mission time %.0f s, %zu map points", settings_.title.c_str(),
                stamp_s, point_count_);
  scene.title = title;
  const std::array<int, 3> c = CellOf(focus);
  const int reach = static_cast<int>(std::ceil(settings_.window_m / kCell));
  for (int dx = -reach; dx <= reach; ++dx) {
    for (int dy = -reach; dy <= reach; ++dy) {
      for (int dz = -reach; dz <= reach; ++dz) {
        const auto it = cells_.find({c[0] + dx, c[1] + dy, c[2] + dz});
        if (it == cells_.end()) continue;
        for (const Eigen::Vector3f& p : it->second) {
          if ((p - focus).squaredNorm() <= r2) scene.map_points.push_back(p);
        }
      }
    }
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
                                 {"map_points", point_count_}};
  WriteFileAtomically(dir_ / "latest.json", latest.dump() + "\n");
  files_.push_back(name);
  ++frames_;
  if (on_frame_) on_frame_(name);
  render_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace pipeslam
