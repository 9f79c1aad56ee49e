// The HTTP API against an in-process server, through a real HTTP client (cpp-httplib's), with
// stand-in services: the routes, validation, security and the run life cycle are the server's,
// whatever computes the runs.
#include <gtest/gtest.h>
#include <unistd.h>
#include <sys/socket.h>
#include <netinet/in.h>
#include <arpa/inet.h>
#include <httplib.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <thread>

#include "server.h"

namespace pipeslam {
namespace {

// A run that writes a small folder and publishes progress; "slow" runs wait to be cancelled.
JobResult FakeRun(const RunJob& job, JobContext& context) {
  std::filesystem::create_directories(job.dir / "images");
  std::ofstream(job.dir / "report.json") << R"({"methods": {"cooperative": {"ape": {"rmse": 0.05}}}})";
  std::ofstream(job.dir / "images" / "overview.png") << "not really a png";
  std::ofstream(job.dir / "manifest.json") << R"({"files": [{"path": "report.json", "kind": "report", "bytes": 10}]})";
  const bool slow = job.request.value("slow", false);
  for (int i = 0; i < (slow ? 600 : 3); ++i) {
    context.Publish("progress", {{"fraction", i / 3.0}});
    if (context.Cancelled()) return {"cancelled", "cancelled by the operator", {}};
    std::this_thread::sleep_for(std::chrono::milliseconds(slow ? 50 : 20));
  }
  return {"finished", "", {{"cooperative", 0.05}}};
}

ServerServices FakeServices() {
  ServerServices s;
  s.list_worlds = [] { return nlohmann::json::array({{{"name", "room"}}}); };
  s.world = [](const std::string& name) -> std::optional<nlohmann::json> {
    if (name != "room") return std::nullopt;
    return nlohmann::json{{"name", "room"}};
  };
  s.plan = [](const nlohmann::json& request) {
    if (request["world"] != "room") throw std::invalid_argument("world: no built-in world '" + request["world"].get<std::string>() + "'");
    return nlohmann::json{{"world", "room"}, {"seed", request.value("seed", 1)}, {"slow", request.value("label", "") == "slow"},
                          {"summary", {{"length_m", 30.0}}}};
  };
  s.run = FakeRun;
  s.snapshot = [](const std::filesystem::path&, const std::string& view, double, int, int) -> std::string {
    if (view != "overview") throw std::invalid_argument("view: '" + view + "' is not a view");
    return "PNG";
  };
  s.ape_series = [](const std::filesystem::path& run_dir, int points) -> nlohmann::json {
    if (!std::filesystem::exists(run_dir / "report.json")) throw std::runtime_error("cooperative/leader.tum: missing");
    return {{"series", nlohmann::json::array()}, {"points", points}};
  };
  // Echoes what the server handed over: the run's record and its annotations.
  s.inspection = [](const std::filesystem::path& run_dir, const nlohmann::json& run, const nlohmann::json& observations,
                    const std::string& format) -> std::string {
    if (!std::filesystem::exists(run_dir / "report.json")) throw std::runtime_error("report.json: missing");
    return format + " " + run["id"].get<std::string>() + " " + observations.dump();
  };
  return s;
}

class Server : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("pipeslam_server_test_" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
    Start("");
  }
  void TearDown() override {
    Stop();
    std::filesystem::remove_all(dir_);
  }
  void Start(const std::string& token, const std::function<void(ServerConfig&)>& adjust = {}) {
    ServerConfig config;
    config.port = 0;
    config.runs_dir = dir_;
    config.token = token;
    if (adjust) adjust(config);
    config.web_dir = dir_ / "ui";
    std::filesystem::create_directories(config.web_dir);
    std::ofstream(config.web_dir / "index.html") << "<!doctype html><title>ui</title>";
    server_ = std::make_unique<WebServer>(config, FakeServices());
    port_ = server_->Bind();
    thread_ = std::thread([this] { server_->Serve(); });
    client_ = std::make_unique<httplib::Client>("127.0.0.1", port_);
    client_->set_read_timeout(10, 0);
    client_->set_default_headers({{"X-CSRF-Token", server_->CsrfToken()}});
  }
  // A client that sends no CSRF header, as a page of another origin would.
  std::unique_ptr<httplib::Client> Bare() {
    auto c = std::make_unique<httplib::Client>("127.0.0.1", port_);
    c->set_read_timeout(10, 0);
    return c;
  }
  void Stop() {
    if (!server_) return;
    server_->Stop();
    thread_.join();
    server_.reset();
  }
  nlohmann::json Json(const httplib::Result& r) { return nlohmann::json::parse(r->body); }
  std::string CreateRun(const std::string& body) {
    auto r = client_->Post("/api/runs", body, "application/json");
    EXPECT_EQ(r->status, 201) << r->body;
    return Json(r)["id"];
  }
  std::string WaitForStatus(const std::string& id, const std::string& wanted) {
    for (int i = 0; i < 200; ++i) {
      auto r = client_->Get(("/api/runs/" + id).c_str());
      if (Json(r)["status"] == wanted) return wanted;
      std::this_thread::sleep_for(std::chrono::milliseconds(25));
    }
    return Json(client_->Get(("/api/runs/" + id).c_str()))["status"];
  }

