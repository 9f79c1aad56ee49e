// Trajectory error as the EVO tool computes it (evo_ape / evo_rpe, TUM input):
// - association: for each stamp of the shorter trajectory, the nearest stamp of the other, kept
//   if within max_diff (0.01 s); no interpolation;
// - optional Umeyama alignment of the estimate to the reference on positions: SE(3) (`-a`) or
//   Sim(3) (`-as`);
// - APE on the translation part, RPE on the translation part between poses `delta` metres apart
//   along the reference path;
// - statistics rmse, mean, median, std (population), min, max, sse.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "core/types.h"

namespace pipeslam {

struct ErrorStatistics {
  double rmse = 0.0, mean = 0.0, median = 0.0, std = 0.0, min = 0.0, max = 0.0, sse = 0.0;
  std::size_t count = 0;
};
ErrorStatistics ComputeStatistics(std::vector<double> errors);

struct Association {
  std::vector<StampedPose> reference;  // matched pairs, in the shorter trajectory's order
  std::vector<StampedPose> estimate;
};
Association Associate(const std::vector<StampedPose>& reference,
                      const std::vector<StampedPose>& estimate, double max_diff_s = 0.01);

// The poses of a time-sorted `truth` that evaluation needs: for each pose of each estimate the
// one Associate pairs it with, and one at least every `every_s` (the first and last included) for
// drawing the true path. Evaluated against the result, an estimate gives the same APE and RPE as
// against the whole truth, as long as the result stays the longer of the two (the 1 Hz grid sees
// to that for keyframe-rate estimates). The truth is sampled at the simulator's rate, a hundred
// and more poses per second of motion; written whole it was most of a run's trajectory files.
std::vector<StampedPose> ThinTruth(const std::vector<StampedPose>& truth,
                                   const std::vector<const std::vector<StampedPose>*>& estimates,
                                   double every_s = 1.0, double max_diff_s = 0.01);

struct Similarity {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  double scale = 1.0;
  Eigen::Vector3d Apply(const Eigen::Vector3d& p) const { return scale * rotation * p + translation; }
};
// Least-squares (R, t, c) with reference ~ c R estimate + t (Umeyama 1991). nullopt when the
// points are degenerate (fewer than 3, or collinear for a rotation to be defined).
std::optional<Similarity> Umeyama(const std::vector<Eigen::Vector3d>& estimate,
                                  const std::vector<Eigen::Vector3d>& reference, bool with_scale);

enum class Alignment { kNone, kSE3, kSim3 };

struct ApeResult {
  ErrorStatistics stats;
  std::vector<double> stamps_s;
  std::vector<double> errors_m;
  Similarity alignment;
  std::string warning;  // e.g. alignment impossible (then unaligned)
};
// Throws std::invalid_argument when no stamps associate.
ApeResult ComputeApe(const std::vector<StampedPose>& reference,
                     const std::vector<StampedPose>& estimate, Alignment alignment,
                     double max_diff_s = 0.01);

struct RpeResult {
  ErrorStatistics stats;
  double delta_m = 1.0;
};
RpeResult ComputeRpe(const std::vector<StampedPose>& reference,
                     const std::vector<StampedPose>& estimate, double delta_m,
                     double max_diff_s = 0.01);

}  // namespace pipeslam
