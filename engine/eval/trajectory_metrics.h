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

// The simulator's truth (50 Hz) thinned to the poses that interpolation cannot do without:
// a pose is dropped while the interpolation (linear in position, slerp in rotation, as TruthAt
// does it) between the last kept pose and the next one reproduces it and every pose dropped
// since to within kPositionM and kRotationRad; a pose is kept at least every kMaxGapS.
// Fed in time order; Flush keeps the last pose fed.
class TruthThinner {
 public:
  static constexpr double kPositionM = 1e-4;    // a tenth of a millimetre
  static constexpr double kRotationRad = 1e-4;  // a tenth of a milliradian
  static constexpr double kMaxGapS = 1.0;
  // Appends to `kept` the poses to keep now (none or one, the one before p).
  void Add(const StampedPose& p, std::vector<StampedPose>& kept);
  void Flush(std::vector<StampedPose>& kept);

 private:
  bool Reproduces(const StampedPose& next) const;
  std::optional<StampedPose> last_;
  std::vector<StampedPose> held_;  // fed since last_, not kept (yet)
  bool held_equal_last_ = true;    // every held pose is last_'s pose, bit for bit
};

// The truth's pose at `stamp_s`: a pose at that very stamp as it is, else linear in position and
// slerp in rotation between the poses around it if they are at most `max_gap_s` apart, or the
// nearest within `max_diff_s` beyond either end; none otherwise. truth sorted by stamp.
std::optional<Pose3> TruthAt(const std::vector<StampedPose>& truth, double stamp_s,
                             double max_gap_s = 1.5, double max_diff_s = 0.01);
// TruthAt at each estimate pose's stamp, the stamps it has none for left out: the reference
// that a thinned truth gives ComputeApe and ComputeRpe, every pair at one stamp.
std::vector<StampedPose> TruthAtStamps(const std::vector<StampedPose>& truth,
                                       const std::vector<StampedPose>& estimate);

// The truth that `pipeslam eval` (and evo) need beside the estimates: TruthAt each pose of each
// estimate, at its very stamp, so that Associate pairs every one exactly, and the truth's own
// poses at least every `every_s` (the first and last included) for drawing the true path.
// Evaluated against the result, an estimate gives the APE and RPE that ComputeApe and
// ComputeRpe give against TruthAtStamps, as long as the result stays the longer of the two (the
// 1 Hz grid sees to that for keyframe-rate estimates).
std::vector<StampedPose> ThinTruth(const std::vector<StampedPose>& truth,
                                   const std::vector<const std::vector<StampedPose>*>& estimates,
                                   double every_s = 1.0);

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