  std::filesystem::path dir_;
  std::unique_ptr<WebServer> server_;
  std::thread thread_;
  std::unique_ptr<httplib::Client> client_;
  int port_ = 0;
};

TEST_F(Server, WorldsAndTheUi) {
  auto r = client_->Get("/api/worlds");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(Json(r)[0]["name"], "room");
  EXPECT_EQ(client_->Get("/api/worlds/room")->status, 200);
  r = client_->Get("/api/worlds/atlantis");
  EXPECT_EQ(r->status, 404);
  EXPECT_NE(r->body.find("atlantis"), std::string::npos);
  r = client_->Get("/");
  EXPECT_EQ(r->status, 200);
  EXPECT_NE(r->body.find("<title>ui</title>"), std::string::npos);
  r = client_->Get("/api/no/such/route");
  EXPECT_EQ(r->status, 404);
  EXPECT_NE(Json(r)["error"].get<std::string>().find("no such route"), std::string::npos);
}

TEST_F(Server, BadRunRequestsGet400NamingTheField) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"{\"world\": ", "body: not JSON"},
      {"[1, 2]", "body: expected a JSON object"},
      {"{}", "world: required"},
      {R"({"world": "room", "sed": 1})", "sed: not a known field"},
      {R"({"world": "room", "seed": "one"})", "seed: expected an integer"},
      {R"({"world": "room", "seed": -3})", "seed: must be 0 to"},
      {R"({"world": "room", "lidar": "yes"})", "lidar: expected a boolean"},
      {R"({"world": "room", "d_max_m": "far"})", "d_max_m: expected a number"},
      {R"({"world": "atlantis"})", "world: no built-in world 'atlantis'"}};
  for (const auto& [body, message] : cases) {
    auto r = client_->Post("/api/runs", body, "application/json");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 400) << body;
    EXPECT_NE(Json(r)["error"].get<std::string>().find(message), std::string::npos) << body << " -> " << r->body;
  }
  EXPECT_EQ(Json(client_->Get("/api/runs")).size(), 0u);  // nothing was created
  // Bodies are size-limited.
  auto r = client_->Post("/api/runs", std::string(2 << 20, ' '), "application/json");
  EXPECT_EQ(r->status, 413);
}

