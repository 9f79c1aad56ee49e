// A run's quality verdict: its figures against limits an operator can read, so that a failed
// result (kunming's 32 m against the paper's 0.068 m, a 96.6 % ghosted map) is flagged rather
// than listed as a plain "finished". The limits are the product's acceptance for a 4 km network
// (DESIGN.md's figures, issue 14): the Leader's smoothed APE rmse within 1 m and its largest
// error within 2 m, the Follower within 1.5x of those, the map locally sharp (ghosting under
// 1 %, the true wall within 5 cm over 90 % of it) and globally within 0.5 m of the true
// surface, the mission at the exit with GPS fixes there, no failed solve.
#pragma once

#include <string>

#include "report_sections.h"

namespace pipeslam {

// The verdict on a report's figures (ReadReportFigures); "pass" needs at least one check.
// Checks whose figure the report lacks (no LiDAR: no map) are left out. The coverage limit is a
// pipe's (the LiDAR sees all of a bore); in a room much of the walls stays out of sight.
Verdict QualityVerdict(const ReportFigures& report, bool pipe_network);

// One line for the terminal: "quality verdict: PASS (10 checks)", or FAIL with each failed
// check, its figure against its limit ("... 1.2 m > 1 m;"), a yes/no check as "name: no;".
std::string VerdictLine(const Verdict& verdict);

}  // namespace pipeslam
