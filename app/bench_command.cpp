#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>

#include "cad/cad_mesh.h"
#include "cad_world.h"
#include "cli_args.h"
#include "commands.h"
#include "core/lidar_geometry.h"
#include "core/measurement_sink.h"
#include "estimation/pipe_axis_fit.h"
#include "estimator_report.h"
#include "eval/trajectory_metrics.h"
#include "eval/tum_io.h"
#include "geometry/pipe_mesh.h"
#include "geometry/route_path.h"
#include "geometry/world_geometry.h"
#include "io/recording.h"
#include "map_report.h"
#include "mapping/icp_peer_worker.h"
#include "mapping/map_builder.h"
#include "mapping/online_map_feed.h"
#include "mapping/pose_interpolation.h"
#include "mapping/shaped_trajectory.h"
#include "mesh_tiles.h"
#include "mission_runner.h"
#include "replay.h"
#include "run_scene_loader.h"
#include "sensors/lidar_sensor.h"
#include "views.h"
#include "world/world_loader.h"
#include "world_info.h"

namespace pipeslam {
namespace {

int BenchSim(const CliArgs& cli) {
  const World world = LoadWorld(cli.Value("world", "kunming"));
  const auto t0 = std::chrono::steady_clock::now();
  const WorldGeometry geometry = WorldGeometry::Build(world);
  const double setup_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  nlohmann::json report = {{"world", world.name}, {"geometry_setup_s", setup_s},
                           {"mesh_triangles", geometry.mesh.triangles.size()}};
  for (MissionKind kind : {MissionKind::kCooperative, MissionKind::kBaseline}) {
    MissionRequest request;
    request.world = &world;
    request.geometry = &geometry;
    request.options.seed = cli.UnsignedValue("seed", 1);
    request.options.kind = kind;
    request.options.lidar = !cli.Flag("no-lidar");
    const MissionRun run = RunMission(request);
    const std::string label = kind == MissionKind::kCooperative ? "cooperative" : "baseline";
    report[label] = {{"status", run.stats.status},
                     {"mission_time_s", run.stats.mission_time_s},
                     {"wall_time_s", run.wall_time_s},
                     {"real_time_factor", run.stats.mission_time_s / run.wall_time_s},
                     {"lidar_frames", run.stats.lidar_frames},
                     {"lidar_rays", run.stats.lidar_rays}};
  }
  if (cli.Flag("json")) {
    std::cout << report.dump(2) << "\n";
    return 0;
  }
  std::printf("world %s: geometry set-up %.2f s (%zu triangles)\n", world.name.c_str(), setup_s,
              geometry.mesh.triangles.size());
  for (const char* label : {"cooperative", "baseline"}) {
    const auto& r = report[label];
    std::printf("%-12s %s: mission %.0f s in %.2f s wall = x%.0f real time, %ld LiDAR frames "
                "(%ld rays)\n",
                label, r["status"].get<std::string>().c_str(), r["mission_time_s"].get<double>(),
                r["wall_time_s"].get<double>(), r["real_time_factor"].get<double>(),
                r["lidar_frames"].get<long>(), r["lidar_rays"].get<long>());
  }
  return 0;
}

int BenchRaycast(const CliArgs& cli) {
  const World world = LoadWorld(cli.Value("world", "kunming"));
  const WorldGeometry geometry = WorldGeometry::Build(world);
  LidarSensor lidar(world.sensors.lidar, RobotCalibration{}, RandomStream(1, "bench"));
  // Full VLP-16 sweeps from robot poses spread along the whole route, one core.
  const int sweeps = static_cast<int>(cli.UnsignedValue("sweeps", 200));
  const RoutePath& path = geometry.path;
  const auto t0 = std::chrono::steady_clock::now();
  long rays = 0, hits = 0;
  for (int k = 0; k < sweeps; ++k) {
    const double s = path.Length() * (k + 0.5) / sweeps;
    const Pose3 pose = PoseOnFloor(path.Floor(s, 0.0), RobotCalibration{}.wheel_radius_m);
    const LidarScan scan = lidar.Sweep(0.0, [&](double) { return pose; }, *geometry.caster);
    rays += static_cast<long>(scan.range_2mm.size());
    for (auto v : scan.range_2mm) hits += v > 0;
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const nlohmann::json report = {{"world", world.name},
                                 {"triangles", geometry.mesh.triangles.size()},
                                 {"sweeps", sweeps},
                                 {"rays", rays},
                                 {"hit_fraction", static_cast<double>(hits) / rays},
                                 {"wall_time_s", wall},
                                 {"rays_per_second_one_core", rays / wall}};
  if (cli.Flag("json")) {
    std::cout << report.dump(2) << "\n";
  } else {
    std::printf("world %s (%zu triangles): %ld rays in %.3f s = %.2f M rays/s on one core "
                "(%.1f%% hits)\n",
                world.name.c_str(), geometry.mesh.triangles.size(), rays, wall, rays / wall / 1e6,
                100.0 * hits / rays);
  }
  return 0;
}

// Replays a recorded cooperative mission into the factor-graph estimator: the online window
// per keyframe and the mission-end smoothing, timed with nothing else running.
int BenchEstimator(const CliArgs& cli) {
  if (cli.Positional().size() != 2) cli.Fail("estimator needs a run folder (from simulate or run)");
  const std::filesystem::path root = cli.Positional()[1];
  const std::string mission = cli.Value("mission", "cooperative");
  if (mission != "cooperative" && mission != "baseline") {
    cli.Fail("--mission " + mission + ": cooperative or baseline");
  }
  const auto recording = root / "recording" / (mission + ".psrec");
  if (!std::filesystem::exists(recording)) {
    throw std::runtime_error(recording.string() + ": no such recording (simulate writes it)");
  }
  const std::string solver = cli.Value("full-solver", "block");
  if (solver != "block" && solver != "ceres")
    cli.Fail("--full-solver " + solver + ": block or ceres");
  const auto t0 = std::chrono::steady_clock::now();
  const ReplayResult result = ReplayIntoFactorGraph(
      recording, [&](EstimatorSettings& s) { s.graph.full_block_cholesky = solver == "block"; });
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  nlohmann::json report = {{"recording", recording.string()},
                           {"full_solver", solver},
                           {"records", result.records},
                           {"wall_time_s", wall},
                           {"estimator", EstimatorStatsJson(result.estimator)}};
  if (const auto out_dir = cli.Value("out")) {
    // The replayed smoothed trajectories, for evo or `pipeslam eval` against the truth.
    const std::filesystem::path out = *out_dir;
    std::filesystem::create_directories(out);
    for (const auto& [id, estimate] : result.estimates) {
      WriteTum(out / (std::string(RobotName(id)) + ".tum"), estimate);
    }
  }
  std::map<RobotId, ErrorStatistics> ape;
  std::map<RobotId, NeesSummary> nees;
  for (const auto& [id, estimate] : result.estimates) {
    const auto truth = result.truth.find(id);
    if (truth == result.truth.end()) continue;
    ape[id] = ComputeApe(TruthAtStamps(truth->second, estimate), estimate, Alignment::kNone).stats;
    report["ape_rmse_m"][RobotName(id)] = ape[id].rmse;
    report["ape_max_m"][RobotName(id)] = ape[id].max;
    nees[id] = OnlineNees(result.estimator.covariance_samples, id, truth->second);
    report["online_nees"][RobotName(id)] = ToJson(nees[id]);
  }
  if (cli.Flag("json")) {
    std::cout << report.dump(2) << "\n";
    return 0;
  }
  const EstimatorStats& e = result.estimator;
  std::printf(
      "%ld records in %.1f s: %ld keyframes, %ld range factors (%ld gated by travel, %ld "
      "inconsistent with the estimates), %ld failed solves\n",
      result.records, wall, e.keyframes, e.range_factors, e.ranges_gated, e.ranges_inconsistent,
      e.failed_solves);
  const SolveTimes solve = WindowSolveTimes(e), cpu = WindowSolveCpuTimes(e);
  std::printf(
      "online window per keyframe: median %.2f ms, p99 %.2f ms, max %.1f ms (the thread's CPU "
      "time: median %.2f ms, p99 %.2f ms)\n",
      solve.median, solve.p99, solve.max, cpu.median, cpu.p99);
  std::printf("full smoothing: %ld solves, %.2f s in all, %.2f s of it at mission end\n",
              e.full_smoothings, e.full_smoothing_s, e.final_smoothing_s);
  const auto& f = e.final_smoothing;
  std::printf(
      "mission-end smoothing: %d iterations; preprocessor %.2f s, residuals %.2f s, "
      "Jacobians %.2f s, linear solves %.2f s\n",
      f.iterations, f.preprocessor_s, f.residual_s, f.jacobian_s, f.linear_solver_s);
  for (const auto& [id, a] : ape) {
    std::printf("%-9s smoothed APE rmse %.4f m, max %.3f m\n", RobotName(id), a.rmse, a.max);
  }
  for (const auto& [id, n] : nees) {
    if (n.samples == 0) continue;
    std::printf("%-9s online NEES %s\n", RobotName(id), NeesFigures(n).c_str());
  }
  return 0;
}

// The renderer on a finished run folder: the network overview at 1920x1080 (OSMesa context,
// VTK scene set-up, render, read-back; target 3 s) and the GLB tiles of its surface mesh
// (target 60 s for kunming). Reading the run's files is timed apart: it is I/O, not rendering.
int BenchRender(const CliArgs& cli) {
  if (cli.Positional().size() != 2) cli.Fail("render needs a run folder (from run)");
  const std::filesystem::path root = cli.Positional()[1];
  auto seconds = [](auto t) { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count(); };
  auto t = std::chrono::steady_clock::now();
  SceneRequest trajectories_only;
  trajectories_only.map = trajectories_only.mesh = false;
  const RunScene scene = LoadRunScene(root, trajectories_only);
  const double load_s = seconds(t);
  ViewOptions overview;
  overview.width_px = 1920;
  overview.height_px = 1080;
  std::vector<double> overview_s;
  for (int i = 0; i < 3; ++i) {
    t = std::chrono::steady_clock::now();
    const Image image = RenderView(scene, overview);
    overview_s.push_back(seconds(t));
    if (image.width != 1920) throw std::logic_error("overview has the wrong size");
  }
  t = std::chrono::steady_clock::now();
  SceneRequest mesh_only;
  mesh_only.map = false;
  const RunScene with_mesh = LoadRunScene(root, mesh_only);
  const double mesh_load_s = seconds(t);
  const auto out = std::filesystem::temp_directory_path() / ("pipeslam_bench_tiles_" + std::to_string(getpid()));
  t = std::chrono::steady_clock::now();
  const TilesetSummary tiles = WriteTileset(with_mesh.mesh_tiles, out);
  const double tiles_s = seconds(t);
  std::filesystem::remove_all(out);
  std::size_t points = 0;
  for (const auto& tr : scene.trajectories) points += tr.world_p.size();
  const nlohmann::json report = {
      {"run", root.string()}, {"load_s", load_s}, {"trajectory_points", points},
      {"overview_1920x1080_s", overview_s}, {"mesh_load_s", mesh_load_s}, {"tiles_s", tiles_s},
      {"tiles", tiles.tiles}, {"triangles", tiles.triangles}, {"coarse_triangles", tiles.coarse_triangles},
      {"tile_bytes", tiles.bytes}};
  if (cli.Flag("json")) {
    std::cout << report.dump(2) << "\n";
    return 0;
  }
  std::printf("run folder read in %.2f s (%zu trajectory points drawn)\n", load_s, points);
  std::printf("overview 1920x1080 incl. scene set-up: %.2f s first, %.2f s, %.2f s (target 3 s)\n",
              overview_s[0], overview_s[1], overview_s[2]);
  std::printf("mesh tiles: read in %.2f s; %zu GLB tiles, %zu triangles (coarse level %zu), %.1f MB "
              "written in %.2f s (target 60 s)\n",
              mesh_load_s, tiles.tiles, tiles.triangles, tiles.coarse_triangles, tiles.bytes / 1e6, tiles_s);
  return 0;
}

// CAD import of a large model (target: 1 million triangles in 30 s). Without a file, a mesh
// of simple-pipe (four-way, two bends, 195 m of 0.6 m pipe) tessellated finely enough to
// pass --triangles (default 1 000 000) is written as binary STL and imported, and the
// extracted network is compared with the world's.
int BenchImport(const CliArgs& cli) {
  std::filesystem::path file;
  std::optional<World> truth;
  std::filesystem::path generated;
  if (cli.Positional().size() == 2) {
    file = cli.Positional()[1];
  } else {
    const long wanted = std::stol(cli.Value("triangles", "1000000"));
    if (wanted < 1000 || wanted > 50000000) cli.Fail("--triangles: between 1000 and 50000000");
    truth = LoadWorld("simple-pipe");
    PipeMeshSettings fine;
    fine.segments_around = 128;
    fine.bend_step_deg = 0.5;
    // Triangles grow as a + b / ring spacing: two meshes give a and b, then the spacing for
    // the count wanted (shrunk by 2 % steps should the model be off).
    fine.max_section_m = 1.0;
    const double n1 = static_cast<double>(BuildPipeMesh(truth->network, fine).triangles.size());
    fine.max_section_m = 0.5;
    const double n2 = static_cast<double>(BuildPipeMesh(truth->network, fine).triangles.size());
    const double b = n2 - n1, a = n1 - b;
    fine.max_section_m = wanted > a ? std::min(1.0, b / (static_cast<double>(wanted) - a)) : 1.0;
    TriangleMesh mesh = BuildPipeMesh(truth->network, fine);
    while (static_cast<long>(mesh.triangles.size()) < wanted && fine.max_section_m > 1e-3) {
      fine.max_section_m *= 0.98;
      mesh = BuildPipeMesh(truth->network, fine);
    }
    generated = std::filesystem::temp_directory_path() / ("pipeslam_bench_import_" + std::to_string(getpid()) + ".stl");
    WriteBinaryStl(mesh, generated);
    file = generated;
  }
  // The generated model is removed however the import ends.
  struct RemoveOnExit {
    std::filesystem::path path;
    ~RemoveOnExit() {
      std::error_code ec;
      if (!path.empty()) std::filesystem::remove(path, ec);
    }
  } cleanup{generated};
  // What `pipeslam import` does, timed by the import itself (reading, extraction).
  const nlohmann::json summary = ImportCadWorld(file, {}, std::nullopt).summary;
  const double read_s = summary["read_s"].get<double>(), extract_s = summary["extract_s"].get<double>();
  const auto bytes = std::filesystem::file_size(file);
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  std::map<std::string, int> found, expected;
  for (const auto& n : summary["nodes"]) ++found[n["type"].get<std::string>()];
  nlohmann::json report = {{"file", generated.empty() ? file.string() : "generated simple-pipe mesh"},
                           {"triangles", summary["triangles"]}, {"file_mb", bytes / 1e6},
                           {"read_s", read_s}, {"extract_s", extract_s}, {"total_s", read_s + extract_s},
                           {"peak_rss_mb", usage.ru_maxrss / 1024.0}, {"bore_cells", summary["bore_cells"]},
                           {"centreline_length_m", summary["centreline_length_m"]}, {"found", found}};
  if (truth) {
    for (const auto& n : truth->network.nodes) ++expected[NodeTypeName(n.type)];
    double length = 0.0;
    for (const auto& p : truth->network.pipes) {
      length += (truth->network.nodes[static_cast<std::size_t>(p.to)].world_p - truth->network.nodes[static_cast<std::size_t>(p.from)].world_p).norm();
    }
    report["expected"] = expected;
    report["expected_length_m"] = length;
  }
  if (cli.Flag("json")) {
    std::cout << report.dump(2) << "\n";
  } else {
    std::printf("%s: %zu triangles (%.1f MB)\n", report["file"].get<std::string>().c_str(), summary["triangles"].get<std::size_t>(), bytes / 1e6);
    std::printf("read %.2f s + extraction %.2f s = %.2f s (target 30 s for 1 M triangles); peak RSS %.0f MB\n", read_s,
                extract_s, read_s + extract_s, usage.ru_maxrss / 1024.0);
    auto counts = [](const std::map<std::string, int>& m) {
      std::string s;
      for (const auto& [k, v] : m) s += (s.empty() ? "" : ", ") + std::to_string(v) + " " + k;
      return s;
    };
    std::printf("found: %s; centreline %.2f m\n", counts(found).c_str(), summary["centreline_length_m"].get<double>());
    if (truth) std::printf("world: %s; centreline %.2f m\n", counts(expected).c_str(), report["expected_length_m"].get<double>());
  }
  return 0;
}

// The online estimate at the time of the last measurement delivered, as the estimator gave it.
struct OnlineReplay final : PoseProvider, MeasurementSink {
  const std::vector<StampedPose>& online;
  double now = 0.0;
  std::unique_ptr<OnlineMapFeed> feed;
  explicit OnlineReplay(const std::vector<StampedPose>& o) : online(o) {}
  std::optional<StampedPose> Estimate(RobotId) const override {
    return StampedPose{now, InterpolatePose(online, now)};
  }
  void OnImu(RobotId r, const ImuSample& m) override {
    now = std::max(now, m.stamp_s);
    feed->OnImu(r, m);
  }
  void OnWheelTicks(RobotId r, const WheelTicks& m) override {
    now = std::max(now, m.stamp_s);
    feed->OnWheelTicks(r, m);
  }
  void OnLidar(const LidarScan& scan) override { feed->OnLidar(scan); }
  void OnRange(const RangeReading&) override {}
  void OnGps(RobotId, const GpsFix&) override {}
  void OnBroadcast(RobotId, const BroadcastMessage&) override {}
  void OnStage(const StageEvent&) override {}
};

// A map's points against the world's true surface (not mapping, but part of every run's wall
// time), each stage timed: the truth's set-up, the global figures, the local ones.
struct TimedMapEvaluation {
  double truth_s = 0.0, quality_s = 0.0, local_s = 0.0;
  MapQuality quality;
  LocalMapQuality local;
};

TimedMapEvaluation EvaluateTimed(const std::filesystem::path& world_yaml,
                                 const std::vector<Eigen::Vector3f>& points,
                                 const MapRoute& route) {
  auto seconds = [](auto t) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
  };
  TimedMapEvaluation e;
  auto t = std::chrono::steady_clock::now();
  const World world = LoadWorldFile(world_yaml);
  const WorldGeometry geometry = WorldGeometry::Build(world);
  const MapEvaluation evaluation(geometry, world.kind == World::Kind::kPipes);
  e.truth_s = seconds(t);
  t = std::chrono::steady_clock::now();
  e.quality = evaluation.Quality(points);
  e.quality_s = seconds(t);
  t = std::chrono::steady_clock::now();
  e.local = evaluation.Local(points, route);
  e.local_s = seconds(t);
  return e;
}

// A run folder's report.json, read: std::runtime_error naming the file when it cannot be read,
// is not JSON, or lacks a figure one of its sections should hold.
ReportFigures ReadRunReport(const std::filesystem::path& report) {
  std::ifstream in(report);
  if (!in) throw std::runtime_error(report.string() + ": cannot be read");
  const auto j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded()) throw std::runtime_error(report.string() + ": not JSON");
  try {
    return ReadReportFigures(j);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(report.string() + ": " + e.what());
  }
}

// What the run itself recorded (all of its mapping, both missions, against its wall time).
std::optional<RunTimingFigures> RecordedRunTiming(const std::filesystem::path& report) {
  if (!std::filesystem::exists(report)) return std::nullopt;
  try {
    return ReadRunReport(report).run_timing;
  } catch (const std::runtime_error& e) {
    std::fprintf(stderr, "%s (its timing is not shown)\n", e.what());
    return std::nullopt;
  }
}

// The mapped robot's map of a finished run (the cooperative Leader's; with --mission baseline,
// the baseline robot's), timed stage by stage with nothing else running: the
// recording's sweeps are fed as during the mission (OnlineMapFeed, placed with the online
// estimate the run wrote), then the map is rebuilt with the smoothed trajectory and the
// surface mesh reconstructed; the run's own mapping share is shown from its report.
int BenchMap(const CliArgs& cli) {
  if (cli.Positional().size() != 2) cli.Fail("map needs a run folder (from run, with LiDAR)");
  const std::filesystem::path root = cli.Positional()[1];
  const std::string mission = cli.Value("mission", "cooperative");
  if (mission != "cooperative" && mission != "baseline") {
    cli.Fail("--mission " + mission + ": cooperative or baseline");
  }
  // The LiDAR rides on the cooperative Leader, and on the baseline's one robot.
  const bool baseline = mission == "baseline";
  const RobotId mapped = baseline ? RobotId::kBaseline : RobotId::kLeader;
  const std::filesystem::path trajectories = root / mission / (baseline ? "robot" : "leader");
  const auto recording = root / "recording" / (mission + ".psrec");
  const std::filesystem::path online_tum = trajectories.string() + "_online.tum";
  const std::filesystem::path smoothed_tum = trajectories.string() + ".tum";
  const std::filesystem::path truth_tum =
      root / "truth" / (baseline ? "baseline.tum" : "leader.tum");
  for (const auto& f : {recording, online_tum, smoothed_tum, truth_tum}) {
    if (!std::filesystem::exists(f)) throw std::runtime_error(f.string() + ": missing (bench map needs a folder from run)");
  }
  const std::vector<StampedPose> online = ReadTum(online_tum);
  const std::vector<StampedPose> smoothed = ReadTum(smoothed_tum);
  if (online.empty() || smoothed.empty())
    throw std::runtime_error(root.string() + ": the mapped robot's trajectory is empty");
  if (!nlohmann::json::parse(ReadRecordingMetadata(recording)).value("sweeps_recorded", true)) {
    throw std::runtime_error(
        recording.string() +
        ": holds no LiDAR sweeps (a run drops the baseline's once its map is built; "
        "run with --keep-sweeps to keep them)");
  }
  const std::string between = cli.Value("between-keyframes", "shaped");
  if (between != "shaped" && between != "linear") {
    cli.Fail("--between-keyframes " + between + ": shaped or linear");
  }
  OnlineReplay replay(online);
  MapBuilder map(RobotCalibration{}, MapSettings{});
  replay.feed = std::make_unique<OnlineMapFeed>(mapped, replay, map);
  ShapedTrajectory motion(mapped, RobotCalibration{});
  motion.SetKeyframes(smoothed);
  MeasurementTee replayed;  // the online map's feed, and the motion for the rebuild
  replayed.Add(&replay);
  if (between == "shaped") replayed.Add(&motion);
  auto seconds = [](auto t) { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count(); };
  auto t = std::chrono::steady_clock::now();
  ReplayRecording(recording, replayed);
  const double replay_s = seconds(t);
  const MapStats live = map.Stats();
  t = std::chrono::steady_clock::now();
  motion.Finish();
  map.Rebuild([&](double stamp) { return motion.PoseAt(stamp); });
  const double rebuild_s = seconds(t);
  const MapStats rebuilt = map.Stats();
  t = std::chrono::steady_clock::now();
  const std::vector<Eigen::Vector3f> points = map.Points();
  const std::vector<SurfaceTile> tiles = MapSurface(points, smoothed);
  const double mesh_s = seconds(t);
  std::size_t triangles = 0;
  for (const auto& tile : tiles) triangles += tile.triangles.size();
  const TimedMapEvaluation evaluation =
      EvaluateTimed(root / "world.yaml", points, RouteAlong(smoothed, ReadTum(truth_tum)));
  const double truth_s = evaluation.truth_s, quality_s = evaluation.quality_s,
               local_s = evaluation.local_s;
  const MapQuality& quality = evaluation.quality;
  const LocalMapQuality& local = evaluation.local;
  const std::optional<RunTimingFigures> recorded = RecordedRunTiming(root / "report.json");
  const double online_s = live.seconds;
  const double mapping_s = online_s + rebuild_s + mesh_s;
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  const auto stages = [](const MapStats& m) {
    return nlohmann::json{{"projection_s", m.projection_s}, {"voxel_s", m.voxel_s}, {"octomap_s", m.octomap_s}};
  };
  MapStats rebuild_only = rebuilt;
  rebuild_only.projection_s -= live.projection_s;
  rebuild_only.voxel_s -= live.voxel_s;
  rebuild_only.octomap_s -= live.octomap_s;
  const nlohmann::json report = {
      {"run", root.string()},
      {"scans", live.scans},
      {"replay_s", replay_s},
      {"online_s", online_s},
      {"online", stages(live)},
      {"online_points", live.points},
      {"rebuild_s", rebuild_s},
      {"rebuild", stages(rebuild_only)},
      {"between_keyframes", between},
      {"poses_shaped", motion.ShapedQueries()},
      {"poses_linear", motion.LinearQueries()},
      {"points", rebuilt.points},
      {"octomap_occupied_leaves", rebuilt.octomap_occupied_leaves},
      {"octomap_free_leaves", rebuilt.octomap_free_leaves},
      {"mesh_s", mesh_s},
      {"mesh_tiles", tiles.size()},
      {"mesh_triangles", triangles},
      {"mapping_s", mapping_s},
      {"run_recorded", recorded ? ToJson(*recorded) : nlohmann::json::object()},
      {"evaluation",
       {{"truth_setup_s", truth_s},
        {"quality_s", quality_s},
        {"surface_rmse_m", quality.rmse_m},
        {"ghosting", quality.ghosting},
        {"coverage", quality.coverage},
        {"local_s", local_s},
        {"local", ToJson(local)}}},
      {"peak_rss_mb", usage.ru_maxrss / 1024.0}};
  if (cli.Flag("json")) {
    std::cout << report.dump(2) << "\n";
    return 0;
  }
  std::printf("%ld sweeps (recording read and fed in %.1f s)\n", live.scans, replay_s);
  std::printf(
      "online map: %.1f s = %.2f ms per sweep in the caller's thread (projection %.1f s, voxel map "
      "%.1f s); "
      "OctoMap %.1f s (made by the rebuild only, unless octomap_while_running); %zu points\n",
      online_s, 1e3 * online_s / std::max(1L, live.scans), live.projection_s, live.voxel_s,
      live.octomap_s, live.points);
  std::printf("rebuild with the smoothed poses: %.1f s (projection %.1f s, voxel map %.1f s; OctoMap %.1f s beside them), "
              "%zu points, OctoMap %zu occupied + %zu free leaves\n",
              rebuild_s, rebuild_only.projection_s, rebuild_only.voxel_s, rebuild_only.octomap_s, rebuilt.points,
              rebuilt.octomap_occupied_leaves, rebuilt.octomap_free_leaves);
  std::printf(
      "  between keyframes (%s): %ld column poses along the robot's motion, %ld linear in time\n",
      between.c_str(), motion.ShapedQueries(), motion.LinearQueries());
  std::printf("surface mesh: %.1f s, %zu tiles, %zu triangles\n", mesh_s, tiles.size(), triangles);
  std::printf("the %s map: %.1f s in all (online + rebuild + mesh)\n", mission.c_str(), mapping_s);
  if (recorded) {
    std::printf(
        "the run recorded: %.1f s wall, mapping %.1f s of it (both missions) = %.1f %% "
        "(target 20 %%)\n",
        recorded->wall_time_s, recorded->mapping_s, 100.0 * recorded->mapping_share);
  }
  std::printf("map quality against the true surface: %.1f s (truth set up in %.1f s): surface rmse %.3f m, ghosting %.1f %%, "
              "coverage %.1f %%\n",
              quality_s, truth_s, quality.rmse_m, 100.0 * quality.ghosting, 100.0 * quality.coverage);
  std::printf(
      "locally (each %.0f m tile aligned to the truth, %zu tiles): %.1f s: surface rmse %.3f m, "
      "ghosting %.1f %%, coverage %.1f %%; tile corrections median %.3f m, max %.3f m\n",
      local.tile_m, local.tiles, local_s, local.rmse_m, 100.0 * local.ghosting,
      100.0 * local.coverage, local.correction_median_m, local.correction_max_m);
  for (const LocalMapTile& t : local.worst) {
    char where[96];
    if (!t.Cube()) {
      std::snprintf(where, sizeof where, "tile %.0f-%.0f m at (%.0f, %.0f, %.0f)",
                    t.chainage_from_m, t.chainage_to_m, t.centre.x(), t.centre.y(), t.centre.z());
    } else {
      std::snprintf(where, sizeof where, "cube at (%.0f, %.0f, %.0f), the route nearest at %.0f m",
                    t.centre.x(), t.centre.y(), t.centre.z(), t.chainage_from_m);
    }
    std::printf(
        "  %s: %.2f %% of the failing shares; ghosting %zu of %zu points, wall covered %zu of %zu, "
        "%s %.3f m\n",
        where, 100.0 * t.share, t.ghost_points, t.measured_points, t.covered_samples,
        t.wall_samples, t.aligned ? "corrected by" : "not aligned,", t.correction_m);
  }
  std::printf("peak RSS %.0f MB\n", usage.ru_maxrss / 1024.0);
  return 0;
}

// The LiDAR-only ICP peer on a finished run's Leader sweeps, timed on its own: the cooperative
// recording's sweeps, each with the gyro attitude the mission's map feed gave it, registered in
// order from the Leader's surveyed start by the run's own worker (a thread beside the replay).
// Its trajectory is compared with the run's icp/leader.tum when the folder has one.
int BenchIcp(const CliArgs& cli) {
  if (cli.Positional().size() != 2) cli.Fail("icp needs a run folder (from run, with LiDAR)");
  const std::filesystem::path root = cli.Positional()[1];
  const auto recording = root / "recording" / "cooperative.psrec";
  const auto online_tum = root / "cooperative" / "leader_online.tum";
  for (const auto& f : {recording, online_tum}) {
    if (!std::filesystem::exists(f))
      throw std::runtime_error(f.string() + ": missing (bench icp needs a folder from run)");
  }
  const std::vector<StampedPose> online = ReadTum(online_tum);
  if (online.empty())
    throw std::runtime_error(online_tum.string() + ": the Leader's trajectory is empty");
  const auto initial = RecordedInitialPoses(recording);
  if (!initial.count(RobotId::kLeader))
    throw std::runtime_error(recording.string() + ": no Leader start pose");
  MapSettings settings;
  settings.keep_scans = false;
  settings.map_while_running = false;  // the sweeps only pass through to the peer
  MapBuilder map(RobotCalibration{}, settings);
  IcpPeerWorker peer(RobotCalibration{}, IcpSettings{}, initial.at(RobotId::kLeader));
  map.SetScanTap(
      [&](const LidarScan& scan, const Eigen::Quaterniond& gyro) { peer.Push(scan, gyro); });
  OnlineReplay replay(online);
  replay.feed = std::make_unique<OnlineMapFeed>(RobotId::kLeader, replay, map);
  const auto t0 = std::chrono::steady_clock::now();
  ReplayRecording(recording, replay);
  const IcpOdometry& icp = peer.Finish();
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  long iterations = 0, degenerate = 0;
  for (const IcpFrame& f : icp.Frames()) {
    iterations += f.iterations;
    degenerate += f.degenerate;
  }
  const std::size_t sweeps = icp.Frames().size();
  nlohmann::json report = {
      {"run", root.string()},
      {"sweeps", sweeps},
      {"registration_s", peer.BusySeconds()},
      {"ms_per_sweep", sweeps ? 1e3 * peer.BusySeconds() / sweeps : 0.0},
      // per registration, as report.json has it (the first sweep is not registered)
      {"iterations_mean", sweeps > 1 ? static_cast<double>(iterations) / (sweeps - 1) : 0.0},
      {"degenerate_sweeps", degenerate},
      {"wall_time_s", wall_s}};
  // The run's own peer: the same sweeps from the same start give the same trajectory.
  const auto run_icp = root / "icp" / "leader.tum";
  if (std::filesystem::exists(run_icp)) {
    const std::vector<StampedPose> theirs = ReadTum(run_icp), ours = icp.Trajectory();
    double worst = 0.0;
    long first_apart = -1;  // the first pose off by more than the file's precision
    const bool same_count = theirs.size() == ours.size();
    for (std::size_t i = 0; same_count && i < ours.size(); ++i) {
      const double d = (ours[i].pose.world_p_body - theirs[i].pose.world_p_body).norm();
      if (d > 1e-5 && first_apart < 0) first_apart = static_cast<long>(i);
      worst = std::max(worst, d);
    }
    report["run_trajectory"] = {
        {"poses", theirs.size()},
        {"same_count", same_count},
        {"max_position_difference_m", same_count ? nlohmann::json(worst) : nlohmann::json()},
        {"first_pose_apart", first_apart}};
  }
  if (cli.Flag("json")) {
    std::cout << report.dump(2) << "\n";
    return 0;
  }
  std::printf(
      "%zu sweeps registered in %.1f s (%.1f ms per sweep, %.2f iterations on average, %ld "
      "degenerate); "
      "%.1f s wall with the recording's replay beside it\n",
      sweeps, peer.BusySeconds(), report["ms_per_sweep"].get<double>(),
      report["iterations_mean"].get<double>(), degenerate, wall_s);
  if (report.contains("run_trajectory")) {
    const auto& r = report["run_trajectory"];
    if (r["same_count"].get<bool>()) {
      std::printf(
          "against the run's icp/leader.tum: largest position difference %.3g m over %zu poses\n",
          r["max_position_difference_m"].get<double>(), r["poses"].get<std::size_t>());
    } else {
      std::printf("against the run's icp/leader.tum: %zu poses there, %zu here\n",
                  r["poses"].get<std::size_t>(), sweeps);
    }
  }
  return 0;
}

// The wall factor's input against the truth: each Leader sweep of a run's recording fitted as
// the estimator fits it (estimation/pipe_axis_fit.h), its axis and offset compared with the
// route's centreline seen from the Leader's true pose.
int BenchAxis(const CliArgs& cli) {
  if (cli.Positional().size() != 2) cli.Fail("axis needs a run folder (from run, with LiDAR)");
  const std::filesystem::path root = cli.Positional()[1];
  const auto recording = root / "recording" / "cooperative.psrec";
  if (!std::filesystem::exists(recording)) {
    throw std::runtime_error(recording.string() + ": no such recording (run writes it)");
  }
  PipeAxisPart part = PipeAxisPart::kWhole;
  std::string part_name = "whole";
  if (const auto half = cli.Value("half")) {
    part_name = *half;
    if (*half == "ahead") {
      part = PipeAxisPart::kAhead;
    } else if (*half == "behind") {
      part = PipeAxisPart::kBehind;
    } else {
      cli.Fail("--half is ahead or behind, not \"" + *half + "\"");
    }
  }
  const World world = LoadWorldFile(root / "world.yaml");
  const RoutePath path = RoutePath::FromWorld(world);
  const RobotCalibration robot;
  struct Sink final : IgnoringSink {
    PipeAxisPart part = PipeAxisPart::kWhole;
    const RoutePath* path = nullptr;
    const RobotCalibration* robot = nullptr;
    std::vector<StampedPose> leader;  // the recording's truth (thinned: TruthAt between poses)
    std::optional<LidarBeamTable> beams;
    double hint_s = 0.0;
    long sweeps = 0, refused = 0;
    std::vector<std::pair<double, PipeAxisObservation>>
        fits;                             // by the time each sweep was delivered
    std::vector<Eigen::Vector4d> errors;  // direction y, z (rad); offset y, z (m), body frame
    std::vector<double> sigma_dir, sigma_off, chainage;
    // The whole sweeps with a bend of the route within the fit's range ahead of or behind
    // them: their yaw error signed towards the bend's other pipe (positive: the fitted axis
    // turned the way that pipe goes), the bend too slight for the ahead-behind test.
    std::vector<double> toward_bend_ahead, toward_bend_behind;
    std::map<std::string, long> refusals;
    void OnLidar(const LidarScan& scan) override {
      if (leader.empty()) return;
      ++sweeps;
      const PipeAxisFitResult fit = FitPipeAxis(
          scan, BeamTableFor(beams, robot->lidar, scan.channels, scan.columns), *robot, {}, part);
      if (!fit.axis) {
        ++refused;
        // By reason, without its figures.
        std::string reason = fit.refused.substr(0, fit.refused.find(" ("));
        if (reason.rfind("radius ", 0) == 0) reason = "radius is not a pipe's";
        ++refusals[reason];
        return;
      }
      fits.emplace_back(scan.stamp_s + scan.columns * scan.column_period_s, *fit.axis);
    }
    // Each fitted sweep against the Leader's true pose as the sweep was delivered.
    void Compare() {
      for (const auto& [delivered_s, axis_fit] : fits) {
        const std::optional<Pose3> at = TruthAt(leader, delivered_s);
        if (!at) continue;
        Compare(*at, axis_fit);
      }
    }
    void Compare(const Pose3& pose, const PipeAxisObservation& fit) {
      hint_s = path->Project(pose.world_p_body, hint_s, 10.0);
      const PathPoint here = path->At(hint_s);
      const Eigen::Quaterniond to_body = pose.world_q_body.conjugate();
      Eigen::Vector3d axis = to_body * here.tangent;
      if (axis.x() < 0.0) axis = -axis;
      Eigen::Vector3d point = to_body * (here.center - pose.world_p_body);
      point -= point.dot(axis) * axis;
      const Eigen::Vector3d d_err = fit.body_axis - axis;
      const Eigen::Vector3d o_err = fit.body_axis_point - point;
      errors.emplace_back(d_err.y(), d_err.z(), o_err.y(), o_err.z());
      chainage.push_back(hint_s);
      if (part == PipeAxisPart::kWhole && !path->Flat()) {
        // The route's turn about the vertical within the fit's reach each way.
        const double reach = PipeAxisFitSettings{}.max_range_m;
        const auto turn = [&](double from_s, double to_s) {
          const Eigen::Vector3d a = path->At(std::clamp(from_s, 0.0, path->Length())).tangent;
          const Eigen::Vector3d b = path->At(std::clamp(to_s, 0.0, path->Length())).tangent;
          return std::atan2(a.x() * b.y() - a.y() * b.x(), a.x() * b.x() + a.y() * b.y());
        };
        constexpr double kBend = 0.05;  // rad: a bend, not a pipe's laying tolerance
        const double ahead = turn(hint_s, hint_s + reach), behind = turn(hint_s - reach, hint_s);
        if (std::abs(ahead) > kBend)
          toward_bend_ahead.push_back(std::copysign(1.0, ahead) * d_err.y());
        if (std::abs(behind) > kBend)
          toward_bend_behind.push_back(-std::copysign(1.0, behind) * d_err.y());
      }
      sigma_dir.push_back(fit.direction_sigma_rad);
      sigma_off.push_back(fit.offset_sigma_m);
    }
  } sink;
  sink.part = part;
  sink.path = &path;
  sink.robot = &robot;
  ReplayRecording(recording, sink, [&](RobotId id, const StampedPose& p) {
    if (id == RobotId::kLeader) sink.leader.push_back(p);
  });
  sink.Compare();
  const auto n = static_cast<double>(sink.errors.size());
  Eigen::Vector4d mean = Eigen::Vector4d::Zero(), sq = Eigen::Vector4d::Zero();
  for (const Eigen::Vector4d& e : sink.errors) {
    mean += e;
    sq += e.cwiseProduct(e);
  }
  if (n > 0) {
    mean /= n;
    sq /= n;
  }
  const Eigen::Vector4d rms = sq.cwiseSqrt();
  // The worst sweep in each component, and where it was.
  Eigen::Vector4d worst = Eigen::Vector4d::Zero(), worst_at = Eigen::Vector4d::Zero();
  for (std::size_t i = 0; i < sink.errors.size(); ++i) {
    for (int c = 0; c < 4; ++c) {
      if (std::abs(sink.errors[i][c]) > std::abs(worst[c])) worst[c] = sink.errors[i][c], worst_at[c] = sink.chainage[i];
    }
  }
  auto median = [](std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  const auto mean_rms = [](const std::vector<double>& v) {
    double sum = 0.0, sq = 0.0;
    for (double x : v) sum += x, sq += x * x;
    const double n = std::max<double>(1.0, static_cast<double>(v.size()));
    return std::pair<double, double>{sum / n, std::sqrt(sq / n)};
  };
  const auto [ahead_mean, ahead_rms] = mean_rms(sink.toward_bend_ahead);
  const auto [behind_mean, behind_rms] = mean_rms(sink.toward_bend_behind);
  nlohmann::json report = {
      {"recording", recording.string()},
      {"sweeps", sink.sweeps},
      {"refused", sink.refused},
      {"refusals", sink.refusals},
      {"part", part_name},
      {"fitted", sink.errors.size()},
      {"direction_error_rad",
       {{"yaw_mean", mean[0]},
        {"yaw_rms", rms[0]},
        {"pitch_mean", mean[1]},
        {"pitch_rms", rms[1]}}},
      {"offset_error_m",
       {{"lateral_mean", mean[2]},
        {"lateral_rms", rms[2]},
        {"vertical_mean", mean[3]},
        {"vertical_rms", rms[3]}}},
      {"fit_sigma_median",
       {{"direction_rad", median(sink.sigma_dir)}, {"offset_m", median(sink.sigma_off)}}},
      {"worst",
       {{"yaw_rad", worst[0]},
        {"yaw_at_m", worst_at[0]},
        {"pitch_rad", worst[1]},
        {"pitch_at_m", worst_at[1]},
        {"lateral_m", worst[2]},
        {"lateral_at_m", worst_at[2]},
        {"vertical_m", worst[3]},
        {"vertical_at_m", worst_at[3]}}}};
  if (part == PipeAxisPart::kWhole) {
    report["bend_in_view"] = {{"ahead",
                               {{"sweeps", sink.toward_bend_ahead.size()},
                                {"yaw_toward_bend_mean_rad", ahead_mean},
                                {"yaw_rms_rad", ahead_rms}}},
                              {"behind",
                               {{"sweeps", sink.toward_bend_behind.size()},
                                {"yaw_toward_bend_mean_rad", behind_mean},
                                {"yaw_rms_rad", behind_rms}}}};
  }
  if (cli.Flag("json")) {
    std::cout << report.dump(2) << "\n";
    return 0;
  }
  std::printf("%ld Leader sweeps (%s), %ld refused (not one straight pipe), %zu fitted\n",
              sink.sweeps,
              part == PipeAxisPart::kWhole ? "whole" : ("the half " + part_name).c_str(),
              sink.refused, sink.errors.size());
  for (const auto& [reason, count] : sink.refusals)
    std::printf("  refused: %s: %ld\n", reason.c_str(), count);
  std::printf("axis direction against the truth (mrad): yaw mean %+.3f rms %.3f, pitch mean %+.3f rms %.3f"
              " (the fit's own sigma, median: %.3f)\n", 1e3 * mean[0], 1e3 * rms[0], 1e3 * mean[1],
              1e3 * rms[1], 1e3 * median(sink.sigma_dir));
  std::printf("axis offset against the truth (mm): lateral mean %+.2f rms %.2f, vertical mean %+.2f rms %.2f"
              " (the fit's own sigma, median: %.2f)\n", 1e3 * mean[2], 1e3 * rms[2], 1e3 * mean[3],
              1e3 * rms[3], 1e3 * median(sink.sigma_off));
  std::printf("worst sweeps: yaw %+.3f mrad at chainage %.1f m, pitch %+.3f mrad at %.1f m, lateral %+.2f mm"
              " at %.1f m, vertical %+.2f mm at %.1f m\n", 1e3 * worst[0], worst_at[0], 1e3 * worst[1],
              worst_at[1], 1e3 * worst[2], worst_at[2], 1e3 * worst[3], worst_at[3]);
  if (part == PipeAxisPart::kWhole) {
    std::printf(
        "whole sweeps with a bend within %.0f m (yaw towards the bend's other pipe, mrad): %zu"
        " ahead, mean %+.3f rms %.3f; %zu behind, mean %+.3f rms %.3f\n",
        PipeAxisFitSettings{}.max_range_m, sink.toward_bend_ahead.size(), 1e3 * ahead_mean,
        1e3 * ahead_rms, sink.toward_bend_behind.size(), 1e3 * behind_mean, 1e3 * behind_rms);
  }
  return 0;
}

// The online NEES of several runs pooled (seeds of one world): each run's mean and its worth in
// independent draws, then the mean over all their samples against the interval a consistent
// estimator's would fall in with all their draws together.
int BenchNees(const CliArgs& cli) {
  const std::vector<std::string>& positional = cli.Positional();
  if (positional.size() < 2) cli.Fail("nees needs one or more run folders");
  struct Pool {
    double weighted = 0.0, draws = 0.0;
    double along = 0.0, across = 0.0, up = 0.0;  // by direction, weighted by samples
    std::size_t samples = 0;
  };
  std::map<std::string, Pool> pooled;
  nlohmann::json runs = nlohmann::json::array();
  for (std::size_t i = 1; i < positional.size(); ++i) {
    const std::filesystem::path report = std::filesystem::path(positional[i]) / "report.json";
    ReportFigures figures;
    try {
      figures = ReadRunReport(report);
    } catch (const std::runtime_error& e) {
      std::fprintf(stderr, "%s (is %s a run folder?)\n", e.what(), positional[i].c_str());
      return 1;
    }
    if (figures.online_nees.empty()) {
      std::fprintf(stderr, "%s: no online NEES (a cooperative run with its truth has one)\n",
                   report.string().c_str());
      return 1;
    }
    nlohmann::json run = {{"run", positional[i]}};
    for (const auto& [robot, n] : figures.online_nees) {
      if (n.samples == 0) continue;
      if (n.effective_samples <= 0.0) {
        std::fprintf(
            stderr,
            "%s: %s's NEES has no effective samples (written before stop 44; run it again)\n",
            report.string().c_str(), robot.c_str());
        return 1;
      }
      Pool& p = pooled[robot];
      const double w = static_cast<double>(n.samples);
      p.weighted += n.mean * w;
      p.along += n.along.nees * w;
      p.across += n.across.nees * w;
      p.up += n.up.nees * w;
      p.samples += n.samples;
      p.draws += n.effective_samples;
      run[robot] = ToJson(n);
      if (!cli.Flag("json")) {
        std::printf("%-40s %-9s NEES %s\n", positional[i].c_str(), robot.c_str(),
                    NeesFigures(n).c_str());
      }
    }
    runs.push_back(run);
  }
  nlohmann::json out = {{"runs", runs}};
  for (const auto& [robot, p] : pooled) {
    const double count = static_cast<double>(p.samples);
    const double mean = p.weighted / count;
    const auto [lo, hi] = ConsistentNeesInterval(3.0 * p.draws);
    const bool inside = mean >= lo && mean <= hi;
    out["pooled"][robot] = {
        {"mean", mean},
        {"samples", p.samples},
        {"effective_samples", p.draws},
        {"consistent_interval", {lo, hi}},
        {"consistent", inside},
        {"by_direction",
         {{"along", p.along / count}, {"across", p.across / count}, {"up", p.up / count}}}};
    if (!cli.Flag("json")) {
      std::printf(
          "pooled %-9s NEES %.2f over %zu runs (%zu samples, %.1f draws a direction): %s "
          "%.2f-%.2f; along %.2f, across %.2f, up %.2f\n",
          robot.c_str(), mean, positional.size() - 1, p.samples, p.draws,
          inside ? "consistent, in" : "NOT consistent, outside", lo, hi, p.along / count,
          p.across / count, p.up / count);
    }
  }
  if (cli.Flag("json")) std::printf("%s\n", out.dump(2).c_str());
  return 0;
}

}  // namespace

int BenchCommand(const std::vector<std::string>& args) {
  const CliArgs cli("bench", args,
                    {"world", "seed", "sweeps", "triangles", "mission", "out", "between-keyframes",
                     "full-solver", "half"},
                    {"no-lidar", "json"});
  if (cli.Positional().empty())
    cli.Fail("needs a target: sim, raycast, estimator, axis, icp, nees, render, import or map");
  const std::string target = cli.Positional()[0];
  if (target != "estimator" && target != "render" && target != "import" && target != "map" &&
      target != "axis" && target != "icp" && target != "nees" && cli.Positional().size() != 1) {
    cli.Fail("'" + target + "' takes no folder argument");
  }
  if (target == "sim") return BenchSim(cli);
  if (target == "raycast") return BenchRaycast(cli);
  if (target == "estimator") return BenchEstimator(cli);
  if (target == "render") return BenchRender(cli);
  if (target == "map") return BenchMap(cli);
  if (target == "axis") return BenchAxis(cli);
  if (target == "icp") return BenchIcp(cli);
  if (target == "nees") return BenchNees(cli);
  if (target == "import") {
    if (cli.Positional().size() > 2) cli.Fail("import takes at most one CAD file");
    return BenchImport(cli);
  }
  cli.Fail("unknown benchmark '" + target +
           "' (sim, raycast, estimator, axis, icp, nees, render, import, map)");
}

}  // namespace pipeslam