TEST_F(Server, RunLifeCycleWithTheEventStream) {
  const std::string id = CreateRun(R"({"world": "room", "seed": 4})");
  // The event stream ends when the run does, with its final status.
  std::string stream;
  auto r = client_->Get(("/api/runs/" + id + "/events").c_str(), [&](const char* data, size_t n) {
    stream.append(data, n);
    return true;
  });
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->get_header_value("Content-Type"), "text/event-stream");
  EXPECT_NE(stream.find("event: status\ndata: {\"status\":\"queued\"}"), std::string::npos) << stream;
  EXPECT_NE(stream.find("event: progress"), std::string::npos);
  EXPECT_NE(stream.find("\"status\":\"finished\""), std::string::npos) << stream;
  auto run = Json(client_->Get(("/api/runs/" + id).c_str()));
  EXPECT_EQ(run["status"], "finished");
  EXPECT_EQ(run["seed"], 4);
  EXPECT_DOUBLE_EQ(run["report"]["methods"]["cooperative"]["ape"]["rmse"].get<double>(), 0.05);
  // Files of the run folder, and nothing outside it.
  r = client_->Get(("/api/runs/" + id + "/files/images/overview.png").c_str());
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->body, "not really a png");
  EXPECT_EQ(r->get_header_value("Content-Type"), "image/png");
  EXPECT_EQ(client_->Get(("/api/runs/" + id + "/files/images/none.png").c_str())->status, 404);
  for (const std::string bad : {"../pipeslam.sqlite", "images/../../pipeslam.sqlite", "%2e%2e/pipeslam.sqlite",
                                "..%2f..%2fetc%2fpasswd"}) {
    r = client_->Get(("/api/runs/" + id + "/files/" + bad).c_str());
    EXPECT_EQ(r->status, 400) << bad << ": " << r->body;
  }
  r = client_->Get("/api/runs/..%2f..%2fetc/files/passwd");
  EXPECT_GE(r->status, 400);
  EXPECT_EQ(r->body.find("root:"), std::string::npos);
  EXPECT_EQ(client_->Get("/api/runs/nosuchrun")->status, 404);
  // Snapshots: the service's refusal is a 400.
  EXPECT_EQ(client_->Get(("/api/runs/" + id + "/snapshot?view=overview").c_str())->body, "PNG");
  EXPECT_EQ(client_->Get(("/api/runs/" + id + "/snapshot?view=sideways").c_str())->status, 400);
  EXPECT_EQ(client_->Get(("/api/runs/" + id + "/snapshot?chainage=abc").c_str())->status, 400);
  EXPECT_EQ(client_->Get(("/api/runs/" + id + "/snapshot?size=99999x2").c_str())->status, 400);
  // A finished run cannot be cancelled; it can be deleted.
  EXPECT_EQ(client_->Post(("/api/runs/" + id + "/cancel").c_str(), "", "application/json")->status, 409);
  EXPECT_EQ(client_->Delete(("/api/runs/" + id).c_str())->status, 204);
  EXPECT_FALSE(std::filesystem::exists(dir_ / id));
  EXPECT_EQ(client_->Get(("/api/runs/" + id).c_str())->status, 404);
}

TEST_F(Server, CancelARunningRunAndDeleteOnlyWhenDone) {
  const std::string id = CreateRun(R"({"world": "room", "label": "slow"})");
  EXPECT_EQ(WaitForStatus(id, "running"), "running");
  EXPECT_EQ(client_->Delete(("/api/runs/" + id).c_str())->status, 409);
  // The server answers while the run computes.
  EXPECT_EQ(client_->Get("/api/runs")->status, 200);
  EXPECT_EQ(client_->Post(("/api/runs/" + id + "/cancel").c_str(), "", "application/json")->status, 202);
  EXPECT_EQ(WaitForStatus(id, "cancelled"), "cancelled");
  EXPECT_EQ(client_->Delete(("/api/runs/" + id).c_str())->status, 204);
}

TEST_F(Server, AnnotationsAreValidatedAndKeptAcrossARestart) {
  const std::string id = CreateRun(R"({"world": "room"})");
  EXPECT_EQ(WaitForStatus(id, "finished"), "finished");
  const std::string path = "/api/runs/" + id + "/annotations";
  auto r = client_->Post(path.c_str(), R"({"chainage_m": 12.5, "note": "joint offset"})", "application/json");
  ASSERT_EQ(r->status, 201) << r->body;
  for (const std::string bad : {R"({"chainage_m": -1, "note": "x"})", R"({"chainage_m": 1e308, "note": "x"})", R"({"chainage_m": 3})",
                                R"({"chainage_m": 3, "note": ""})", R"({"chainage_m": 3, "note": "x", "colour": 1})", "nope"}) {
    EXPECT_EQ(client_->Post(path.c_str(), bad, "application/json")->status, 400) << bad;
  }
  Stop();
  Start("");
  r = client_->Get(path.c_str());
  ASSERT_EQ(r->status, 200);
  const auto list = Json(r);
  ASSERT_EQ(list.size(), 1u);
  EXPECT_EQ(list[0]["note"], "joint offset");
  EXPECT_DOUBLE_EQ(list[0]["chainage_m"].get<double>(), 12.5);
  EXPECT_EQ(client_->Delete((path + "/" + std::to_string(list[0]["id"].get<long>())).c_str())->status, 204);
  EXPECT_EQ(client_->Delete((path + "/999").c_str())->status, 404);
}

