#include "mapping/shaped_trajectory.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "estimation/factors/rotation_jacobians.h"  // QuaternionExp

namespace pipeslam {
namespace {

// Samples this close around a window's ends keep a stamp at its edge bracketed (ticks come at
// 50 Hz); a wider gap between two samples is motion that was not kept.
constexpr double kMarginS = 0.1;
constexpr double kMaxGapS = 0.5;
// A shape this far from its keyframes is not the same robot's motion (a wrong recording, a
// wheel that slipped through a whole interval): the interval is interpolated linearly.
constexpr double kMaxCorrectionRad = 0.1;
constexpr double kMaxCorrectionM = 0.2;

bool ByStamp(const StampedPose& p, double t) { return p.stamp_s < t; }

// The first keyframe after stamp_s (end() if none).
std::vector<StampedPose>::const_iterator After(const std::vector<StampedPose>& keyframes,
                                               double stamp_s) {
  return std::upper_bound(keyframes.begin(), keyframes.end(), stamp_s,
                          [](double t, const StampedPose& p) { return t < p.stamp_s; });
}

}  // namespace

ShapedTrajectory::ShapedTrajectory(RobotId robot, const RobotCalibration& calibration)
    : robot_(robot), metres_per_tick_(calibration.MetresPerTick()) {}

void ShapedTrajectory::SetKeyframes(std::vector<StampedPose> keyframes) {
  if (keyframes.empty()) throw std::invalid_argument("a shaped trajectory needs keyframes");
  keyframes_ = std::move(keyframes);
  interval_ = Interval{};
}

void ShapedTrajectory::KeepOnlyAround(std::vector<std::pair<double, double>> spans_s) {
  if (keyframes_.empty()) throw std::logic_error("KeepOnlyAround() before SetKeyframes()");
  keep_all_ = false;
  keep_.clear();
  for (const auto& [from, to] : spans_s) {
    // From the keyframe at or before the span's start to the one at or after its end.
    auto a = After(keyframes_, from);
    if (a != keyframes_.begin()) --a;
    auto b = std::lower_bound(keyframes_.begin(), keyframes_.end(), to, ByStamp);
    if (b == keyframes_.end()) --b;
    keep_.emplace_back(std::min(a->stamp_s, from) - kMarginS, std::max(b->stamp_s, to) + kMarginS);
  }
  std::sort(keep_.begin(), keep_.end());
  std::vector<std::pair<double, double>> merged;
  for (const auto& w : keep_) {
    if (!merged.empty() && w.first <= merged.back().second) {
      merged.back().second = std::max(merged.back().second, w.second);
    } else {
      merged.push_back(w);
    }
  }
  keep_ = std::move(merged);
}

bool ShapedTrajectory::Wanted(double stamp_s) const {
  if (keep_all_) return true;
  const auto it =
      std::upper_bound(keep_.begin(), keep_.end(), stamp_s,
                       [](double t, const std::pair<double, double>& w) { return t < w.first; });
  return it != keep_.begin() && stamp_s <= std::prev(it)->second;
}

void ShapedTrajectory::IntegrateGyroTo(double stamp_s) {
  if (!last_imu_ || stamp_s <= imu_until_s_) return;
  const double from = std::max(imu_until_s_, last_imu_->stamp_s);
  if (stamp_s > from) {
    rotation_ = (rotation_ * QuaternionExp(last_imu_->gyro_rad_s.cast<double>() * (stamp_s - from)))
                    .normalized();
  }
  imu_until_s_ = stamp_s;
}

void ShapedTrajectory::OnImu(RobotId robot, const ImuSample& sample) {
  if (robot != robot_) return;
  IntegrateGyroTo(sample.stamp_s);
  last_imu_ = sample;
  imu_until_s_ = sample.stamp_s;
}

void ShapedTrajectory::OnWheelTicks(RobotId robot, const WheelTicks& ticks) {
  if (robot != robot_) return;
  const Eigen::Quaterniond before = rotation_;
  IntegrateGyroTo(ticks.stamp_s);
  if (last_ticks_) {
    const double d = 0.5 * metres_per_tick_ *
                     static_cast<double>((ticks.left_ticks - last_ticks_->left_ticks) +
                                         (ticks.right_ticks - last_ticks_->right_ticks));
    // The tick's travel along the heading halfway through it, as the estimator integrates it.
    const Eigen::Quaterniond mid = before.slerp(0.5, rotation_);
    position_ += mid * Eigen::Vector3d(d, 0.0, 0.0);
    travel_m_ += std::abs(d);
  }
  last_ticks_ = ticks;
  heard_until_s_ = std::max(heard_until_s_, ticks.stamp_s);
  if (Wanted(ticks.stamp_s)) {
    samples_.push_back({ticks.stamp_s, travel_m_, rotation_.cast<float>(), position_});
  }
}

bool ShapedTrajectory::Complete(double stamp_s) const {
  if (finished_) return true;
  const auto after = std::lower_bound(keyframes_.begin(), keyframes_.end(), stamp_s, ByStamp);
  const double needed = after == keyframes_.end() ? stamp_s : after->stamp_s;
  return heard_until_s_ >= needed;
}

void ShapedTrajectory::ForgetBefore(double stamp_s) {
  if (keyframes_.empty()) return;
  auto k = After(keyframes_, stamp_s);
  if (k != keyframes_.begin()) --k;
  const double cut = std::min(k->stamp_s, stamp_s) - kMarginS;
  while (first_ < samples_.size() && samples_[first_].stamp_s < cut) ++first_;
  if (first_ > 4096 && first_ * 2 > samples_.size()) {
    samples_.erase(samples_.begin(), samples_.begin() + static_cast<std::ptrdiff_t>(first_));
    first_ = 0;
  }
}

std::optional<ShapedTrajectory::Sample> ShapedTrajectory::MotionAt(double stamp_s) const {
  const auto begin = samples_.begin() + static_cast<std::ptrdiff_t>(first_);
  const auto it = std::lower_bound(begin, samples_.end(), stamp_s,
                                   [](const Sample& s, double t) { return s.stamp_s < t; });
  if (it == samples_.end()) return std::nullopt;
  if (it->stamp_s == stamp_s) return *it;
  if (it == begin) return std::nullopt;
  const Sample& a = *std::prev(it);
  const Sample& b = *it;
  if (b.stamp_s - a.stamp_s > kMaxGapS) return std::nullopt;
  const double f = (stamp_s - a.stamp_s) / (b.stamp_s - a.stamp_s);
  return Sample{stamp_s, a.travel_m + f * (b.travel_m - a.travel_m),
                a.q.slerp(static_cast<float>(f), b.q), a.p + f * (b.p - a.p)};
}

const ShapedTrajectory::Interval& ShapedTrajectory::IntervalAt(std::size_t j) const {
  if (interval_.j == j && interval_.first == first_ && interval_.count == samples_.size()) {
    return interval_;
  }
  Interval& iv = interval_;
  iv = Interval{};
  iv.j = j;
  iv.first = first_;
  iv.count = samples_.size();
  const StampedPose& ki = keyframes_[j - 1];
  const StampedPose& kj = keyframes_[j];
  const std::optional<Sample> mi = MotionAt(ki.stamp_s);
  const std::optional<Sample> mj = MotionAt(kj.stamp_s);
  if (!mi || !mj) return iv;
  // The motion from keyframe i to keyframe j, in i's body frame, against the keyframes.
  iv.motion_q_inv = mi->q.cast<double>().conjugate();
  iv.motion_p = mi->p;
  iv.travel_i_m = mi->travel_m;
  const Eigen::Quaterniond dq_j = iv.motion_q_inv * mj->q.cast<double>();
  const Eigen::Vector3d dp_j = iv.motion_q_inv * (mj->p - mi->p);
  const Eigen::Quaterniond& Ri = ki.pose.world_q_body;
  iv.correction = kj.pose.world_q_body * (Ri * dq_j).conjugate();
  iv.miss = kj.pose.world_p_body - (ki.pose.world_p_body + Ri * dp_j);
  iv.travel_m = mj->travel_m - mi->travel_m;
  iv.shaped = Eigen::AngleAxisd(iv.correction).angle() <= kMaxCorrectionRad &&
              iv.miss.norm() <= kMaxCorrectionM + 0.1 * dp_j.norm();
  return iv;
}

Pose3 ShapedTrajectory::PoseAt(double stamp_s) const {
  if (keyframes_.empty()) throw std::logic_error("PoseAt() before SetKeyframes()");
  const auto it = After(keyframes_, stamp_s);
  if (it == keyframes_.begin()) return keyframes_.front().pose;
  if (it == keyframes_.end()) return keyframes_.back().pose;
  const StampedPose& ki = *std::prev(it);
  const StampedPose& kj = *it;
  if (stamp_s == ki.stamp_s) return ki.pose;
  const Interval& iv = IntervalAt(static_cast<std::size_t>(it - keyframes_.begin()));
  const std::optional<Sample> mt = iv.shaped ? MotionAt(stamp_s) : std::nullopt;
  if (!mt) {
    ++linear_;
    return InterpolateBetween(ki, kj, stamp_s);
  }
  const Eigen::Quaterniond dq_t = iv.motion_q_inv * mt->q.cast<double>();
  const Eigen::Vector3d dp_t = iv.motion_q_inv * (mt->p - iv.motion_p);
  const double alpha = (stamp_s - ki.stamp_s) / (kj.stamp_s - ki.stamp_s);
  const double beta = iv.travel_m > 1e-6
                          ? std::clamp((mt->travel_m - iv.travel_i_m) / iv.travel_m, 0.0, 1.0)
                          : alpha;
  const Eigen::Quaterniond& Ri = ki.pose.world_q_body;
  Pose3 pose;
  pose.world_q_body =
      (Eigen::Quaterniond::Identity().slerp(alpha, iv.correction) * Ri * dq_t).normalized();
  pose.world_p_body = ki.pose.world_p_body + Ri * dp_t + beta * iv.miss;
  ++shaped_;
  return pose;
}

}  // namespace pipeslam
