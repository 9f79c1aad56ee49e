// The wall factor's straights against a pipe whose grade changes at a junction. By default one
// line runs through both pipes (they are within axis_new_straight_rad of each other); with
// axis_gap_new_straight_m each pipe is a straight of its own, so the Leader's pitch follows
// each pipe's slope rather than their mean.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "estimator_settings.h"
#include "eval/trajectory_metrics.h"
#include "mission_runner.h"
#include "world/world_loader.h"

namespace pipeslam {
namespace {

// 25 m level, a tee, then 25 m falling 5 mrad: a change of grade half the angle that opens a
// new straight by direction alone.
const char* const kGradeChangeAtATee =
    "format: pipeslam-world/1\nname: grade\nkind: pipes\ninner_diameter_m: 0.6\n"
    "nodes:\n"
    "  - {id: O1, type: opening, at: [0, 0, -1.5]}\n"
    "  - {id: T1, type: tee, at: [25, 0, -1.5]}\n"
    "  - {id: O3, type: opening, at: [25, 6, -1.5]}\n"
    "  - {id: O2, type: opening, at: [50, 0, -1.625]}\n"
    "pipes:\n  - [O1, T1]\n  - [T1, O3]\n  - [T1, O2]\n"
    "routes:\n  - {name: main, via: [O1, T1, O2]}\n"
    "mission: {route: main}\n";

// The smoothed Leader's forward axis elevation less the truth's, averaged over the keyframes
// whose true x lies in [from, to] (mrad).
double MeanPitchErrorMrad(const MissionRun& run, double from_m, double to_m) {
  const Association pairs =
      Associate(run.truth.at(RobotId::kLeader), run.smoothed.at(RobotId::kLeader), 1e-6);
  double sum = 0.0;
  int n = 0;
  for (std::size_t i = 0; i < pairs.reference.size(); ++i) {
    const Pose3& truth = pairs.reference[i].pose;
    const Pose3& estimate = pairs.estimate[i].pose;
    if (truth.world_p_body.x() < from_m || truth.world_p_body.x() > to_m) continue;
    const auto elevation = [](const Pose3& p) {
      return std::asin((p.world_q_body * Eigen::Vector3d::UnitX()).z());
    };
    sum += elevation(estimate) - elevation(truth);
    ++n;
  }
  EXPECT_GT(n, 20) << "keyframes in [" << from_m << ", " << to_m << "]";
  return n > 0 ? 1e3 * sum / n : 0.0;
}

// The cooperative mission with the factor graph in the loop; `adjust`, when given, changes the
// world's estimator settings.
MissionRun RunWorld(const char* yaml, int seed,
                    const std::function<void(EstimatorSettings&)>& adjust = nullptr) {
  const World world = LoadWorldText(yaml, "wall.yaml");
  const WorldGeometry geometry = WorldGeometry::Build(world);
  MissionRequest r;
  r.world = &world;
  r.world_yaml = yaml;
  r.geometry = &geometry;
  r.options.seed = seed;
  r.options.kind = MissionKind::kCooperative;
  r.options.lidar = true;
  r.estimator = EstimatorKind::kFactorGraph;
  if (adjust) {
    r.estimator_settings = EstimatorSettingsFor(world);
    adjust(*r.estimator_settings);
  }
  MissionRun run = RunMission(r);
  EXPECT_EQ(run.stats.status, "completed");
  return run;
}

MissionRun RunGradeChange(std::optional<double> gap_m) {
  if (!gap_m) return RunWorld(kGradeChangeAtATee, 1);
  return RunWorld(kGradeChangeAtATee, 1,
                  [&](EstimatorSettings& e) { e.axis_gap_new_straight_m = *gap_m; });
}

TEST(WallStraights, AJunctionWhereTheGradeChangesEndsTheStraightWhenAsked) {
  const MissionRun run = RunGradeChange(1.0);
  // One straight each side of the tee (with a single line through both, the Leader's pitch is
  // held to their mean slope, a few times this bound off on each pipe).
  EXPECT_GE(run.estimator.axis_straights, 2);
  EXPECT_LT(std::abs(MeanPitchErrorMrad(run, 4.0, 19.0)), 0.5);
  EXPECT_LT(std::abs(MeanPitchErrorMrad(run, 31.0, 46.0)), 0.5);
}

// 40 m, a 90 degree elbow (radius 0.9 m), 30 m.
const char* const kOneElbow =
    "format: pipeslam-world/1\nname: elbow\nkind: pipes\ninner_diameter_m: 0.6\nbend_radius_m: "
    "0.9\n"
    "nodes:\n"
    "  - {id: O1, type: opening, at: [0, 0, -1.5]}\n"
    "  - {id: B1, type: bend, at: [40, 0, -1.5]}\n"
    "  - {id: O2, type: opening, at: [40, 30, -1.5]}\n"
    "pipes:\n  - [O1, B1]\n  - [B1, O2]\n"
    "routes:\n  - {name: main, via: [O1, B1, O2]}\n"
    "mission: {route: main}\n";

MissionRun RunElbow(bool half_sweeps) {
  return RunWorld(kOneElbow, 2, [&](EstimatorSettings& e) { e.axis_half_sweeps = half_sweeps; });
}

TEST(WallStraights, HalfSweepsCarryTheWallFactorUpToABendAndOnFromIt) {
  const MissionRun whole = RunElbow(false), halves = RunElbow(true);
  const double reach = PipeAxisFitSettings{}.max_range_m;
  // Whole sweeps only: none within the fit's range of the elbow on either side.
  EXPECT_EQ(whole.estimator.axis_half_sweeps, 0);
  EXPECT_GT(whole.estimator.axis_longest_gap_m, 2.0 * reach);
  // The halves looking away from it: the gyro alone over the elbow and a creep step or two.
  EXPECT_GT(halves.estimator.axis_half_sweeps, 0);
  EXPECT_LT(halves.estimator.axis_longest_gap_m, 0.5 * whole.estimator.axis_longest_gap_m);
  EXPECT_EQ(whole.estimator.axis_straights, 2);
  EXPECT_EQ(halves.estimator.axis_straights, 2);
}

TEST(WallStraights, ByDefaultOneLineRunsThroughAJunction) {
  const MissionRun run = RunGradeChange(std::nullopt);
  EXPECT_EQ(run.estimator.axis_straights, 1);
}

}  // namespace
}  // namespace pipeslam
