#include "eval/tum_io.h"

#include <cmath>
#include <cstdio>
#include <charconv>
#include <fstream>
#include <iterator>
#include <string_view>
#include <sstream>
#include <stdexcept>

#include "core/atomic_file.h"

namespace pipeslam {

bool AddsToTrajectory(const StampedPose& last_kept, const StampedPose& p) {
  return (p.pose.world_p_body - last_kept.pose.world_p_body).norm() > 1e-4 ||
         p.pose.world_q_body.angularDistance(last_kept.pose.world_q_body) > 1e-4 ||
         p.stamp_s - last_kept.stamp_s >= 1.0;
}

std::vector<StampedPose> DropStationaryRepeats(const std::vector<StampedPose>& poses) {
  std::vector<StampedPose> out;
  for (const auto& p : poses) {
    if (out.empty() || AddsToTrajectory(out.back(), p)) out.push_back(p);
  }
  return out;
}

std::vector<StampedPose> ReadTum(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path.string() + ": cannot open for reading");
  // Whole file, then std::from_chars: ground truth at 100 Hz over a 4 km mission is 60 MB, which
  // a stream per line parses ten times slower.
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::vector<StampedPose> poses;
  int line_no = 0;
  std::size_t at = 0;
  while (at < text.size()) {
    std::size_t end = text.find('\n', at);
    if (end == std::string::npos) end = text.size();
    ++line_no;
    const char* p = text.data() + at;
    const char* const line_end = text.data() + end;
    const std::string_view line(p, static_cast<std::size_t>(line_end - p));
    at = end + 1;
    auto skip_space = [&] {
      while (p < line_end && (*p == ' ' || *p == '\t' || *p == '\r')) ++p;
    };
    skip_space();
    if (p == line_end || *p == '#') continue;
    double v[8];
    for (int i = 0; i < 8; ++i) {
      skip_space();
      const auto [next, ec] = std::from_chars(p, line_end, v[i]);
      const bool separated = next == line_end || *next == ' ' || *next == '\t' || *next == '\r';
      if (ec != std::errc() || !separated || !std::isfinite(v[i])) {
        throw std::runtime_error(path.string() + ":" + std::to_string(line_no) +
                                 ": expected 8 numbers 't tx ty tz qx qy qz qw', got '" +
                                 std::string(line) + "'");
      }
      p = next;
    }
    skip_space();
    if (p != line_end) {
      throw std::runtime_error(path.string() + ":" + std::to_string(line_no) +
                               ": more than 8 columns");
    }
    // Squared errors of positions beyond 1e7 m (10 000 km) overflow statistics to inf.
    for (int i = 1; i <= 3; ++i) {
      if (std::abs(v[i]) > 1e7) {
        throw std::runtime_error(path.string() + ":" + std::to_string(line_no) +
                                 ": position beyond 10 000 km of the origin");
      }
    }
    StampedPose pose;
    pose.stamp_s = v[0];
    pose.pose.world_p_body = {v[1], v[2], v[3]};
    Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
    if (std::abs(q.norm() - 1.0) > 1e-3) {
      throw std::runtime_error(path.string() + ":" + std::to_string(line_no) +
                               ": quaternion is not unit length (norm " +
                               std::to_string(q.norm()) + ")");
    }
    pose.pose.world_q_body = q.normalized();
    poses.push_back(pose);
  }
  return poses;
}

void WriteTum(const std::filesystem::path& path, const std::vector<StampedPose>& poses,
              const std::string& comment) {
  std::string text;
  text.reserve(poses.size() * 96 + 128);
  if (!comment.empty()) text += "# " + comment + "\n";
  text += "# t tx ty tz qx qy qz qw\n";
  char buf[256];
  for (const auto& p : poses) {
    const auto& t = p.pose.world_p_body;
    const auto& q = p.pose.world_q_body;
    const int n = std::snprintf(buf, sizeof(buf), "%.6f %.6f %.6f %.6f %.9f %.9f %.9f %.9f\n",
                                p.stamp_s, t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w());
    text.append(buf, n);
  }
  WriteFileAtomically(path, text);
}

}  // namespace pipeslam
