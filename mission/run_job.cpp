#include "run_job.h"

#include <sys/resource.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <exception>
#include <future>
#include <thread>

#include "core/thread_priority.h"
#include "estimator_report.h"
#include "eval/trajectory_metrics.h"
#include "eval/tum_io.h"
#include "live_frames.h"
#include "map_report.h"
#include "mission_setup.h"
#include "quality_verdict.h"
#include "replay.h"
#include "run_folder.h"
#include "run_pictures.h"
#include "world_info.h"

namespace pipeslam {

namespace {

// The same cooperative recording through the estimator as the paper has it and with the exit
// fix; the live run is the third row (with the wall factor when the Leader's LiDAR was on).
nlohmann::json RunAblation(const std::filesystem::path& recording, const nlohmann::json& methods,
                           bool lidar) {
  nlohmann::json out = nlohmann::json::object();
  const std::pair<const char*, std::function<void(EstimatorSettings&)>> variants[] = {
      {"paper",
       [](EstimatorSettings& s) {
         s.wall_factor = false;
         s.gps_max_travel_m = 50.0;  // the entry's fixes only
       }},
      {"exit_fix", [](EstimatorSettings& s) { s.wall_factor = false; }}};
  for (const auto& [name, adjust] : variants) {
    const ReplayResult r = ReplayIntoFactorGraph(recording, adjust);
    for (RobotId id : {RobotId::kLeader, RobotId::kFollower}) {
      if (!r.estimates.count(id) || !r.truth.count(id)) continue;
      out[name][RobotName(id)] = TrajectoryErrorJson(r.truth.at(id), r.estimates.at(id));
    }
  }
  if (lidar) {
    for (const char* robot : {"leader", "follower"}) {
      out["wall"][robot] = methods.at(std::string("cooperative_") + robot);
    }
  }
  return out;
}

}  // namespace

namespace {

// The caller's hooks, called one at a time (the two missions run on two threads).
RunHooks SerialHooks(const RunHooks& hooks, std::mutex& m) {
  RunHooks serial;
  if (hooks.progress)
    serial.progress = [&](const std::string& l, double f, double t) {
      const std::lock_guard g(m);
      hooks.progress(l, f, t);
    };
  if (hooks.observer)
    serial.observer = [&](const std::string& l, const MissionSnapshot& s) {
      const std::lock_guard g(m);
      return hooks.observer(l, s);
    };
  if (hooks.live_frame)
    serial.live_frame = [&](const std::string& f) {
      const std::lock_guard g(m);
      hooks.live_frame(f);
    };
  if (hooks.phase)
    serial.phase = [&](const std::string& p) {
      const std::lock_guard g(m);
      hooks.phase(p);
    };
  return serial;
}

// What the two missions of a run share while they run side by side: each writes its own files;
// their figures are merged under `results`.
struct Missions {
  Missions(const RunSpec& s, MissionSetup* m, const RunHooks& hooks)
      : spec(s), setup(*m), folder(*m->folder), serial(SerialHooks(hooks, hook_mutex)) {
    if (setup.lidar) {
      map_evaluation =
          std::make_unique<MapEvaluation>(*setup.geometry, setup.world.kind == World::Kind::kPipes);
    }
  }
  const RunSpec& spec;
  MissionSetup& setup;
  RunFolder& folder;
  std::mutex results, hook_mutex;
  // The baseline's map is rebuilt and checked once the cooperative mission has ended with its
  // own (MissionRequest::before_map): one map at a time, and none beside the cooperative
  // mission still running (the baseline ends first, and the two together were the run's peak).
  std::promise<void> cooperative_ended;
  std::shared_future<void> cooperative_ended_seen = cooperative_ended.get_future().share();
  RunHooks serial;
  std::atomic<bool> cancelled{false};
  std::unique_ptr<MapEvaluation> map_evaluation;
  // The LiDAR-only peer registers the cooperative mission's sweeps on a third thread while
  // that mission runs.
  std::unique_ptr<IcpPeerWorker> icp_peer;
  std::vector<StampedPose> icp_truth;
  nlohmann::json methods = nlohmann::json::object();
  nlohmann::json timing = nlohmann::json::object();
  nlohmann::json missions = nlohmann::json::object();
  nlohmann::json map = nlohmann::json::object();
};

// The request for one mission: the factor graph, the map with LiDAR, the live frames.
MissionRequest RequestFor(Missions& m, MissionKind kind, const std::string& label,
                          std::unique_ptr<LiveFrameWriter>& live) {
  const MissionSetup* setup = &m.setup;
  const RunSpec& spec = m.spec;
  const World& world = m.setup.world;
  RunFolder& folder = m.folder;
  RunHooks& serial = m.serial;
  std::atomic<bool>& cancelled = m.cancelled;
  MissionRequest request = setup->Request(kind, label);
  request.estimator = EstimatorKind::kFactorGraph;
  if (kind == MissionKind::kBaseline) {
    request.before_map = [ended = m.cooperative_ended_seen] { ended.wait(); };
    // Its map waits for the cooperative mission's end anyway: until then its smoothing yields
    // more to the cooperative mission's own smoothing, map and mesh.
    request.after_mission = [] {
      LowerThisThreadsPriority(kWaitingComparisonNice - kComparisonNice);
    };
  }
  if (setup->lidar) {
    request.map = MapSettings{};
    // The baseline's map is only evaluated (its points against the true surface), with its
    // final poses: mapped once, at the end, and without an OctoMap (nothing reads one).
    if (kind == MissionKind::kBaseline) {
      request.map->map_while_running = false;
      request.map->octomap_every_n_scans = 0;
      // Its sweeps serve that map alone: kept aside until it is built, not in the recording.
      if (!spec.keep_sweeps) request.sweep_spool = folder.Path("recording/baseline.sweeps.spool");
    }
  }
  request.icp_peer = setup->lidar && kind == MissionKind::kCooperative;
  // Live frames of the cooperative map for the web stream.
  if (setup->lidar && kind == MissionKind::kCooperative && spec.images) {
    LiveFrameSettings live_settings;
    live_settings.title = world.name + " live";
    live = std::make_unique<LiveFrameWriter>(folder.Path("live"), live_settings);
    if (serial.live_frame)
      live->OnFrame([&](const std::string& f) { serial.live_frame("live/" + f); });
    request.map_listeners.push_back(live.get());
  }
  if (serial.progress) {
    request.progress = [&](double fraction, const Simulator& sim) {
      serial.progress(label, fraction, sim.Time());
    };
  }
  // Either mission stops at its next snapshot once the other failed or the run was cancelled.
  request.observer = [&](const MissionSnapshot& s) {
    return !cancelled && (!serial.observer || serial.observer(label, s));
  };
  return request;
}

// Each robot's trajectories (truth, smoothed, online) written and evaluated.
void RecordTrajectories(RunFolder& folder, const MissionRun& run, MissionKind kind,
                        nlohmann::json& my_methods, nlohmann::json& mission) {
  for (RobotId id : run.robots) {
    const std::string name = RobotName(id);
    // The truth at the estimates' stamps and 1 Hz: what `pipeslam eval` and the review need.
    WriteTum(folder.Path("truth/" + name + ".tum"),
             ThinTruth(run.truth.at(id), {&run.smoothed.at(id), &run.online.at(id)}),
             "ground truth, " + name + " (at the estimates' stamps and 1 Hz)");
    folder.Register("truth/" + name + ".tum", "trajectory/truth");
    const std::string dir = kind == MissionKind::kCooperative ? "cooperative/" : "baseline/";
    const std::string file = kind == MissionKind::kCooperative ? name : "robot";
    WriteTum(folder.Path(dir + file + ".tum"), run.smoothed.at(id), "smoothed, " + name);
    folder.Register(dir + file + ".tum", "trajectory/smoothed");
    WriteTum(folder.Path(dir + file + "_online.tum"), run.online.at(id), "online window, " + name);
    folder.Register(dir + file + "_online.tum", "trajectory/online");
    my_methods[kind == MissionKind::kCooperative ? "cooperative_" + name : "baseline"] =
        TrajectoryErrorJson(run.truth.at(id), run.smoothed.at(id));
    my_methods[kind == MissionKind::kCooperative ? "cooperative_" + name + "_online"
                                                 : "baseline_online"] =
        TrajectoryErrorJson(run.truth.at(id), run.online.at(id));
    mission["online_nees"][name] =
        ToJson(OnlineNees(run.estimator.covariance_samples, id, run.truth.at(id)));
  }
}

// One mission run to its end, its files written and its figures merged. False when it did not
// complete.
bool RunOne(Missions& m, MissionKind kind, const std::string& label) {
  const World& world = m.setup.world;
  RunFolder& folder = m.folder;
  RunHooks& serial = m.serial;
  std::atomic<bool>& cancelled = m.cancelled;
  std::unique_ptr<LiveFrameWriter> live;
  const MissionRequest request = RequestFor(m, kind, label, live);
  const std::string recording = "recording/" + label + ".psrec";
  MissionRun run = RunMission(request);
  folder.Register(recording, "recording");
  if (live && run.stats.status != "cancelled") live->Finish();
  nlohmann::json my_methods = nlohmann::json::object(), my_timing = nlohmann::json::object();
  nlohmann::json my_missions = nlohmann::json::object(), my_map = nlohmann::json::object();
  if (live) {
    for (const std::string& frame : live->Files()) folder.Register("live/" + frame, "image/live");
    if (live->Frames() > 0) folder.Register("live/latest.json", "live");
    my_timing[label + "_live_frames"] = {{"frames", live->Frames()},
                                         {"skipped", live->Skipped()},
                                         {"render_s", live->RenderSeconds()}};
  }
  nlohmann::json fixes = nlohmann::json::object();
  for (RobotId id : run.robots) {
    fixes[RobotName(id)] = {{"entry", run.stats.gps_fixes_at_entry[static_cast<int>(id)]},
                            {"exit", run.stats.gps_fixes_at_exit[static_cast<int>(id)]}};
  }
  my_missions[label] = {{"status", run.stats.status},
                        {"estimator", EstimatorStatsJson(run.estimator)},
                        {"creep_cycles", run.stats.creep_cycles},
                        {"gps_fixes_at_openings", fixes},
                        {"exit_without_fix", run.stats.exit_without_fix},
                        {"noise", world.noise_preset}};
  my_timing[label] = {{"mission_time_s", run.stats.mission_time_s},
                      {"wall_time_s", run.wall_time_s}};
  const bool completed = run.stats.status == "completed";
  if (run.stats.status == "cancelled") cancelled = true;
  if (run.stats.status != "cancelled") {
    RecordTrajectories(folder, run, kind, my_methods, my_missions[label]);
    if (m.map_evaluation && run.map) {
      if (serial.phase) serial.phase(label + " map");
      // The baseline's map is its own sweeps placed with its own (IMU + odometry) estimate.
      const bool cooperative = kind == MissionKind::kCooperative;
      if (cooperative) {
        my_map[label] = m.map_evaluation->Evaluate(run, &folder, m.spec.pcd);
      } else {
        // Only measured: its points are taken and its voxels freed before the measuring, so
        // that the two are not held at once.
        const MapStats stats = run.map->Stats();
        const std::vector<Eigen::Vector3f> points = run.map->Points();
        run.map.reset();
        my_map[label] = m.map_evaluation->Measure(stats, points, run);
      }
      my_timing[label]["mapping_s"] = run.map_online_s + run.map_rebuild_s;
      my_timing[label]["mapping_online_s"] = run.map_online_s;
      my_timing[label]["mapping_rebuild_s"] = run.map_rebuild_s;
      if (my_map[label].contains("mesh"))
        my_timing[label]["mapping_mesh_s"] = my_map[label]["mesh"]["seconds"];
    }
  }
  const std::lock_guard lock(m.results);
  if (run.icp_peer && run.stats.status != "cancelled") {
    m.icp_peer = std::move(run.icp_peer);  // may still be registering the last sweeps
    m.icp_truth = run.truth.at(run.mapped_robot);
  }
  m.methods.update(my_methods);
  m.timing.update(my_timing);
  m.missions.update(my_missions);
  m.map.update(my_map);
  return completed;
}

// The baseline on a thread of its own beside the cooperative mission; an exception there is
// carried back and rethrown. True when both completed.
bool RunBoth(Missions& m) {
  bool baseline_ok = false;
  std::exception_ptr baseline_error;
  std::thread baseline([&] {
    NameThisThread("baseline");
    // The baseline is a comparison: on two cores its mission yields to the cooperative one,
    // whose online window is the product's real-time part (it waited for a core behind the
    // baseline at times: window p99 4.0 ms of wall for 1.1 ms of CPU). Not the ICP peer's
    // background weight: the baseline is the run's longest part, and the run waits for it.
    LowerThisThreadsPriority(kComparisonNice);
    try {
      baseline_ok = RunOne(m, MissionKind::kBaseline, "baseline");
    } catch (...) {
      baseline_error = std::current_exception();
      m.cancelled = true;  // the cooperative mission stops at its next snapshot
    }
  });
  bool ok = false;
  try {
    ok = RunOne(m, MissionKind::kCooperative, "cooperative");
  } catch (...) {
    m.cancelled = true;
    m.cooperative_ended.set_value();
    baseline.join();
    throw;
  }
  m.cooperative_ended.set_value();
  baseline.join();
  if (baseline_error) std::rethrow_exception(baseline_error);
  return ok && baseline_ok;
}

// The run's own timing: its wall time up to the report, the mapping's share of it, the peak
// memory and the ICP peer's time.
nlohmann::json RunTiming(const nlohmann::json& timing,
                         const std::optional<IcpPeerFigures>& icp_peer,
                         std::chrono::steady_clock::time_point run_start) {
  // The mapping's share of the run: building the maps while the missions ran, rebuilding them
  // with the smoothed poses, and the surface mesh, against the whole run up to the report (the
  // pictures come after). The quality evaluation and the ICP peer are not mapping.
  double mapping_s = 0.0;
  for (const char* label : {"cooperative", "baseline"}) {
    if (!timing.contains(label)) continue;
    mapping_s += timing[label].value("mapping_s", 0.0) + timing[label].value("mapping_mesh_s", 0.0);
  }
  RunTimingFigures run;
  run.wall_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - run_start).count();
  run.mapping_s = mapping_s;
  run.mapping_share = run.wall_time_s > 0.0 ? mapping_s / run.wall_time_s : 0.0;
  // The process's peak resident memory so far: the run's own when it is the process's first (the
  // CLI); a server that ran others before reports the largest of them all.
  rusage usage{};
  if (getrusage(RUSAGE_SELF, &usage) == 0) run.process_peak_rss_mb = usage.ru_maxrss / 1024.0;
  if (icp_peer) run.icp_peer_s = icp_peer->wall_time_s;
  return ToJson(run);
}

RunOutcome RunMissions(const RunSpec& spec, const RunHooks& hooks, MissionSetup* setup,
                       std::chrono::steady_clock::time_point run_start) {
  const World& world = setup->world;
  RunFolder& folder = *setup->folder;
  RunOutcome outcome;
  Missions m(spec, setup, hooks);
  nlohmann::json& methods = m.methods;
  nlohmann::json& timing = m.timing;
  nlohmann::json& map = m.map;
  const RunHooks& serial = m.serial;
  if (serial.phase) serial.phase("missions");
  const bool ok = RunBoth(m);
  outcome.cancelled = m.cancelled;
  std::optional<IcpPeerFigures> icp_peer;
  if (m.icp_peer) {
    if (outcome.cancelled) {
      m.icp_peer->Cancel();
    } else {
      if (serial.phase) serial.phase("LiDAR-only peer");
      const IcpOdometry& icp = m.icp_peer->Finish();
      icp_peer =
          m.map_evaluation->IcpPeerReport(icp, m.icp_truth, folder, m.icp_peer->BusySeconds());
      if (icp_peer) map["icp_lidar_only"] = ToJson(*icp_peer);
    }
  }
  nlohmann::json ablation;
  if (spec.ablation && !outcome.cancelled && methods.contains("cooperative_leader")) {
    if (serial.phase) serial.phase("ablation");
    ablation = RunAblation(folder.Path("recording/cooperative.psrec"), methods, spec.lidar);
  }
  // The paper's Leader row is the cooperative method.
  if (methods.contains("cooperative_leader"))
    methods["cooperative"] = methods["cooperative_leader"];
  timing["run"] = RunTiming(timing, icp_peer, run_start);
  nlohmann::json report = {{"world", world.name},    {"seed", spec.seed}, {"methods", methods},
                           {"missions", m.missions}, {"map", map},        {"timing", timing}};
  if (outcome.cancelled) report["status"] = "cancelled";
  if (!ablation.is_null()) report["ablation"] = ablation;
  report["verdict"] =
      ToJson(QualityVerdict(ReadReportFigures(report), world.kind == World::Kind::kPipes));
  folder.WriteText("report.json", "report", report.dump(2) + "\n");
  if (spec.images && !outcome.cancelled) {
    // The pictures read the files just written, as `pipeslam render` would.
    if (serial.phase) serial.phase("rendering");
    const RunPicturesSettings pictures;
    report["timing"]["render"] = WriteRunPictures(folder, setup->geometry.get(), pictures);
    report["timing"]["render"].erase("images");
    // The tiles just written hold the same surface (positions and triangles exactly): keep it
    // once. The PLY tiles were the pictures' way to it: handing the mesh over in memory instead
    // would hold kunming's 7 M triangles (some 130 MB) through the missions' end, at the peak.
    if (!spec.mesh_ply && pictures.tiles) {
      folder.RemoveRegistered("map/mesh/");
      std::error_code ec;
      std::filesystem::remove(folder.Path("map/mesh"), ec);  // the folder, once empty
    }
    folder.WriteText("report.json", "report", report.dump(2) + "\n");
  }
  nlohmann::json parameters = spec.parameters;
  parameters["lidar"] = spec.lidar;
  folder.WriteManifest({{"command", "run"},
                        {"world", WorldSummaryJson(world)},
                        {"seed", spec.seed},
                        {"parameters", parameters}});
  folder.WriteStatus(outcome.cancelled ? "cancelled" : "finished");
  outcome.report = report;
  outcome.completed = ok && !outcome.cancelled;
  return outcome;
}

}  // namespace

RunOutcome ExecuteRun(const RunSpec& spec, const RunHooks& hooks) {
  const auto run_start = std::chrono::steady_clock::now();
  const auto setup = MissionSetup::Create(spec.world_yaml, spec.world_source, spec.out, spec.seed,
                                          spec.lidar, spec.overwrite);
  try {
    return RunMissions(spec, hooks, setup.get(), run_start);
  } catch (const std::exception& e) {
    // The folder records how its run ended (a full disk, a failed write): not "running".
    try {
      setup->folder->WriteStatus("failed", e.what());
    } catch (const std::exception&) {
    }
    throw;
  }
}

}  // namespace pipeslam
