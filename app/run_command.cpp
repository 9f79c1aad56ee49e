#include <algorithm>
#include <cstdio>
#include <iostream>

#include "cli_args.h"
#include "commands.h"
#include "estimator_report.h"
#include "eval/trajectory_metrics.h"
#include "eval/tum_io.h"
#include "geometry/world_geometry.h"
#include "map_report.h"
#include "mission_runner.h"
#include "mission_setup.h"
#include "progress_bar.h"
#include "quality_verdict.h"
#include "report_sections.h"
#include "run_job.h"
#include "world/world_loader.h"
#include "world_info.h"

namespace pipeslam {

namespace {

void PrintApeRow(const std::string& label, const ErrorStatistics& a) {
  std::printf("%-30s %8.4f %8.4f %8.4f %8.4f %8.4f %8.4f\n", label.c_str(), a.rmse, a.mean,
              a.median, a.std, a.min, a.max);
}

// The APE table (every method, the ablation, the paper's table 2) and the online NEES.
void PrintApeTable(const ReportFigures& report) {
  std::printf("\n%-30s %8s %8s %8s %8s %8s %8s\n", "method (APE, m)", "rmse", "mean", "median",
              "std", "min", "max");
  for (const char* m : {"baseline", "cooperative_leader", "cooperative_follower", "baseline_online",
                        "cooperative_leader_online", "cooperative_follower_online"}) {
    if (const auto it = report.ape.find(m); it != report.ape.end()) PrintApeRow(m, it->second);
  }
  if (!report.online_nees.empty()) {
    std::printf("online window NEES (position, 1 = consistent):");
    for (const auto& [robot, n] : report.online_nees) {
      if (n.samples == 0) continue;
      std::printf(" %s %s", robot.c_str(), NeesFigures(n).c_str());
    }
    std::printf("\n");
  }
  for (const auto& [variant, robots] : report.ablation) {
    for (const auto& [robot, a] : robots) PrintApeRow("ablation " + variant + " " + robot, a);
  }
  PrintApeRow("paper: IMU fusion Odom", {0.1810, 0.1199, 0.0718, 0.1355, 0.0011, 1.5434});
  PrintApeRow("paper: cooperative (Leader)", {0.0681, 0.0472, 0.0391, 0.049, 0.0008, 0.7131});
}

// The maps against the true surface, globally and tile by tile, and the LiDAR-only peer.
void PrintMapTable(const ReportFigures& report) {
  if (!report.maps.count("cooperative")) return;
  std::printf("\n%-30s %9s %8s %8s %8s %9s %9s\n", "map (vs true surface, m)", "points", "rmse",
              "mean", "p95", "ghosting", "coverage");
  for (const char* m : {"cooperative", "baseline"}) {
    const auto it = report.maps.find(m);
    if (it == report.maps.end()) continue;
    const MapQuality& q = it->second.global;
    std::printf("%-30s %9zu %8.4f %8.4f %8.4f %8.2f%% %8.2f%%\n", m, it->second.points, q.rmse_m,
                q.mean_m, q.p95_m, 100.0 * q.ghosting, 100.0 * q.coverage);
    if (const auto& l = it->second.local) {
      const std::string label = "  local (" + std::to_string(l->tiles) + " tiles aligned)";
      std::printf("%-30s %9zu %8.4f %8s %8.4f %8.2f%% %8.2f%%\n", label.c_str(), l->measured_points,
                  l->rmse_m, "", l->p95_m, 100.0 * l->ghosting, 100.0 * l->coverage);
    }
  }
  if (const auto& icp = report.icp_peer) {
    std::printf(
        "LiDAR-only ICP (Leader): APE rmse %.3f m, max %.3f m; %ld of %zu sweeps "
        "degenerate; information along the axis on straights %.4f (median)\n",
        icp->ape.rmse, icp->ape.max, icp->degenerate_frames, icp->frames,
        icp->straight_information_along_axis_median);
  }
}

// The run's wall time, the mapping's share, the ICP peer, the peak memory; the verdict.
void PrintRunLine(const ReportFigures& report) {
  if (const auto& t = report.run_timing) {
    std::printf(
        "run %.1f s wall; mapping %.1f s of it (%.1f %%: maps while running, rebuilt, meshed)",
        t->wall_time_s, t->mapping_s, 100.0 * t->mapping_share);
    if (t->icp_peer_s)
      std::printf("; the ICP peer %.1f s beside the baseline mission", *t->icp_peer_s);
    if (t->process_peak_rss_mb) std::printf("; peak RSS %.0f MB", *t->process_peak_rss_mb);
    std::printf("\n");
  }
  if (report.verdict) std::printf("%s\n", VerdictLine(*report.verdict).c_str());
}

}  // namespace

int RunCommand(const std::vector<std::string>& args) {
  const CliArgs cli("run", args, {"world", "out", "seed"},
                    {"no-lidar", "no-images", "ablation", "pcd", "keep-sweeps", "mesh-ply", "force",
                     "quiet", "json"});
  if (!cli.Positional().empty()) cli.Fail("unexpected argument '" + cli.Positional()[0] + "'");
  const auto out = cli.Value("out");
  if (!out) cli.Fail("--out DIR is required (the run folder to write)");
  const World loaded = LoadWorld(cli.Value("world", "kunming"));
  const std::string setup_world_yaml = ReadWorldText(loaded);
  const std::string world_source = loaded.source_path;

  RunSpec spec;
  spec.world_yaml = setup_world_yaml;
  spec.world_source = world_source;
  spec.out = *out;
  spec.seed = cli.UnsignedValue("seed", 1);
  spec.lidar = !cli.Flag("no-lidar");
  spec.images = !cli.Flag("no-images");
  spec.ablation = cli.Flag("ablation");
  spec.pcd = cli.Flag("pcd");
  spec.keep_sweeps = cli.Flag("keep-sweeps");
  spec.mesh_ply = cli.Flag("mesh-ply");
  spec.overwrite = cli.Flag("force");
  const bool quiet = cli.Flag("quiet") || cli.Flag("json");
  // The two missions run side by side: one bar for both (their mean fraction), each named.
  std::unique_ptr<ProgressBar> bar;
  std::map<std::string, std::pair<double, double>> missions;  // label -> fraction, mission time
  RunHooks hooks;
  hooks.progress = [&](const std::string& label, double fraction, double mission_s) {
    missions[label] = {fraction, mission_s};
    if (!bar) bar = std::make_unique<ProgressBar>("missions", quiet);
    double sum = 0.0;
    std::string detail;
    for (const auto& [name, m] : missions) {
      sum += m.first;
      char part[96];
      std::snprintf(part, sizeof(part), "%s%s %.0f s", detail.empty() ? "" : ", ", name.c_str(),
                    m.second);
      detail += part;
    }
    bar->Update(sum / 2.0, detail);
  };
  hooks.phase = [&](const std::string& phase) {
    // A mission's map evaluation while the other may still run keeps the bar.
    if (phase == "missions" ||
        (phase.size() > 4 && phase.compare(phase.size() - 4, 4, " map") == 0))
      return;
    if (bar) bar->Finish("done");
    bar.reset();
    if (!quiet && phase == "rendering")
      std::fprintf(stderr, "rendering images and mesh tiles...\n");
  };
  const RunOutcome outcome = ExecuteRun(spec, hooks);
  const nlohmann::json& report = outcome.report;
  const bool ok = outcome.completed;
  if (cli.Flag("json")) {
    std::cout << report.dump(2) << "\n";
    return ok ? 0 : 3;
  }
  const ReportFigures figures = ReadReportFigures(report);
  PrintApeTable(figures);
  PrintMapTable(figures);
  PrintRunLine(figures);
  std::printf("run folder: %s\n", out->c_str());
  return ok ? 0 : 3;
}

}  // namespace pipeslam
