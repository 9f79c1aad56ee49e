// The run's quality verdict against its limits: a run like kunming's before the accuracy work
// (32 m, a 96.6 % ghosted map) fails on exactly those checks; a good one passes; a run without
// a map is judged on what it has.
#include "quality_verdict.h"

#include <gtest/gtest.h>

#include <set>
#include <string>

namespace pipeslam {
namespace {

ReportFigures Report(double leader_rmse, double leader_max, double ghosting, double coverage) {
  ReportFigures r;
  r.ape["cooperative_leader"].rmse = leader_rmse;
  r.ape["cooperative_leader"].max = leader_max;
  r.ape["cooperative_follower"].rmse = 0.9 * leader_rmse;
  r.ape["cooperative_follower"].max = leader_max;
  MapFigures& map = r.maps["cooperative"];
  map.global.rmse_m = 0.12;
  map.local = LocalMapQuality{};
  map.local->ghosting = ghosting;
  map.local->coverage = coverage;
  r.missions["cooperative"] = {"completed", false, 0};
  return r;
}

std::set<std::string> Failed(const Verdict& verdict) {
  std::set<std::string> out;
  for (const QualityCheck& c : verdict.checks) {
    if (!c.pass) out.insert(c.check);
  }
  return out;
}

TEST(QualityVerdict, AFailedRunIsFlaggedOnTheFiguresThatFail) {
  const Verdict bad = QualityVerdict(Report(32.07, 66.5, 0.966, 0.026), true);
  EXPECT_FALSE(bad.pass);
  EXPECT_EQ(Failed(bad), (std::set<std::string>{"cooperative Leader APE rmse", "cooperative Leader APE max",
                                                "cooperative Follower APE rmse", "cooperative Follower APE max",
                                                "map ghosting (local)", "map coverage (local)"}));
  EXPECT_EQ(bad.failed, 6);
  const Verdict good = QualityVerdict(Report(0.228, 0.362, 0.0036, 0.9945), true);
  EXPECT_TRUE(good.pass) << VerdictLine(good);
  EXPECT_EQ(good.checks.size(), 10u);
}

// The terminal's line names each failed check with its figure; a yes/no check reads as one.
TEST(QualityVerdict, TheLineNamesWhatFailed) {
  EXPECT_EQ(VerdictLine(QualityVerdict(Report(0.228, 0.362, 0.0036, 0.9945), true)),
            "quality verdict: PASS (10 checks)");
  ReportFigures report = Report(1.5, 0.362, 0.0036, 0.9945);
  report.missions["cooperative"].exit_without_fix = true;
  EXPECT_EQ(VerdictLine(QualityVerdict(report, true)),
            "quality verdict: FAIL (10 checks; failed: cooperative Leader APE rmse 1.5m > 1m; "
            "GPS fix at the exit: no;)");
}

TEST(QualityVerdict, LimitsAreInclusiveAndARoomHasNoCoverageLimit) {
  // On the limits: 1.0 m and 2.0 m pass, 90 % coverage passes; 1 % ghosting passes.
  EXPECT_TRUE(QualityVerdict(Report(1.0, 2.0, 0.01, 0.90), true).pass);
  EXPECT_FALSE(QualityVerdict(Report(1.0001, 2.0, 0.01, 0.90), true).pass);
  // A room: most of its walls stay out of the LiDAR's sight, so coverage is not judged.
  const Verdict room = QualityVerdict(Report(0.02, 0.05, 0.005, 0.72), false);
  EXPECT_TRUE(room.pass);
  EXPECT_EQ(room.checks.size(), 9u);
}

TEST(QualityVerdict, ARunWithoutAMapOrAFixIsJudgedOnWhatItHas) {
  ReportFigures report = Report(0.3, 0.5, 0.0, 1.0);
  report.maps.clear();
  report.missions["cooperative"].exit_without_fix = true;
  const Verdict v = QualityVerdict(report, true);
  EXPECT_EQ(Failed(v), (std::set<std::string>{"GPS fix at the exit"}));
  EXPECT_EQ(v.checks.size(), 7u);
  EXPECT_FALSE(QualityVerdict(ReportFigures{}, true).pass) << "nothing to judge is no pass";
}

}  // namespace
}  // namespace pipeslam
