#include <cmath>
#include <cstdio>
#include <iostream>

#include "cli_args.h"
#include "commands.h"
#include "eval/tum_io.h"
#include "geometry/world_geometry.h"
#include "mission_runner.h"
#include "progress_bar.h"
#include "mission_setup.h"
#include "run_folder.h"
#include "world/world_loader.h"
#include "world_info.h"

namespace pipeslam {
namespace {

std::string Clock(double seconds) {
  const long s = static_cast<long>(seconds);
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
  return buf;
}

nlohmann::json StatsJson(const MissionRun& run) {
  const SimulationStats& s = run.stats;
  nlohmann::json j = {
      {"status", s.status},
      {"mission_time_s", s.mission_time_s},
      {"wall_time_s", run.wall_time_s},
      {"real_time_factor", s.mission_time_s / std::max(1e-9, run.wall_time_s)},
      {"route_length_m", s.route_length_m},
      {"creep_cycles", s.creep_cycles},
      {"imu_samples", s.imu_samples},
      {"encoder_samples", s.encoder_samples},
      {"gps_fixes", s.gps_fixes},
      {"lidar_frames", s.lidar_frames},
      {"lidar_rays", s.lidar_rays},
      {"slip_events_on_straights", s.slip_events},
      {"max_lateral_angle_deg", s.max_lateral_angle_deg},
      {"recording_bytes", run.recording_bytes},
      {"recording_records", run.recording_records}};
  nlohmann::json travelled = nlohmann::json::object();
  for (RobotId id : run.robots) travelled[RobotName(id)] = s.travelled_m[static_cast<int>(id)];
  j["travelled_m"] = travelled;
  nlohmann::json fixes = nlohmann::json::object();
  for (RobotId id : run.robots) {
    fixes[RobotName(id)] = {{"entry", s.gps_fixes_at_entry[static_cast<int>(id)]},
                            {"exit", s.gps_fixes_at_exit[static_cast<int>(id)]}};
  }
  j["gps_fixes_at_openings"] = fixes;
  j["exit_without_fix"] = s.exit_without_fix;
  if (run.robots.size() > 1) {
    j["ultrasonic"] = {{"attempts", s.range_attempts},       {"readings", s.range_readings},
                       {"from_follower", s.range_from_follower}, {"from_wall", s.range_from_wall},
                       {"outliers", s.range_outliers},       {"dropouts", s.range_dropouts},
                       {"no_echo", s.range_none},            {"line_of_sight_lost", s.line_of_sight_lost},
                       {"follower_outside_cone", s.follower_outside_cone}};
    j["broadcast"] = {{"sent", s.broadcast_sent}, {"lost", s.broadcast_lost}};
    j["separation_m"] = {{"min", s.min_separation_m}, {"max", s.max_separation_m}};
    j["d_max_m"] = {{"min_over_route", s.d_max_min_m}, {"cap", s.d_max_cap_m}};
  }
  return j;
}

// Reads --world, --out, --seed, --no-lidar, --force, --quiet, --json. World and seed are
// checked before the folder exists: bad input leaves nothing behind.
std::unique_ptr<MissionSetup> MissionSetupFromCli(const CliArgs& cli) {
  if (!cli.Positional().empty()) cli.Fail("unexpected argument '" + cli.Positional()[0] + "'");
  const auto out = cli.Value("out");
  if (!out) cli.Fail("--out DIR is required (the run folder to write)");
  const World world = LoadWorld(cli.Value("world", "kunming"));
  const std::uint64_t seed = cli.UnsignedValue("seed", 1);
  auto setup = MissionSetup::Create(ReadWorldText(world), world.source_path, *out, seed,
                                    !cli.Flag("no-lidar"), cli.Flag("force"));
  setup->quiet = cli.Flag("quiet") || cli.Flag("json");
  return setup;
}

}  // namespace

int SimulateCommand(const std::vector<std::string>& args) {
  const CliArgs cli("simulate", args, {"world", "out", "seed"},
                    {"no-lidar", "no-baseline", "force", "quiet", "json"});
  const auto setup = MissionSetupFromCli(cli);
  const World& world = setup->world;
  const WorldGeometry& geometry = *setup->geometry;
  const std::uint64_t seed = setup->seed;
  RunFolder& folder = *setup->folder;

  nlohmann::json missions = nlohmann::json::object();
  auto simulate = [&](MissionKind kind, const std::string& label) {
    MissionRequest request = setup->Request(kind, label);
    const std::string recording = "recording/" + label + ".psrec";
    ProgressBar bar(label, setup->quiet);
    request.progress = [&](double fraction, const Simulator& sim) {
      char detail[160];
      std::snprintf(detail, sizeof(detail), "chainage %.0f/%.0f m  mission %s", fraction *
                    geometry.path.Length(), geometry.path.Length(), Clock(sim.Time()).c_str());
      bar.Update(fraction, detail);
    };
    const MissionRun run = RunMission(request);
    char detail[160];
    std::snprintf(detail, sizeof(detail), "%s, mission %s in %.1f s wall (x%.0f real time)",
                  run.stats.status.c_str(), Clock(run.stats.mission_time_s).c_str(),
                  run.wall_time_s, run.stats.mission_time_s / std::max(1e-9, run.wall_time_s));
    bar.Finish(detail);
    folder.Register(recording, "recording");
    for (RobotId id : run.robots) {
      const std::string name = RobotName(id);
      WriteTum(folder.Path("truth/" + name + ".tum"), run.truth.at(id),
               "pipeslam ground truth, " + name + ", world " + world.name + ", seed " +
                   std::to_string(seed));
      folder.Register("truth/" + name + ".tum", "trajectory/truth");
      WriteTum(folder.Path("dead_reckoning/" + name + ".tum"), run.dead_reckoning.at(id),
               "pipeslam wheel+gyro dead reckoning (the controllers' estimate), " + name);
      folder.Register("dead_reckoning/" + name + ".tum", "trajectory/dead-reckoning");
    }
    missions[label] = StatsJson(run);
    return run.stats.status == "completed";
  };
  bool ok = simulate(MissionKind::kCooperative, "cooperative");
  if (!cli.Flag("no-baseline")) ok = simulate(MissionKind::kBaseline, "baseline") && ok;

  nlohmann::json summary = {{"world", world.name}, {"seed", seed}, {"missions", missions}};
  folder.WriteText("simulation.json", "report/simulation", summary.dump(2) + "\n");
  folder.WriteManifest({{"command", "simulate"},
                        {"world", WorldSummaryJson(world)},
                        {"seed", seed},
                        {"parameters", {{"lidar", !cli.Flag("no-lidar")},
                                        {"baseline", !cli.Flag("no-baseline")}}}});
  folder.WriteStatus("simulated");
  if (cli.Flag("json")) {
    std::cout << summary.dump(2) << "\n";
  } else {
    for (auto& [label, m] : missions.items()) {
      std::printf("%-12s %s: mission %s, %.1f m route, %d creep cycles, %ld LiDAR frames\n",
                  label.c_str(), m["status"].get<std::string>().c_str(),
                  Clock(m["mission_time_s"].get<double>()).c_str(),
                  m["route_length_m"].get<double>(), m["creep_cycles"].get<int>(),
                  m["lidar_frames"].get<long>());
    }
    std::printf("run folder: %s\n", folder.Root().c_str());
  }
  return ok ? 0 : 3;
}

}  // namespace pipeslam
