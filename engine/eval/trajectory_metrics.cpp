#include "eval/trajectory_metrics.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

namespace pipeslam {

ErrorStatistics ComputeStatistics(std::vector<double> errors) {
  ErrorStatistics s;
  s.count = errors.size();
  if (errors.empty()) return s;
  const double n = static_cast<double>(errors.size());
  for (double e : errors) s.sse += e * e;
  s.rmse = std::sqrt(s.sse / n);
  s.mean = std::accumulate(errors.begin(), errors.end(), 0.0) / n;
  double var = 0.0;
  for (double e : errors) var += (e - s.mean) * (e - s.mean);
  s.std = std::sqrt(var / n);  // population std, as numpy's default
  std::sort(errors.begin(), errors.end());
  s.min = errors.front();
  s.max = errors.back();
  const std::size_t mid = errors.size() / 2;
  s.median = errors.size() % 2 ? errors[mid] : 0.5 * (errors[mid - 1] + errors[mid]);
  return s;
}

namespace {

// The index of the stamp nearest t in sorted stamps (ties to the earlier); stamps non-empty.
std::size_t NearestSorted(const std::vector<double>& stamps, double t) {
  const auto it = std::lower_bound(stamps.begin(), stamps.end(), t);
  std::size_t best = std::min(static_cast<std::size_t>(it - stamps.begin()), stamps.size() - 1);
  if (best > 0 && std::abs(stamps[best - 1] - t) <= std::abs(stamps[best] - t)) --best;
  return best;
}

}  // namespace

Association Associate(const std::vector<StampedPose>& reference,
                      const std::vector<StampedPose>& estimate, double max_diff_s) {
  Association a;
  const bool reference_longer = reference.size() > estimate.size();
  const auto& shorter = reference_longer ? estimate : reference;
  const auto& longer = reference_longer ? reference : estimate;
  std::vector<double> stamps(longer.size());
  for (std::size_t i = 0; i < longer.size(); ++i) stamps[i] = longer[i].stamp_s;
  const bool sorted = std::is_sorted(stamps.begin(), stamps.end());
  for (const StampedPose& p : shorter) {
    std::size_t best = 0;
    if (sorted && !stamps.empty()) {
      best = NearestSorted(stamps, p.stamp_s);
    } else {
      double d = 1e300;
      for (std::size_t i = 0; i < stamps.size(); ++i) {
        if (std::abs(stamps[i] - p.stamp_s) < d) {
          d = std::abs(stamps[i] - p.stamp_s);
          best = i;
        }
      }
    }
    if (stamps.empty() || std::abs(stamps[best] - p.stamp_s) > max_diff_s) continue;
    if (reference_longer) {
      a.reference.push_back(longer[best]);
      a.estimate.push_back(p);
    } else {
      a.reference.push_back(p);
      a.estimate.push_back(longer[best]);
    }
  }
  return a;
}

std::optional<Similarity> Umeyama(const std::vector<Eigen::Vector3d>& estimate,
                                  const std::vector<Eigen::Vector3d>& reference, bool with_scale) {
  const std::size_t n = estimate.size();
  if (n < 3 || reference.size() != n) return std::nullopt;
  Eigen::Vector3d mean_x = Eigen::Vector3d::Zero(), mean_y = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    mean_x += estimate[i];
    mean_y += reference[i];
  }
  mean_x /= n;
  mean_y /= n;
  Eigen::Matrix3d sigma = Eigen::Matrix3d::Zero();
  double var_x = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    sigma += (reference[i] - mean_y) * (estimate[i] - mean_x).transpose();
    var_x += (estimate[i] - mean_x).squaredNorm();
  }
  sigma /= n;
  var_x /= n;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(sigma, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d d = svd.singularValues();
  // Rank below 2: the points are collinear or coincident and the rotation is undetermined.
  if (d(1) < 1e-12 * std::max(1.0, d(0)) || var_x < 1e-15) return std::nullopt;
  Eigen::Matrix3d s = Eigen::Matrix3d::Identity();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0.0) s(2, 2) = -1.0;
  Similarity t;
  t.rotation = svd.matrixU() * s * svd.matrixV().transpose();
  t.scale = with_scale ? (d.asDiagonal() * s).trace() / var_x : 1.0;
  t.translation = mean_y - t.scale * t.rotation * mean_x;
  return t;
}

namespace {

bool SamePose(const Pose3& a, const Pose3& b) {
  return a.world_p_body == b.world_p_body && a.world_q_body.coeffs() == b.world_q_body.coeffs();
}

}  // namespace

bool TruthThinner::Reproduces(const StampedPose& next) const {
  if (held_equal_last_ && SamePose(next.pose, last_->pose)) return true;  // standing still
  for (const StampedPose& h : held_) {
    const Pose3 at = InterpolateBetween(*last_, next, h.stamp_s);
    if ((at.world_p_body - h.pose.world_p_body).norm() > kPositionM ||
        at.world_q_body.angularDistance(h.pose.world_q_body) > kRotationRad) {
      return false;
    }
  }
  return true;
}

void TruthThinner::Add(const StampedPose& p, std::vector<StampedPose>& kept) {
  if (!last_) {
    last_ = p;
    kept.push_back(p);
    return;
  }
  if (!held_.empty() && (p.stamp_s - last_->stamp_s > kMaxGapS || !Reproduces(p))) {
    last_ = held_.back();
    kept.push_back(*last_);
    held_.clear();
    held_equal_last_ = true;
  }
  held_equal_last_ = held_equal_last_ && SamePose(p.pose, last_->pose);
  held_.push_back(p);
}

