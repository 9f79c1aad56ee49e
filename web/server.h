// The operator's HTTP server (cpp-httplib), embedded in the `pipeslam` process: a JSON API under
// /api, the live event stream of a run (Server-Sent Events), each run folder's files, snapshots
// rendered on demand, and the browser UI. Everything the server cannot know by itself (worlds,
// planning, running a mission, rendering a run) comes in as ServerServices from app/, which
// keeps the dependency direction app -> web -> render -> engine.
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>

#include "run_manager.h"

namespace pipeslam {

struct ServerConfig {
  std::string host = "127.0.0.1";
  int port = 8080;                       // 0: any free port
  std::filesystem::path runs_dir = "runs";
  std::filesystem::path web_dir;         // the UI (index.html, app.js, node_modules/three)
  std::string token;                     // required on every request when set
  // httplib serves a connection on one pool thread for as long as it lasts: an event stream
  // holds its thread while it listens, and so does an idle keep-alive connection until its
  // timeout (httplib 0.11 does not close on a handler's "Connection: close"). Streams are
  // capped well below the pool, so that requests always find threads; a stream beyond the cap
  // gets 503 with Retry-After. Idle threads cost address space, not memory.
  int http_threads = 256;
  int max_event_streams = 24;
  // Requests in progress from one client address (event streams included); beyond it, 429 with
  // Retry-After. On loopback every client is this machine's 127.0.0.1, so the cap matters most
  // when serving beyond it (--host). A client still sending its headers is not counted: the
  // read timeout drops it.
  int max_requests_per_address = 128;
  int read_timeout_s = 5;                // a client that sends nothing for this long is dropped
  int keep_alive_timeout_s = 2;
  int run_workers = 1;                   // missions computed at once
  std::size_t max_queued_runs = 8;
  std::size_t max_body_bytes = 1 << 20;         // JSON requests
  std::size_t max_upload_bytes = 256u << 20;    // a CAD model uploaded as a new world
};

// What a service throws for a reply other than 400 (std::invalid_argument) or 500.
struct HttpError : std::runtime_error {
  HttpError(int status_code, const std::string& message) : std::runtime_error(message), status(status_code) {}
  int status;
};

// A CAD upload: the model's bytes, its file name (for the format), and the import options.
struct WorldUpload {
  std::string name;      // the new world's name: [a-z0-9][a-z0-9_-]{0,39}
  std::string filename;  // as the operator's disk named it
  std::string unit;      // "" (the file's), or a unit the importer knows (the service checks)
  std::string up;        // "" (the format's), z or y (the service checks)
  // The body as the server received it, streamed to a file (never held in memory); the service
  // may move it. The server removes it after the call if it is still there.
  std::filesystem::path body_file;
  std::uint64_t body_bytes = 0;
};

struct ServerServices {
  std::function<nlohmann::json()> list_worlds;
  // nullopt for an unknown world.
  std::function<std::optional<nlohmann::json>(const std::string&)> world;
  // Checks a run request against its world and returns what to store with the run: at least
  // {"world": name, "seed": n, "summary": {...}}. Throws std::invalid_argument("field: why").
  std::function<nlohmann::json(const nlohmann::json&)> plan;
  RunFunction run;
  // PNG bytes of a view of a run folder. Throws std::invalid_argument for a bad view request.
  std::function<std::string(const std::filesystem::path&, const std::string& view, double chainage_m,
                            int width, int height)>
      snapshot;
  // A run's inspection report (format "html") or its observations ("csv"); run: the index's
  // record, observations: its annotations. Throws std::runtime_error("file: what") for a run
  // folder without its results.
  std::function<std::string(const std::filesystem::path& run_dir, const nlohmann::json& run,
                            const nlohmann::json& observations, const std::string& format)>
      inspection;
  // A run's position errors for the review's plot: {"series": [{"name", "t_s", "chainage_m",
  // "error_m"}]}, each thinned to at most max_points (the largest error of each stretch kept).
  // Throws std::runtime_error("file: what") for a folder without trajectories.
  std::function<nlohmann::json(const std::filesystem::path& run_dir, int max_points)> ape_series;
  // Called once at start, on a thread of its own, with the newest finished run's folder: reads
  // what its review will ask for first (optional).
  std::function<void(const std::filesystem::path& run_dir)> warm_up;
  // Imports an uploaded model as a new world and returns the import summary with "world": name.
  // Throws std::invalid_argument (400), HttpError (409 name taken, 422 model refused).
  std::function<nlohmann::json(const WorldUpload&)> import_world;
  // Where the server streams upload bodies (the same file system as the worlds, so that a
  // move is a rename); empty: the runs folder.
  std::filesystem::path upload_dir;
};

class WebServer {
 public:
  // Refuses (std::invalid_argument) a non-loopback host without a token. Opens the run index,
  // marks runs a dead server left running as interrupted, imports run folders it does not know.
  WebServer(ServerConfig config, ServerServices services);
  ~WebServer();
  WebServer(const WebServer&) = delete;
  WebServer& operator=(const WebServer&) = delete;

  int Bind();    // returns the port; throws std::runtime_error if it cannot bind
  void Serve();  // blocks until Stop()
  void Stop();
  // The session's CSRF token: state-changing requests carry it as X-CSRF-Token (GET
  // /api/session gives it to the page).
  const std::string& CsrfToken() const { return csrf_; }

 private:
  struct Impl;
  // The constructor's steps: the transport, the checks every request passes, then the routes
  // by resource (registered in this order: httplib takes the first route that matches).
  void ConfigureTransport();
  void GuardRequests();
  void AddWorldRoutes();
  void AddPlanRoutes();
  void AddRunRoutes();
  void AddFileRoutes();
  void AddAnnotationRoutes();
  void ServeUi();
  ServerConfig config_;
  std::string csrf_;
  ServerServices services_;
  std::unique_ptr<RunStore> store_;
  std::unique_ptr<RunManager> manager_;
  std::unique_ptr<Impl> impl_;
};

bool IsLoopback(const std::string& host);
// A token as it may be printed: its first and last two characters, stars between.
std::string MaskedToken(const std::string& token);
// A world name an upload may take and a request may name: 1 to 40 of a-z, 0-9, '_' and '-',
// starting with a letter or digit (so it is also a safe folder name).
bool IsWorldName(const std::string& name);

}  // namespace pipeslam
