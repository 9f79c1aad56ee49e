#include <algorithm>
#include <cstdio>
#include <iostream>

#include "cli_args.h"
#include "commands.h"
#include "estimator_report.h"
#include "map_report.h"
#include "eval/trajectory_metrics.h"
#include "eval/tum_io.h"
#include "geometry/world_geometry.h"
#include "mission_runner.h"
#include "progress_bar.h"
#include "mission_setup.h"
#include "run_folder.h"
#include "run_pictures.h"
#include "live_frames.h"
#include "world/world_loader.h"
#include "world_info.h"

namespace pipeslam {

nlohmann::json StatisticsJson(const ErrorStatistics& s);

namespace {

nlohmann::json MethodJson(const std::vector<StampedPose>& truth,
                          const std::vector<StampedPose>& estimate) {
  nlohmann::json j;
  try {
    const ApeResult ape = ComputeApe(truth, estimate, Alignment::kNone);
    j["ape"] = StatisticsJson(ape.stats);
    j["rpe"] = StatisticsJson(ComputeRpe(truth, estimate, 1.0).stats);
    j["rpe"]["delta_m"] = 1.0;
  } catch (const std::invalid_argument& e) {
    j["error"] = e.what();
  }
  return j;
}

}  // namespace

int RunCommand(const std::vector<std::string>& args) {
  const CliArgs cli("run", args, {"world", "out", "seed"},
                    {"no-lidar", "no-images", "force", "quiet", "json"});
  const auto setup = MissionSetup::FromCli(cli);
  const World& world = setup->world;
  const std::uint64_t seed = setup->seed;
  RunFolder& folder = *setup->folder;

  nlohmann::json methods = nlohmann::json::object();
  nlohmann::json timing = nlohmann::json::object();
  nlohmann::json missions = nlohmann::json::object();
  nlohmann::json map = nlohmann::json::object();
  std::unique_ptr<MapEvaluation> map_evaluation;
  if (setup->lidar) map_evaluation = std::make_unique<MapEvaluation>(*setup->geometry);
  auto mission = [&](MissionKind kind, const std::string& label) {
    MissionRequest request = setup->Request(kind, label);
    request.estimator = EstimatorKind::kFactorGraph;
    if (setup->lidar) request.map = MapSettings{};
    // Live frames of the cooperative map for the web stream.
    std::unique_ptr<LiveFrameWriter> live;
    if (setup->lidar && kind == MissionKind::kCooperative && !cli.Flag("no-images")) {
      LiveFrameSettings live_settings;
      live_settings.title = world.name + " live";
      live = std::make_unique<LiveFrameWriter>(folder.Path("live"), live_settings);
      request.map_listeners.push_back(live.get());
    }
    const std::string recording = "recording/" + label + ".psrec";
    ProgressBar bar(label, setup->quiet);
    request.progress = [&](double fraction, const Simulator& sim) {
      char detail[96];
      std::snprintf(detail, sizeof(detail), "mission %.0f s", sim.Time());
      bar.Update(fraction, detail);
    };
    MissionRun run = RunMission(request);
    bar.Finish(run.stats.status);
    folder.Register(recording, "recording");
    if (live) {
      for (const std::string& frame : live->Files()) folder.Register("live/" + frame, "image/live");
      if (live->Frames() > 0) folder.Register("live/latest.json", "live");
      timing[label + "_live_frames"] = {{"frames", live->Frames()}, {"skipped", live->Skipped()},
                                        {"render_s", live->RenderSeconds()}};
    }
    for (RobotId id : run.robots) {
      const std::string name = RobotName(id);
      WriteTum(folder.Path("truth/" + name + ".tum"), run.truth.at(id), "ground truth, " + name);
      folder.Register("truth/" + name + ".tum", "trajectory/truth");
      const std::string dir = kind == MissionKind::kCooperative ? "cooperative/" : "baseline/";
      const std::string file = kind == MissionKind::kCooperative ? name : "robot";
      WriteTum(folder.Path(dir + file + ".tum"), run.smoothed.at(id), "smoothed, " + name);
      folder.Register(dir + file + ".tum", "trajectory/smoothed");
      WriteTum(folder.Path(dir + file + "_online.tum"), run.online.at(id), "online window, " + name);
      folder.Register(dir + file + "_online.tum", "trajectory/online");
      methods[kind == MissionKind::kCooperative ? "cooperative_" + name : "baseline"] =
          MethodJson(run.truth.at(id), run.smoothed.at(id));
      methods[kind == MissionKind::kCooperative ? "cooperative_" + name + "_online"
                                                : "baseline_online"] =
          MethodJson(run.truth.at(id), run.online.at(id));
    }
    timing[label] = {{"mission_time_s", run.stats.mission_time_s}, {"wall_time_s", run.wall_time_s}};
    if (map_evaluation && run.map) {
      // The baseline's map is its own sweeps placed with its own (IMU + odometry) estimate.
      const bool cooperative = kind == MissionKind::kCooperative;
      map[label] = map_evaluation->Evaluate(run, cooperative ? &folder : nullptr);
      if (cooperative) map["icp_lidar_only"] = map_evaluation->IcpPeer(run, folder);
      timing[label]["mapping_s"] = run.map_online_s + run.map_rebuild_s;
    }
    missions[label] = {{"status", run.stats.status}, {"estimator", EstimatorStatsJson(run.estimator)},
                       {"creep_cycles", run.stats.creep_cycles}};
    return run.stats.status == "completed";
  };
  bool ok = mission(MissionKind::kCooperative, "cooperative");
  ok = mission(MissionKind::kBaseline, "baseline") && ok;
  // The paper's Leader row is the cooperative method.
  methods["cooperative"] = methods["cooperative_leader"];
  nlohmann::json report = {{"world", world.name}, {"seed", seed}, {"methods", methods},
                           {"missions", missions}, {"map", map}, {"timing", timing}};
  folder.WriteText("report.json", "report", report.dump(2) + "\n");
  if (!cli.Flag("no-images")) {
    // The pictures read the files just written, as `pipeslam render` would.
    if (!setup->quiet) std::fprintf(stderr, "rendering images and mesh tiles...\n");
    report["timing"]["render"] = WriteRunPictures(folder, setup->geometry.get(), RunPicturesSettings{});
    report["timing"]["render"].erase("images");
    folder.WriteText("report.json", "report", report.dump(2) + "\n");
  }
  folder.WriteManifest({{"command", "run"}, {"world", WorldSummaryJson(world)}, {"seed", seed},
                        {"parameters", {{"lidar", !cli.Flag("no-lidar")}}}});
  if (cli.Flag("json")) {
    std::cout << report.dump(2) << "\n";
    return ok ? 0 : 3;
  }
  std::printf("\n%-30s %8s %8s %8s %8s %8s %8s\n", "method (APE, m)", "rmse", "mean", "median",
              "std", "min", "max");
  for (const char* m : {"baseline", "cooperative_leader", "cooperative_follower", "baseline_online",
                        "cooperative_leader_online", "cooperative_follower_online"}) {
    if (!methods.contains(m) || !methods[m].contains("ape")) continue;
    const auto& a = methods[m]["ape"];
    std::printf("%-30s %8.4f %8.4f %8.4f %8.4f %8.4f %8.4f\n", m, a["rmse"].get<double>(),
                a["mean"].get<double>(), a["median"].get<double>(), a["std"].get<double>(),
                a["min"].get<double>(), a["max"].get<double>());
  }
  std::printf("%-30s %8.4f %8.4f %8.4f %8.4f %8.4f %8.4f\n", "paper: IMU fusion Odom", 0.1810,
              0.1199, 0.0718, 0.1355, 0.0011, 1.5434);
  std::printf("%-30s %8.4f %8.4f %8.4f %8.4f %8.4f %8.4f\n", "paper: cooperative (Leader)", 0.0681,
              0.0472, 0.0391, 0.049, 0.0008, 0.7131);
  if (map.contains("cooperative")) {
    std::printf("\n%-30s %9s %8s %8s %8s %9s %9s\n", "map (vs true surface, m)", "points", "rmse",
                "mean", "p95", "ghosting", "coverage");
    for (const char* m : {"cooperative", "baseline"}) {
      if (!map.contains(m) || !map[m].contains("points")) continue;
      const auto& q = map[m];
      std::printf("%-30s %9zu %8.4f %8.4f %8.4f %8.2f%% %8.2f%%\n", m, q["points"].get<std::size_t>(),
                  q["surface_rmse_m"].get<double>(), q["surface_mean_m"].get<double>(),
                  q["surface_p95_m"].get<double>(), 100.0 * q["ghosting"].get<double>(),
                  100.0 * q["coverage"].get<double>());
    }
    if (map.contains("icp_lidar_only") && map["icp_lidar_only"].contains("ape")) {
      const auto& icp = map["icp_lidar_only"];
      std::printf("LiDAR-only ICP (Leader): APE rmse %.3f m, max %.3f m; %ld of %zu sweeps "
                  "degenerate; information along the axis on straights %.4f (median)\n",
                  icp["ape"]["rmse"].get<double>(), icp["ape"]["max"].get<double>(),
                  icp["degenerate_frames"].get<long>(), icp["frames"].get<std::size_t>(),
                  icp["straight_information_along_axis_median"].get<double>());
    }
  }
  std::printf("run folder: %s\n", folder.Root().c_str());
  return ok ? 0 : 3;
}

}  // namespace pipeslam
