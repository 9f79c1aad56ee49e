#include "quality_verdict.h"

#include <cstdio>
#include <string>

namespace pipeslam {
namespace {

const nlohmann::json* Find(const nlohmann::json& j, std::initializer_list<const char*> path) {
  const nlohmann::json* at = &j;
  for (const char* key : path) {
    if (!at->is_object() || !at->contains(key)) return nullptr;
    at = &(*at)[key];
  }
  return at;
}

}  // namespace

nlohmann::json QualityVerdict(const nlohmann::json& report, bool pipe_network) {
  nlohmann::json checks = nlohmann::json::array();
  int failed = 0;
  // at_most: the value must not exceed the limit; otherwise it must reach it.
  auto check = [&](const std::string& name, const nlohmann::json* value, double limit, const char* unit,
                   bool at_most, double scale = 1.0) {
    if (value == nullptr || !value->is_number()) return;
    const double v = value->get<double>() * scale;
    const bool pass = at_most ? v <= limit : v >= limit;
    failed += pass ? 0 : 1;
    checks.push_back({{"check", name}, {"value", v}, {"limit", limit}, {"unit", unit},
                      {"at_most", at_most}, {"pass", pass}});
  };
  const nlohmann::json& m = report.value("methods", nlohmann::json::object());
  check("cooperative Leader APE rmse", Find(m, {"cooperative_leader", "ape", "rmse"}), 1.0, "m", true);
  check("cooperative Leader APE max", Find(m, {"cooperative_leader", "ape", "max"}), 2.0, "m", true);
  check("cooperative Follower APE rmse", Find(m, {"cooperative_follower", "ape", "rmse"}), 1.5, "m", true);
  check("cooperative Follower APE max", Find(m, {"cooperative_follower", "ape", "max"}), 3.0, "m", true);
  const nlohmann::json& map = report.value("map", nlohmann::json::object());
  check("map ghosting (local)", Find(map, {"cooperative", "local", "ghosting"}), 1.0, "%", true, 100.0);
  if (pipe_network) {
    check("map coverage (local)", Find(map, {"cooperative", "local", "coverage"}), 90.0, "%", false, 100.0);
  }
  check("map surface rmse (global)", Find(map, {"cooperative", "surface_rmse_m"}), 0.5, "m", true);
  const nlohmann::json* coop = Find(report, {"missions", "cooperative"});
  if (coop != nullptr && coop->is_object()) {
    const nlohmann::json completed = coop->value("status", std::string()) == "completed" ? 1 : 0;
    check("mission reached the exit", &completed, 1.0, "yes/no", false);
    if (coop->contains("exit_without_fix")) {
      const nlohmann::json fix = (*coop)["exit_without_fix"].get<bool>() ? 0 : 1;
      check("GPS fix at the exit", &fix, 1.0, "yes/no", false);
    }
    check("failed solves", Find(*coop, {"estimator", "failed_solves"}), 0.0, "", true);
  }
  return {{"pass", failed == 0 && !checks.empty()}, {"failed", failed}, {"checks", checks}};
}

std::string VerdictLine(const nlohmann::json& verdict) {
  char buffer[256];
  std::snprintf(buffer, sizeof(buffer), "quality verdict: %s (%zu checks",
                verdict["pass"].get<bool>() ? "PASS" : "FAIL", verdict["checks"].size());
  std::string line = buffer;
  if (!verdict["pass"].get<bool>()) {
    line += "; failed:";
    for (const auto& c : verdict["checks"]) {
      if (c["pass"].get<bool>()) continue;
      const std::string name = c["check"].get<std::string>(), unit = c["unit"].get<std::string>();
      if (unit == "yes/no") {  // a condition, not a figure: say which way it went
        line += " " + name + ": " + (c["value"].get<double>() != 0.0 ? "yes" : "no") + ";";
        continue;
      }
      std::snprintf(buffer, sizeof(buffer), " %s %.4g%s %s %g%s;", name.c_str(), c["value"].get<double>(),
                    unit.c_str(), c["at_most"].get<bool>() ? ">" : "<", c["limit"].get<double>(), unit.c_str());
      line += buffer;
    }
  }
  return line + ")";
}

}  // namespace pipeslam