TEST_F(Server, TheInspectionReportItsObservationsCsvAndTheErrorSeries) {
  const std::string id = CreateRun(R"({"world": "room"})");
  EXPECT_EQ(WaitForStatus(id, "finished"), "finished");
  const std::string base = "/api/runs/" + id;
  ASSERT_EQ(client_->Post((base + "/annotations").c_str(), R"({"chainage_m": 4.5, "note": "crack"})", "application/json")->status, 201);
  auto r = client_->Get((base + "/report").c_str());
  ASSERT_EQ(r->status, 200) << r->body;
  EXPECT_EQ(r->get_header_value("Content-Type"), "text/html; charset=utf-8");
  EXPECT_EQ(r->body.rfind("html " + id + " [", 0), 0u) << r->body;
  EXPECT_NE(r->body.find("\"note\":\"crack\""), std::string::npos) << r->body;
  r = client_->Get((base + "/observations.csv").c_str());
  ASSERT_EQ(r->status, 200);
  EXPECT_EQ(r->get_header_value("Content-Type"), "text/csv; charset=utf-8");
  EXPECT_NE(r->get_header_value("Content-Disposition").find(id + "-observations.csv"), std::string::npos);
  EXPECT_EQ(r->body.rfind("csv " + id, 0), 0u);
  r = client_->Get((base + "/ape-series").c_str());
  ASSERT_EQ(r->status, 200);
  EXPECT_EQ(Json(r)["points"], 1500);
  EXPECT_EQ(Json(client_->Get((base + "/ape-series?points=300").c_str()))["points"], 300);
  for (const char* bad : {"?points=", "?points=5", "?points=1e9", "?points=12x"}) {
    EXPECT_EQ(client_->Get((base + "/ape-series" + bad).c_str())->status, 400) << bad;
  }
  EXPECT_EQ(client_->Get("/api/runs/nope/ape-series")->status, 404);
  EXPECT_EQ(client_->Get("/api/runs/nope/report")->status, 404);
  EXPECT_EQ(client_->Get("/api/runs/nope/observations.csv")->status, 404);
  // A run without its results: 409 with the reason, no server path in it.
  std::filesystem::remove(dir_ / id / "report.json");
  r = client_->Get((base + "/report").c_str());
  EXPECT_EQ(r->status, 409);
  EXPECT_NE(Json(r)["error"].get<std::string>().find("report.json: missing"), std::string::npos) << r->body;
  EXPECT_EQ(Json(r)["error"].get<std::string>().find(dir_.string()), std::string::npos) << r->body;
  EXPECT_EQ(client_->Get((base + "/ape-series").c_str())->status, 409);
}

TEST_F(Server, ARunLeftRunningByADeadServerIsMarkedInterrupted) {
  Stop();
  {
    RunStore store(dir_);
    RunRecord r;
    r.id = "room-s1-dead";
    r.world = "room";
    r.status = "running";
    r.created_at = UtcNow();
    store.Add(r);
  }
  // A finished folder the index never saw (copied in by hand) is imported.
  std::filesystem::create_directories(dir_ / "copied-run");
  std::ofstream(dir_ / "copied-run" / "manifest.json") << R"({"world": {"name": "kunming"}, "seed": 7, "files": []})";
  std::ofstream(dir_ / "copied-run" / "report.json") << R"({"methods": {}})";
  Start("");
  auto run = Json(client_->Get("/api/runs/room-s1-dead"));
  EXPECT_EQ(run["status"], "interrupted");
  run = Json(client_->Get("/api/runs/copied-run"));
  EXPECT_EQ(run["status"], "finished");
  EXPECT_EQ(run["world"], "kunming");
  EXPECT_EQ(run["seed"], 7);
}

// An index rebuilt from the folders (the database lost) keeps what each run's own status.json
// says: a cancelled run stays cancelled (it turned "finished"), a run cut off while running is
// interrupted and listed (it disappeared), and both can be deleted through the API.
TEST_F(Server, AnIndexRebuiltFromTheFoldersKeepsEachRunsOwnStatus) {
  const std::string finished = CreateRun(R"({"world": "room", "seed": 4})");
  WaitForStatus(finished, "finished");
  const std::string cancelled = CreateRun(R"({"world": "room", "seed": 5, "label": "slow"})");
  WaitForStatus(cancelled, "running");
  ASSERT_EQ(client_->Post(("/api/runs/" + cancelled + "/cancel").c_str(), "", "application/json")->status, 202);
  WaitForStatus(cancelled, "cancelled");
  Stop();
  for (const char* db : {"pipeslam.sqlite", "pipeslam.sqlite-wal", "pipeslam.sqlite-shm", "pipeslam.sqlite-journal"}) {
    std::filesystem::remove(dir_ / db);
  }
  // A folder whose run a killed CLI left: status.json says running, no report.
  std::filesystem::create_directories(dir_ / "cut-off");
  std::ofstream(dir_ / "cut-off" / "status.json") << R"({"status": "running", "message": ""})";
  Start("");
  EXPECT_EQ(Json(client_->Get(("/api/runs/" + finished).c_str()))["status"], "finished");
  EXPECT_EQ(Json(client_->Get(("/api/runs/" + cancelled).c_str()))["status"], "cancelled");
  EXPECT_EQ(Json(client_->Get("/api/runs/cut-off"))["status"], "interrupted");
  EXPECT_EQ(client_->Delete("/api/runs/cut-off")->status, 204);
  EXPECT_FALSE(std::filesystem::exists(dir_ / "cut-off"));
}

