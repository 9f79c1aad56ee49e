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
#include <string>

#include "run_manager.h"

namespace pipeslam {

struct ServerConfig {
  std::string host = "127.0.0.1";
  int port = 8080;                       // 0: any free port
  std::filesystem::path runs_dir = "runs";
  std::filesystem::path web_dir;         // the UI (index.html, app.js, node_modules/three)
  std::string token;                     // required on every request when set
  int http_threads = 16;                 // each event-stream client holds one while it listens
  int run_workers = 1;                   // missions computed at once
  std::size_t max_queued_runs = 8;
  std::size_t max_body_bytes = 1 << 20;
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
  RunStore& Store() { return *store_; }

 private:
  struct Impl;
  ServerConfig config_;
  ServerServices services_;
  std::unique_ptr<RunStore> store_;
  std::unique_ptr<RunManager> manager_;
  std::unique_ptr<Impl> impl_;
};

bool IsLoopback(const std::string& host);

}  // namespace pipeslam
