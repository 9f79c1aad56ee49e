#include <unistd.h>

#include <atomic>
#include <cctype>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <thread>

#include "cad_world.h"
#include "cli_args.h"
#include "commands.h"
#include "core/atomic_file.h"
#include "inspection_report.h"
#include "mission_plan.h"
#include "run_job.h"
#include "run_scene_loader.h"
#include "run_store.h"
#include "serve_services.h"
#include "server.h"
#include "views.h"
#include "world/world_loader.h"
#include "world_info.h"

namespace pipeslam {

namespace {

nlohmann::json Position(const StampedPose& p) {
  const Eigen::Vector3d& v = p.pose.world_p_body;
  return {v.x(), v.y(), v.z()};
}

// Worlds by name only, built in or imported into the worlds folder: a request never names a
// file on the server.

std::optional<World> KnownWorld(const std::filesystem::path& worlds_dir, const std::string& name) {
  const auto names = BuiltinWorldNames();
  if (std::find(names.begin(), names.end(), name) != names.end()) return LoadWorld(name);
  if (!IsWorldName(name)) return std::nullopt;
  const auto file = worlds_dir / name / "world.yaml";
  if (!std::filesystem::is_regular_file(file)) return std::nullopt;
  return LoadWorld(file.string());
}

std::vector<std::string> ImportedWorldNames(const std::filesystem::path& worlds_dir) {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(worlds_dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (IsWorldName(name) && std::filesystem::is_regular_file(entry.path() / "world.yaml")) names.push_back(name);
  }
  std::sort(names.begin(), names.end());
  return names;
}

// An uploaded model becomes worlds/NAME/{NAME.ext, world.yaml, import.json}: staged in a
// hidden folder beside it and renamed into place only once the import succeeded, so a refused
// or interrupted upload leaves nothing behind and an existing world is never touched.
nlohmann::json ImportUploadedWorld(const std::filesystem::path& worlds_dir, const WorldUpload& upload) {
  const auto builtin = BuiltinWorldNames();
  if (std::find(builtin.begin(), builtin.end(), upload.name) != builtin.end() ||
      std::filesystem::exists(worlds_dir / upload.name)) {
    throw HttpError(409, "name: a world '" + upload.name + "' exists already");
  }
  std::string ext = std::filesystem::path(upload.filename).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  static const std::set<std::string> formats = {".stl", ".obj", ".dae", ".gltf", ".glb", ".ply", ".fbx"};
  if (!formats.count(ext)) {
    throw std::invalid_argument("filename: '" + upload.filename + "' is not a model pipeslam reads (.stl, .obj, .dae, .gltf, .glb, .ply, .fbx)");
  }
  CadImportOptions options;
  if (!upload.unit.empty()) {
    options.metres_per_unit = ParseUnit(upload.unit);
    if (!options.metres_per_unit) throw std::invalid_argument("unit: '" + upload.unit + "' is not m, mm, cm, inch or ft");
  }
  if (!upload.up.empty()) {
    options.up = ParseUpAxis(upload.up);
    if (!options.up) throw std::invalid_argument("up: '" + upload.up + "' is not z or y");
  }
  std::filesystem::create_directories(worlds_dir);
  static std::atomic<unsigned> counter{0};
  const auto staging = worlds_dir / (".upload-" + upload.name + "-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
  const auto final_dir = std::filesystem::absolute(worlds_dir / upload.name);
  const std::string model = upload.name + ext;
  std::filesystem::create_directories(staging);
  try {
    {
      // The server streamed the body into the worlds folder: a rename puts it in place.
      std::error_code ec;
      std::filesystem::rename(upload.body_file, staging / model, ec);
      if (ec) {
        std::filesystem::copy_file(upload.body_file, staging / model, ec);
        if (ec) throw std::runtime_error("cannot stage the upload");
      }
    }
    CadWorldImport result;
    try {
      result = ImportCadWorld(staging / model, options, WorldTarget{upload.name, final_dir / model});
    } catch (const std::runtime_error& e) {
      // The importer names the staged file; the operator knows the one they sent. No server
      // path goes out in a reply: the staged file and its folder are replaced wherever they appear.
      std::string what = e.what();
      const auto replace_all = [&what](const std::string& from, const std::string& to) {
        for (std::size_t at; (at = what.find(from)) != std::string::npos;) what.replace(at, from.size(), to);
      };
      replace_all(std::filesystem::absolute(staging / model).string(), upload.filename);
      replace_all((staging / model).string(), upload.filename);
      replace_all(std::filesystem::absolute(staging).string() + "/", "");
      replace_all(staging.string() + "/", "");
      replace_all(std::filesystem::absolute(worlds_dir).string(), "");
      throw HttpError(422, what);
    }
    result.summary["file"] = upload.filename;
    result.summary["world"] = upload.name;
    WriteFileAtomically(staging / "world.yaml", result.yaml);
    WriteFileAtomically(staging / "import.json", result.summary.dump(2));
    std::error_code ec;
    std::filesystem::rename(staging, final_dir, ec);  // fails if another upload took the name
    if (ec) throw HttpError(409, "name: a world '" + upload.name + "' exists already");
    return result.summary;
  } catch (...) {
    std::error_code ignored;
    std::filesystem::remove_all(staging, ignored);
    throw;
  }
}

nlohmann::json PlanRequest(const std::filesystem::path& worlds_dir, const nlohmann::json& request) {
  const std::string name = request.at("world").get<std::string>();
  const auto world = KnownWorld(worlds_dir, name);
  if (!world) throw std::invalid_argument("world: no world '" + name + "'");
  MissionPlan plan;
  if (request.contains("entry")) plan.entry = request["entry"].get<std::string>();
  if (request.contains("exit")) plan.exit = request["exit"].get<std::string>();
  if (request.contains("d_max_m")) plan.d_max_cap_m = request["d_max_m"].get<double>();
  if (request.contains("d_min_m")) plan.d_min_m = request["d_min_m"].get<double>();
  if (request.contains("speed_m_s")) plan.mover_speed_m_s = request["speed_m_s"].get<double>();
  if (request.contains("noise")) plan.noise = request["noise"].get<std::string>();
  const std::string yaml = ApplyPlan(ReadWorldText(*world), *world, plan);
  const World planned = LoadWorldText(yaml, world->source_path + " (planned)");
  return {{"world", name}, {"seed", request.value("seed", 1)}, {"lidar", request.value("lidar", true)},
          {"world_yaml", yaml}, {"source", world->source_path}, {"summary", PlanSummary(planned)}};
}

JobResult RunJobInBackground(const RunJob& job, JobContext& context) {
  const nlohmann::json& planned = job.request;
  RunSpec spec;
  spec.world_yaml = planned.at("world_yaml").get<std::string>();
  spec.world_source = planned.at("source").get<std::string>() + " (planned)";
  spec.out = job.dir;
  spec.seed = planned.at("seed").get<std::uint64_t>();
  spec.lidar = planned.at("lidar").get<bool>();
  spec.parameters = {{"plan", planned["summary"]}};
  RunHooks hooks;
  auto last_progress = std::chrono::steady_clock::now() - std::chrono::seconds(1);
  std::map<std::string, double> max_error;
  hooks.progress = [&](const std::string& mission, double fraction, double mission_s) {
    const auto now = std::chrono::steady_clock::now();
    if (now - last_progress < std::chrono::milliseconds(500)) return;
    last_progress = now;
    context.Publish("progress", {{"mission", mission}, {"fraction", fraction}, {"mission_time_s", mission_s}});
  };
  hooks.observer = [&](const std::string& mission, const MissionSnapshot& s) {
    nlohmann::json robots = nlohmann::json::object();
    for (const auto& [id, truth] : s.truth) {
      nlohmann::json r = {{"truth", Position(truth)}};
      if (const auto e = s.estimate.find(id); e != s.estimate.end()) {
        const double error = (e->second.pose.world_p_body - truth.pose.world_p_body).norm();
        double& worst = max_error[mission + "/" + RobotName(id)];
        worst = std::max(worst, error);
        r["estimate"] = Position(e->second);
        r["error_m"] = error;
        r["max_error_m"] = worst;
      }
      robots[RobotName(id)] = r;
    }
    context.Publish("live", {{"mission", mission}, {"stage", CreepStageName(s.stage)}, {"fraction", s.fraction},
                             {"mission_time_s", s.mission_time_s}, {"robots", robots}});
    return !context.Cancelled();
  };
  hooks.live_frame = [&](const std::string& path) { context.Publish("frame", {{"path", path}}); };
  hooks.phase = [&](const std::string& phase) { context.Publish("phase", {{"phase", phase}}); };
  const RunOutcome outcome = ExecuteRun(spec, hooks);
  JobResult result;
  result.figures = HeadlineFigures(outcome.report);
  if (outcome.cancelled) {
    result.status = "cancelled";
    result.message = "cancelled by the operator";
  } else if (!outcome.completed) {
    result.status = "failed";
    result.message = "a mission did not reach the exit (report.json, missions)";
  }
  return result;
}

// What was computed from a run folder, kept while the folder's manifest is unchanged (a run
// still computing has no manifest yet: nothing of it is kept), at most `capacity` entries.
// Moving the review's chainage slider over a kunming run would otherwise read 60 MB of ground
// truth, the map and its mesh, and rebuild the world's surface for every picture.
template <class Value>
class FolderCache {
 public:
  explicit FolderCache(std::size_t capacity) : capacity_(capacity) {}
  std::shared_ptr<const Value> Get(const std::filesystem::path& run_dir, int variant,
                                   const std::function<Value()>& compute) {
    std::error_code ec;
    const auto stamp = std::filesystem::last_write_time(run_dir / "manifest.json", ec);
    const auto key = std::make_pair(run_dir, variant);
    std::lock_guard lock(mutex_);
    const auto it = kept_.find(key);
    if (!ec && it != kept_.end() && it->second.first == stamp) return it->second.second;
    auto value = std::make_shared<const Value>(compute());
    if (!ec) {
      if (kept_.size() >= capacity_) kept_.clear();
      kept_[key] = {stamp, value};
    }
    return value;
  }

 private:
  std::size_t capacity_;
  std::mutex mutex_;
  std::map<std::pair<std::filesystem::path, int>, std::pair<std::filesystem::file_time_type, std::shared_ptr<const Value>>> kept_;
};
using SceneCache = FolderCache<RunScene>;

// The scene the review's server pictures draw (the interior, the unrolled wall): inside a pipe
// coloured by the pipe fitted to the map, so the map's distances to the true surface (over a
// second on kunming) are loaded only for a room, whose interior shows them. The error series
// reads the same scene, so that a review's first look parses the run's trajectories once.
bool PipeScene(const std::filesystem::path& run_dir) {
  return LoadWorldFile(run_dir / "world.yaml").kind == World::Kind::kPipes;
}

std::shared_ptr<const RunScene> ReviewScene(SceneCache& cache, const std::filesystem::path& run_dir, bool distances) {
  return cache.Get(run_dir, distances ? 0 : 1, [&run_dir, distances] {
    SceneRequest request;
    request.surface_distance = distances;
    return LoadRunScene(run_dir, request);
  });
}

// Each trajectory that has errors, thinned to max_points in time order: the largest error of
// each stretch, so a spike survives thinning (as on images/ape.png).
nlohmann::json ApeSeries(SceneCache& cache, const std::filesystem::path& run_dir, int max_points) {
  const std::shared_ptr<const RunScene> scene = ReviewScene(cache, run_dir, !PipeScene(run_dir));
  nlohmann::json series = nlohmann::json::array();
  for (const SceneTrajectory& t : scene->trajectories) {
    if (t.error_m.empty() || t.chainage_m.size() != t.error_m.size()) continue;
    nlohmann::json times = nlohmann::json::array(), chainages = nlohmann::json::array(), errors = nlohmann::json::array();
    for (std::size_t i : ErrorPeaks(t.error_m, static_cast<std::size_t>(max_points))) {
      times.push_back(t.stamp_s[i]);
      chainages.push_back(t.chainage_m[i]);
      errors.push_back(t.error_m[i]);
    }
    series.push_back({{"name", t.name}, {"t_s", times}, {"chainage_m", chainages}, {"error_m", errors}, {"poses", t.error_m.size()}});
  }
  if (series.empty()) throw std::runtime_error("cooperative/leader.tum, truth/leader.tum: no estimate with its truth");
  return {{"series", series}};
}

std::string Snapshot(SceneCache& cache, const std::filesystem::path& run_dir, const std::string& view,
                     double chainage, int w, int h) {
  const auto kind = ParseViewKind(view);
  if (!kind) throw std::invalid_argument("view: '" + view + "' is not overview, interior, map, ape-plot or unrolled");
  const bool review_view = *kind == ViewKind::kInterior || *kind == ViewKind::kUnrolled;
  const std::shared_ptr<const RunScene> scene = ReviewScene(cache, run_dir, !(review_view && PipeScene(run_dir)));
  ViewOptions options;
  options.kind = *kind;
  options.chainage_m = chainage;
  options.width_px = w;
  options.height_px = h;
  try {
    return EncodePng(RenderView(*scene, options));
  } catch (const std::runtime_error& e) {
    // Off-route chainage and the like are the request's fault.
    throw std::invalid_argument(e.what());
  }
}

}  // namespace

ServerServices MakeServerServices(const std::filesystem::path& worlds_dir) {
  ServerServices s;
  s.list_worlds = [worlds_dir] {
    nlohmann::json all = nlohmann::json::array();
    for (const auto& name : BuiltinWorldNames()) all.push_back(WorldSummaryJson(LoadWorld(name)));
    for (const auto& name : ImportedWorldNames(worlds_dir)) {
      try {
        nlohmann::json j = WorldSummaryJson(*KnownWorld(worlds_dir, name));
        j["name"] = name;
        j["imported"] = true;
        all.push_back(j);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "worlds: %s skipped: %s\n", name.c_str(), e.what());
      }
    }
    return all;
  };
  s.world = [worlds_dir](const std::string& name) -> std::optional<nlohmann::json> {
    const auto world = KnownWorld(worlds_dir, name);
    if (!world) return std::nullopt;
    nlohmann::json j = WorldSummaryJson(*world);
    j["name"] = name;
    j["network"] = NetworkJson(*world);
    j["default_plan"] = PlanSummary(*world);
    j["mission"] = {{"d_max_m", world->mission.d_max_cap_m}, {"d_min_m", world->mission.d_min_m},
                    {"speed_m_s", world->mission.mover_speed_m_s}};
    j["noise_presets"] = NoisePresets();
    return j;
  };
  s.plan = [worlds_dir](const nlohmann::json& request) { return PlanRequest(worlds_dir, request); };
  s.import_world = [worlds_dir](const WorldUpload& upload) { return ImportUploadedWorld(worlds_dir, upload); };
  s.upload_dir = worlds_dir;
  s.run = RunJobInBackground;
  auto cache = std::make_shared<SceneCache>(1);  // a scene holds the map: one at a time
  s.snapshot = [cache](const std::filesystem::path& run_dir, const std::string& view, double chainage, int w, int h) {
    return Snapshot(*cache, run_dir, view, chainage, w, h);
  };
  // The series of the last few runs looked at (kunming's truth takes seconds to read).
  auto series = std::make_shared<FolderCache<nlohmann::json>>(8);
  s.ape_series = [series, cache](const std::filesystem::path& run_dir, int max_points) {
    return *series->Get(run_dir, max_points, [&] { return ApeSeries(*cache, run_dir, max_points); });
  };
  // The newest finished run's review scene, read before anyone asks (on kunming its first
  // interior picture otherwise waits seconds for the map and the trajectories).
  s.warm_up = [cache](const std::filesystem::path& run_dir) { ReviewScene(*cache, run_dir, !PipeScene(run_dir)); };
  s.inspection = [](const std::filesystem::path& run_dir, const nlohmann::json& run,
                    const nlohmann::json& observations, const std::string& format) {
    const InspectionReportInput input{run_dir, run, observations};
    return format == "csv" ? ObservationsCsv(input) : InspectionReportHtml(input);
  };
  return s;
}

int ServeCommand(const std::vector<std::string>& args) {
  const CliArgs cli("serve", args, {"host", "port", "runs", "token", "token-file", "workers", "web", "worlds"}, {});
  if (!cli.Positional().empty()) cli.Fail("unexpected argument '" + cli.Positional()[0] + "'");
  ServerConfig config;
  config.host = cli.Value("host", "127.0.0.1");
  const std::uint64_t port = cli.UnsignedValue("port", 8080);
  if (port > 65535) cli.Fail("--port must be 0 to 65535");
  config.port = static_cast<int>(port);
  config.runs_dir = cli.Value("runs", "runs");
  // The token: from a file or the environment (a command line is readable by every user of the
  // machine in /proc/PID/cmdline); --token still works, with a warning.
  if (cli.Value("token") && cli.Value("token-file")) cli.Fail("--token and --token-file: give one");
  if (cli.Value("token-file")) {
    const std::string path = cli.Value("token-file", "");
    std::ifstream in(path);
    if (!in) throw std::runtime_error(path + ": cannot read the token file");
    std::getline(in, config.token);
    while (!config.token.empty() && std::isspace(static_cast<unsigned char>(config.token.back()))) config.token.pop_back();
    if (config.token.empty()) throw std::runtime_error(path + ": the token file's first line is empty");
  } else if (cli.Value("token")) {
    config.token = cli.Value("token", "");
    std::fprintf(stderr, "warning: --token is visible to every user in the process list; prefer --token-file F or PIPESLAM_TOKEN\n");
  } else if (const char* env = std::getenv("PIPESLAM_TOKEN"); env && *env) {
    config.token = env;
  }
  if (!config.token.empty() && config.token.size() < 8) cli.Fail("the token must have at least 8 characters");
  const std::uint64_t workers = cli.UnsignedValue("workers", 1);
  if (workers < 1 || workers > 16) cli.Fail("--workers must be 1 to 16");
  config.run_workers = static_cast<int>(workers);
  config.web_dir = cli.Value("web", PIPESLAM_WEB_DIR);
  if (!std::filesystem::exists(config.web_dir / "index.html")) {
    throw std::runtime_error(config.web_dir.string() + ": no index.html (the UI folder; --web DIR)");
  }
  // SIGINT and SIGTERM stop the server from a thread of its own (no work in a signal handler).
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  const std::filesystem::path worlds_dir = cli.Value("worlds", (config.runs_dir.parent_path() / "worlds").string());
  WebServer server(config, MakeServerServices(worlds_dir));
  const int bound = server.Bind();
  std::thread stopper([&] {
    int sig = 0;
    sigwait(&signals, &sig);
    std::fprintf(stderr, "\nstopping (signal %d)\n", sig);
    server.Stop();
  });
  std::printf("pipeslam UI: http://%s:%d/%s   (runs in %s; Ctrl-C stops)\n", config.host.c_str(), bound,
              config.token.empty() ? "" : ("?token=" + MaskedToken(config.token)).c_str(), config.runs_dir.c_str());
  std::fflush(stdout);
  server.Serve();
  pthread_kill(stopper.native_handle(), SIGTERM);
  stopper.join();
  return 0;
}

}  // namespace pipeslam
