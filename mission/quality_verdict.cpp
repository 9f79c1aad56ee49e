#include "quality_verdict.h"

#include <cstdio>
#include <string>

namespace pipeslam {

Verdict QualityVerdict(const ReportFigures& report, bool pipe_network) {
  Verdict verdict;
  // at_most: the value must not exceed the limit; otherwise it must reach it.
  auto check = [&](const std::string& name, std::optional<double> value, double limit,
                   const char* unit, bool at_most) {
    if (!value) return;
    const bool pass = at_most ? *value <= limit : *value >= limit;
    verdict.failed += pass ? 0 : 1;
    verdict.checks.push_back({name, *value, limit, unit, at_most, pass});
  };
  const auto ape = [&](const char* method,
                       double ErrorStatistics::*figure) -> std::optional<double> {
    const auto it = report.ape.find(method);
    if (it == report.ape.end()) return std::nullopt;
    return it->second.*figure;
  };
  check("cooperative Leader APE rmse", ape("cooperative_leader", &ErrorStatistics::rmse), 1.0, "m",
        true);
  check("cooperative Leader APE max", ape("cooperative_leader", &ErrorStatistics::max), 2.0, "m",
        true);
  check("cooperative Follower APE rmse", ape("cooperative_follower", &ErrorStatistics::rmse), 1.5,
        "m", true);
  check("cooperative Follower APE max", ape("cooperative_follower", &ErrorStatistics::max), 3.0,
        "m", true);
  const auto map = report.maps.find("cooperative");
  if (map != report.maps.end()) {
    const std::optional<LocalMapQuality>& local = map->second.local;
    if (local) {
      check("map ghosting (local)", 100.0 * local->ghosting, 1.0, "%", true);
      if (pipe_network) check("map coverage (local)", 100.0 * local->coverage, 90.0, "%", false);
    }
    check("map surface rmse (global)", map->second.global.rmse_m, 0.5, "m", true);
  }
  const auto coop = report.missions.find("cooperative");
  if (coop != report.missions.end()) {
    const MissionOutcome& m = coop->second;
    check("mission reached the exit", m.status == "completed" ? 1.0 : 0.0, 1.0, "yes/no", false);
    if (m.exit_without_fix)
      check("GPS fix at the exit", *m.exit_without_fix ? 0.0 : 1.0, 1.0, "yes/no", false);
    if (m.failed_solves)
      check("failed solves", static_cast<double>(*m.failed_solves), 0.0, "", true);
  }
  verdict.pass = verdict.failed == 0 && !verdict.checks.empty();
  return verdict;
}

std::string VerdictLine(const Verdict& verdict) {
  char buffer[256];
  std::snprintf(buffer, sizeof(buffer), "quality verdict: %s (%zu checks",
                verdict.pass ? "PASS" : "FAIL", verdict.checks.size());
  std::string line = buffer;
  if (!verdict.pass) {
    line += "; failed:";
    for (const QualityCheck& c : verdict.checks) {
      if (c.pass) continue;
      if (c.unit == "yes/no") {  // a condition, not a figure: say which way it went
        line += " " + c.check + ": " + (c.value != 0.0 ? "yes" : "no") + ";";
        continue;
      }
      std::snprintf(buffer, sizeof(buffer), " %s %.4g%s %s %g%s;", c.check.c_str(), c.value,
                    c.unit.c_str(), c.at_most ? ">" : "<", c.limit, c.unit.c_str());
      line += buffer;
    }
  }
  return line + ")";
}

}  // namespace pipeslam