// A run made on the command line has no plan summary: the review's chainage slider takes the
// route's length from its manifest (kunming's stopped at 100 m of 3681 m).
TEST_F(Server, ARunFromTheCommandLineGivesItsRouteLength) {
  Stop();
  std::filesystem::create_directories(dir_ / "from-cli");
  std::ofstream(dir_ / "from-cli" / "status.json") << R"({"status": "finished", "message": ""})";
  std::ofstream(dir_ / "from-cli" / "manifest.json")
      << R"({"command": "run", "seed": 1, "files": [], "world": {"name": "kunming", "mission_route_length_m": 3680.99}})";
  Start("");
  const auto run = Json(client_->Get("/api/runs/from-cli"));
  EXPECT_EQ(run["status"], "finished");
  ASSERT_TRUE(run.contains("route_length_m")) << run.dump();
  EXPECT_DOUBLE_EQ(run["route_length_m"].get<double>(), 3680.99);
  // An annotation must lie on that route (99 999 m was accepted on a 179 m run).
  const std::string path = "/api/runs/from-cli/annotations";
  auto r = client_->Post(path.c_str(), R"({"chainage_m": 5000, "note": "past the exit"})", "application/json");
  EXPECT_EQ(r->status, 400);
  EXPECT_NE(r->body.find("beyond the end of this run's route (3681.0 m)"), std::string::npos) << r->body;
  r = client_->Post(path.c_str(), R"({"chainage_m": 3680.5, "note": "at the exit"})", "application/json");
  EXPECT_EQ(r->status, 201) << r->body;
}

TEST_F(Server, TokenIsCheckedOnEveryRequest) {
  Stop();
  Start("s3cret-token");
  EXPECT_EQ(client_->Get("/api/runs")->status, 401);
  EXPECT_EQ(client_->Get("/")->status, 401);
  EXPECT_EQ(client_->Get("/api/runs?token=wrong")->status, 401);
  EXPECT_EQ(client_->Get("/api/runs?token=s3cret-tokeN")->status, 401);
  EXPECT_EQ(client_->Get("/api/runs?token=s3cret-token-and-more")->status, 401);
  const auto first = client_->Get("/api/runs?token=s3cret-token");
  EXPECT_EQ(first->status, 200);
  // The first visit with the token leaves a cookie, so that the page's scripts (fetched
  // without the parameter) load.
  const std::string cookie = first->get_header_value("Set-Cookie");
  EXPECT_NE(cookie.find("pipeslam_token=s3cret-token"), std::string::npos) << cookie;
  EXPECT_NE(cookie.find("HttpOnly"), std::string::npos);
  EXPECT_NE(cookie.find("SameSite=Strict"), std::string::npos);
  EXPECT_EQ(client_->Get("/index.html", {{"Cookie", "other=1; pipeslam_token=s3cret-token"}})->status, 200);
  EXPECT_EQ(client_->Get("/index.html", {{"Cookie", "pipeslam_token=nope"}})->status, 401);
  httplib::Headers headers = {{"Authorization", "Bearer s3cret-token"}};
  EXPECT_EQ(client_->Get("/api/worlds", headers)->status, 200);
  EXPECT_EQ(MaskedToken("s3cret-token"), "s3********en");
  // Beyond loopback only with a token.
  ServerConfig open;
  open.host = "0.0.0.0";
  open.runs_dir = dir_;
  EXPECT_THROW(WebServer(open, FakeServices()), std::invalid_argument);
}