void TruthThinner::Flush(std::vector<StampedPose>& kept) {
  if (held_.empty()) return;
  last_ = held_.back();
  kept.push_back(*last_);
  held_.clear();
  held_equal_last_ = true;
}

std::optional<Pose3> TruthAt(const std::vector<StampedPose>& truth, double stamp_s,
                             double max_gap_s, double max_diff_s) {
  if (truth.empty()) return std::nullopt;
  const auto it = std::lower_bound(truth.begin(), truth.end(), stamp_s,
                                   [](const StampedPose& p, double t) { return p.stamp_s < t; });
  if (it != truth.end() && it->stamp_s == stamp_s) return it->pose;
  if (it == truth.begin()) {
    if (it->stamp_s - stamp_s <= max_diff_s) return it->pose;
    return std::nullopt;
  }
  if (it == truth.end()) {
    if (stamp_s - truth.back().stamp_s <= max_diff_s) return truth.back().pose;
    return std::nullopt;
  }
  const StampedPose& a = *(it - 1);
  if (it->stamp_s - a.stamp_s > max_gap_s) return std::nullopt;
  return InterpolateBetween(a, *it, stamp_s);
}

std::vector<StampedPose> TruthAtStamps(const std::vector<StampedPose>& truth,
                                       const std::vector<StampedPose>& estimate) {
  std::vector<StampedPose> out;
  out.reserve(estimate.size());
  for (const StampedPose& e : estimate) {
    if (const auto pose = TruthAt(truth, e.stamp_s)) out.push_back({e.stamp_s, *pose});
  }
  return out;
}

std::vector<StampedPose> ThinTruth(const std::vector<StampedPose>& truth,
                                   const std::vector<const std::vector<StampedPose>*>& estimates,
                                   double every_s) {
  const auto earlier = [](const StampedPose& a, const StampedPose& b) {
    return a.stamp_s < b.stamp_s;
  };
  if (!std::is_sorted(truth.begin(), truth.end(), earlier)) return truth;  // kept whole
  std::vector<StampedPose> out;
  double next_s = -1e300;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    if (truth[i].stamp_s >= next_s || i + 1 == truth.size()) {
      out.push_back(truth[i]);
      next_s = truth[i].stamp_s + every_s;
    }
  }
  for (const std::vector<StampedPose>* estimate : estimates) {
    for (StampedPose& p : TruthAtStamps(truth, *estimate)) out.push_back(std::move(p));
  }
  std::stable_sort(out.begin(), out.end(), earlier);
  // One pose a stamp (the grid's and an estimate's at one stamp are the same pose).
  out.erase(std::unique(
                out.begin(), out.end(),
                [](const StampedPose& a, const StampedPose& b) { return a.stamp_s == b.stamp_s; }),
            out.end());
  return out;
}

ApeResult ComputeApe(const std::vector<StampedPose>& reference,
                     const std::vector<StampedPose>& estimate, Alignment alignment,
                     double max_diff_s) {
  const Association a = Associate(reference, estimate, max_diff_s);
  if (a.reference.empty()) {
    throw std::invalid_argument("no matching timestamps within " + std::to_string(max_diff_s) +
                                " s between reference and estimate");
  }
  ApeResult r;
  if (alignment != Alignment::kNone) {
    std::vector<Eigen::Vector3d> x, y;
    for (std::size_t i = 0; i < a.reference.size(); ++i) {
      x.push_back(a.estimate[i].pose.world_p_body);
      y.push_back(a.reference[i].pose.world_p_body);
    }
    if (const auto t = Umeyama(x, y, alignment == Alignment::kSim3)) {
      r.alignment = *t;
    } else {
      r.warning = "alignment impossible (fewer than 3 matched poses or collinear); not aligned";
    }
  }
  for (std::size_t i = 0; i < a.reference.size(); ++i) {
    r.stamps_s.push_back(a.reference[i].stamp_s);
    r.errors_m.push_back(
        (a.reference[i].pose.world_p_body - r.alignment.Apply(a.estimate[i].pose.world_p_body)).norm());
  }
  r.stats = ComputeStatistics(r.errors_m);
  return r;
}

RpeResult ComputeRpe(const std::vector<StampedPose>& reference,
                     const std::vector<StampedPose>& estimate, double delta_m, double max_diff_s) {
  const Association a = Associate(reference, estimate, max_diff_s);
  RpeResult r;
  r.delta_m = delta_m;
  if (a.reference.size() < 2) return r;
  // Pairs (i, j): j is the first pose at least delta metres along the reference path from i.
  std::vector<double> along(a.reference.size(), 0.0);
  for (std::size_t k = 1; k < along.size(); ++k) {
    along[k] = along[k - 1] +
               (a.reference[k].pose.world_p_body - a.reference[k - 1].pose.world_p_body).norm();
  }
  std::vector<double> errors;
  std::size_t j = 0;
  for (std::size_t i = 0; i < along.size(); ++i) {
    j = std::max(j, i + 1);
    while (j < along.size() && along[j] - along[i] < delta_m) ++j;
    if (j >= along.size()) break;
    const Eigen::Isometry3d ref_ij = a.reference[i].pose.Matrix().inverse() * a.reference[j].pose.Matrix();
    const Eigen::Isometry3d est_ij = a.estimate[i].pose.Matrix().inverse() * a.estimate[j].pose.Matrix();
    errors.push_back((ref_ij.inverse() * est_ij).translation().norm());
    // evo (all_pairs off) continues from the pair's far end.
    i = j - 1;
  }
  r.stats = ComputeStatistics(errors);
  return r;
}

}  // namespace pipeslam
