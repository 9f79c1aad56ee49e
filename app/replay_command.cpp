#include <cmath>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "cli_args.h"
#include "commands.h"
#include "eval/tum_io.h"
#include "replay.h"

namespace pipeslam {

int ReplayCommand(const std::vector<std::string>& args) {
  const CliArgs cli("replay", args, {}, {"json"});
  if (cli.Positional().size() != 1) cli.Fail("needs exactly one run folder");
  const std::filesystem::path root = cli.Positional()[0];
  nlohmann::json report = nlohmann::json::object();
  bool identical = true;
  int replayed = 0;
  for (const std::string label : {"cooperative", "baseline"}) {
    const auto recording = root / "recording" / (label + ".psrec");
    if (!std::filesystem::exists(recording)) continue;
    const ReplayResult result = ReplayIntoDeadReckoning(recording);
    ++replayed;
    for (const auto& [robot, trajectory] : result.estimates) {
      const auto live_path = root / "dead_reckoning" / (std::string(RobotName(robot)) + ".tum");
      const auto live = ReadTum(live_path);
      double max_diff = 0.0;
      const bool same_size = live.size() == trajectory.size();
      for (std::size_t i = 0; same_size && i < live.size(); ++i) {
        max_diff = std::max(max_diff, (live[i].pose.world_p_body -
                                       trajectory[i].pose.world_p_body).norm());
      }
      // TUM stores micrometres; a faithful replay agrees to that precision.
      const bool match = same_size && max_diff < 2e-6;
      identical = identical && match;
      report[label][RobotName(robot)] = {{"poses", trajectory.size()},
                                         {"live_poses", live.size()},
                                         {"max_position_difference_m", max_diff},
                                         {"identical", match}};
    }
    report[label]["records"] = result.records;
    report[label]["measurements_refused"] = result.estimator.refused.count;
  }
  if (replayed == 0) {
    throw std::runtime_error(root.string() + ": no recording/cooperative.psrec or "
                             "recording/baseline.psrec to replay");
  }
  if (cli.Flag("json")) {
    std::cout << report.dump(2) << "\n";
  } else {
    for (auto& [label, r] : report.items()) {
      for (auto& [robot, v] : r.items()) {
        if (!v.is_object()) continue;
        std::printf("%-12s %-9s %8zu poses  max |replay - live| = %.3g m  %s\n", label.c_str(),
                    robot.c_str(), v["poses"].get<std::size_t>(),
                    v["max_position_difference_m"].get<double>(),
                    v["identical"].get<bool>() ? "identical" : "DIFFERENT");
      }
    }
  }
  return identical ? 0 : 4;
}

}  // namespace pipeslam