// A page of another origin, a rebound DNS name, a request without the session's CSRF header
// or with a form's content type: all refused before anything runs.
TEST_F(Server, CrossOriginAndForgedRequestsAreRefused) {
  const std::string run = R"({"world": "room", "seed": 3})";
  auto bare = Bare();
  // no-cors fetch from another site: text/plain, no custom header, the other site's Origin.
  auto r = bare->Post("/api/runs", {{"Origin", "http://evil.example"}}, run, "text/plain");
  EXPECT_EQ(r->status, 403) << r->body;
  r = bare->Post("/api/runs", run, "application/json");  // no CSRF header
  EXPECT_EQ(r->status, 403) << r->body;
  EXPECT_NE(r->body.find("X-CSRF-Token"), std::string::npos);
  r = client_->Post("/api/runs", {{"Origin", "http://evil.example"}}, run, "application/json");
  EXPECT_EQ(r->status, 403) << r->body;
  r = client_->Post("/api/runs", run, "text/plain");  // right token, a form's type
  EXPECT_EQ(r->status, 415) << r->body;
  r = client_->Post("/api/worlds?name=x&filename=a.stl", "solid x\nendsolid x\n", "text/plain");
  EXPECT_EQ(r->status, 415) << r->body;
  // DNS rebinding: a name that resolves here but is not this server's.
  r = client_->Get("/api/runs", {{"Host", "evil.example:8080"}});
  EXPECT_EQ(r->status, 403) << r->body;
  EXPECT_EQ(Json(client_->Get("/api/runs")).size(), 0u);  // none of the above started a run
  // The same origin with the session's token is served.
  const auto session = Json(bare->Get("/api/session"));
  EXPECT_EQ(session["csrf"], server_->CsrfToken());
  r = bare->Post("/api/runs",
                 {{"Origin", "http://127.0.0.1:" + std::to_string(port_)}, {"X-CSRF-Token", session["csrf"].get<std::string>()}},
                 run, "application/json");
  EXPECT_EQ(r->status, 201) << r->body;
  WaitForStatus(Json(r)["id"], "finished");
  // DELETE needs the header too.
  EXPECT_EQ(bare->Delete(("/api/runs/" + Json(r)["id"].get<std::string>()).c_str())->status, 403);
}

// The process's peak resident memory so far, in MB.
double PeakRssMb() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  }
  return 0.0;
}

// Uploads stream to disk: four 64 MB models sent side by side raise the server's peak memory by
// far less than one of them (they used to be held whole, each in its request).
TEST_F(Server, UploadsSideBySideAreStreamedNotHeldInMemory) {
  Stop();
  std::atomic<std::uint64_t> received{0};
  ServerConfig config;
  config.port = 0;
  config.runs_dir = dir_;
  ServerServices services = FakeServices();
  services.import_world = [&received](const WorldUpload& u) {
    received += std::filesystem::file_size(u.body_file);
    return nlohmann::json{{"bytes", u.body_bytes}};
  };
  server_ = std::make_unique<WebServer>(config, services);
  port_ = server_->Bind();
  thread_ = std::thread([this] { server_->Serve(); });
  const std::string csrf = server_->CsrfToken();
  const std::size_t size = 64u << 20;
  const double before = PeakRssMb();
  std::vector<std::thread> clients;
  std::atomic<int> created{0};
  for (int i = 0; i < 4; ++i) {
    clients.emplace_back([&, i] {
      httplib::Client c("127.0.0.1", port_);
      c.set_read_timeout(60, 0);
      c.set_write_timeout(60, 0);
      // The client's side streams too, a 1 MB block at a time, so the figure is the server's.
      const std::string block(1 << 20, static_cast<char>('a' + i));
      auto r = c.Post(("/api/worlds?name=m" + std::to_string(i) + "&filename=m.stl").c_str(),
                      {{"X-CSRF-Token", csrf}}, size,
                      [&block](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
                        sink.write(block.data(), std::min(length, block.size() - offset % block.size()));
                        return true;
                      },
                      "application/octet-stream");
      if (r && r->status == 201) ++created;
    });
  }
  for (auto& t : clients) t.join();
  EXPECT_EQ(created.load(), 4);
  EXPECT_EQ(received.load(), 4ull * size);
  EXPECT_LT(PeakRssMb() - before, 60.0) << "peak before " << before << " MB";
  // Over the limit by its Content-Length: refused before a byte is read.
  httplib::Client c("127.0.0.1", port_);
  auto r = c.Post("/api/worlds?name=big&filename=b.stl", {{"X-CSRF-Token", csrf}}, std::size_t{300u << 20},
                  [](std::size_t, std::size_t, httplib::DataSink&) { return false; }, "application/octet-stream");
  if (r) {
    EXPECT_EQ(r->status, 413);
  }
  // A JSON body over its limit gets 413 (read up to 4 MB, so that the client sees the reply).
  httplib::Client json("127.0.0.1", port_);
  auto j = json.Post("/api/plan", {{"X-CSRF-Token", csrf}}, std::string(2 << 20, ' '), "application/json");
  ASSERT_TRUE(j);
  EXPECT_EQ(j->status, 413);
}

// A raw loopback connection that sends `text` and then only holds (or trickles more).
int Connect(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

// The load the availability issue measured: 200 event-stream clients on a running run and 20
// clients trickling a header line a second, all on loopback; meanwhile the API answers. (Bounded:
// about 6 s.)
TEST_F(Server, EventStreamsAndSlowClientsDoNotHoldTheApi) {
  const std::string id = CreateRun(R"({"world": "room", "label": "slow"})");
  ASSERT_EQ(WaitForStatus(id, "running"), "running");
  std::vector<int> sockets;
  const std::string events = "GET /api/runs/" + id + "/events HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n";
  for (int i = 0; i < 200; ++i) {
    const int fd = Connect(port_);
    ASSERT_GE(fd, 0);
    ASSERT_EQ(::send(fd, events.data(), events.size(), MSG_NOSIGNAL), static_cast<ssize_t>(events.size()));
    sockets.push_back(fd);
  }
  std::vector<int> slow;
  for (int i = 0; i < 20; ++i) {
    const int fd = Connect(port_);
    ASSERT_GE(fd, 0);
    const std::string start = "GET /api/runs HTTP/1.1\r\n";
    ::send(fd, start.data(), start.size(), MSG_NOSIGNAL);
    slow.push_back(fd);
  }
  std::atomic<bool> done{false};
  std::thread trickle([&] {
    for (int k = 0; !done; ++k) {
      for (const int fd : slow) {
        const std::string line = "X-Slow-" + std::to_string(k) + ": 1\r\n";
        ::send(fd, line.data(), line.size(), MSG_NOSIGNAL);
      }
      for (int w = 0; w < 10 && !done; ++w) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // right after the burst
  std::vector<double> ms;
  httplib::Client api("127.0.0.1", port_);
  api.set_read_timeout(30, 0);
  for (int i = 0; i < 100; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto r = api.Get("/api/runs");
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 200);
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
  }
  std::sort(ms.begin(), ms.end());
  const double p99 = ms[98];
  std::printf("GET /api/runs under load: median %.2f ms, p99 %.2f ms, max %.2f ms\n", ms[50], p99, ms.back());
  EXPECT_LT(p99, 100.0) << "GET /api/runs p99 " << p99 << " ms, max " << ms.back() << " ms";
  EXPECT_LT(ms.back(), 1000.0) << "the slowest GET /api/runs";
  // The streams beyond the cap were told to come back (503), not left hanging.
  int refused = 0;
  for (const int fd : sockets) {
    char buffer[256] = {};
    const ssize_t n = ::recv(fd, buffer, sizeof(buffer) - 1, MSG_DONTWAIT);
    const std::string reply = n > 0 ? std::string(buffer, static_cast<std::size_t>(n)) : std::string();
    if (reply.find(" 503 ") != std::string::npos || reply.find(" 429 ") != std::string::npos) ++refused;
  }
  EXPECT_GE(refused, 200 - ServerConfig{}.max_event_streams);
  // (A stream refused at the burst's peak may have met the per-address cap first: 429.)
  done = true;
  trickle.join();
  for (const int fd : sockets) ::close(fd);
  for (const int fd : slow) ::close(fd);
  EXPECT_EQ(client_->Post(("/api/runs/" + id + "/cancel").c_str(), "", "application/json")->status, 202);
  WaitForStatus(id, "cancelled");
}

TEST_F(Server, PutAndPatchAreAnsweredAtOnceWith405) {
  const auto t0 = std::chrono::steady_clock::now();
  auto r = client_->Put("/api/runs", "", "application/json");
  EXPECT_EQ(r->status, 405);
  EXPECT_EQ(r->get_header_value("Allow"), "GET, POST, DELETE");
  EXPECT_EQ(client_->Patch("/api/runs/x", "{}", "application/json")->status, 405);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 2.0);
}

// A second server on a port in use is refused (httplib's default SO_REUSEPORT let two listen
// and split the requests).
TEST_F(Server, ASecondServerOnAPortInUseCannotBind) {
  ServerConfig config;
  config.port = port_;
  config.runs_dir = dir_ / "other";
  WebServer second(config, FakeServices());
  try {
    second.Bind();
    FAIL() << "bound a port that is in use";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot bind"), std::string::npos) << e.what();
  }
}

// One address holds at most max_requests_per_address requests at once (event streams count for
// as long as they last); beyond that it is told 429 and when to come back, and its count falls
// as its requests end.
TEST_F(Server, OneAddressIsCappedInRequestsInProgress) {
  Stop();
  Start("", [](ServerConfig& c) { c.max_requests_per_address = 3; });
  const std::string id = CreateRun(R"({"world": "room", "label": "slow"})");
  ASSERT_EQ(WaitForStatus(id, "running"), "running");
  const std::string events = "GET /api/runs/" + id + "/events HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n";
  // Three streams, each served (its first bytes say 200). A request's count is released just
  // after its reply is written, so the previous reply's may still be held for a moment: retry.
  std::vector<int> streams;
  for (int attempt = 0; streams.size() < 3 && attempt < 100; ++attempt) {
    const int fd = Connect(port_);
    ASSERT_GE(fd, 0);
    ASSERT_EQ(::send(fd, events.data(), events.size(), MSG_NOSIGNAL), static_cast<ssize_t>(events.size()));
    char buffer[64] = {};
    ASSERT_GT(::recv(fd, buffer, sizeof(buffer) - 1, 0), 0);
    if (std::string(buffer).find(" 200 ") != std::string::npos) {
      streams.push_back(fd);
    } else {
      EXPECT_NE(std::string(buffer).find(" 429 "), std::string::npos) << buffer;
      ::close(fd);
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  ASSERT_EQ(streams.size(), 3u);
  const auto refused = client_->Get("/api/runs");
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->status, 429);
  EXPECT_EQ(refused->get_header_value("Retry-After"), "2");
  EXPECT_NE(refused->body.find("127.0.0.1 has 3 requests in progress"), std::string::npos) << refused->body;
  // Refused requests hold nothing: the same holds a second time, and still three are served.
  EXPECT_EQ(client_->Get("/api/runs")->status, 429);
  for (const int fd : streams) ::close(fd);
  // The streams' threads notice the closed sockets at their next event (every 50 ms here).
  int status = 0;
  for (int i = 0; i < 100 && status != 200; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    status = client_->Get("/api/runs")->status;
  }
  EXPECT_EQ(status, 200);
  // Sequential requests on one keep-alive connection count once each, not cumulatively.
  for (int i = 0; i < 10; ++i) EXPECT_EQ(client_->Get("/api/runs")->status, 200);
  EXPECT_EQ(client_->Post(("/api/runs/" + id + "/cancel").c_str(), "", "application/json")->status, 202);
  WaitForStatus(id, "cancelled");
}

// An upload without the token is refused on its headers: the server answers before a byte of
// its 250 MB body is sent (a probe of eight such uploads at once held the server at 124 MB).
TEST_F(Server, AnUnauthenticatedUploadIsRefusedBeforeItsBodyIsSent) {
  Stop();
  Start("s3cret-token");
  const int fd = Connect(port_);
  ASSERT_GE(fd, 0);
  const std::string headers =
      "POST /api/worlds?name=big&filename=big.stl HTTP/1.1\r\nHost: 127.0.0.1\r\n"
      "Content-Type: application/octet-stream\r\nContent-Length: 250000000\r\n\r\n";
  ASSERT_EQ(::send(fd, headers.data(), headers.size(), MSG_NOSIGNAL), static_cast<ssize_t>(headers.size()));
  timeval wait{5, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &wait, sizeof(wait));
  char buffer[256] = {};
  const ssize_t n = ::recv(fd, buffer, sizeof(buffer) - 1, 0);
  ::close(fd);
  ASSERT_GT(n, 0) << "no reply before the body";
  EXPECT_NE(std::string(buffer).find(" 401 "), std::string::npos) << buffer;
}

}  // namespace
}  // namespace pipeslam
