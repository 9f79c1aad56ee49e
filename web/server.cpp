#include "server.h"

#include <httplib.h>
#include <sys/socket.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <optional>
#include <mutex>
#include <random>
#include <regex>
#include <set>
#include <thread>
#include <unordered_map>

namespace pipeslam {

namespace {

const char* kJson = "application/json";

void Reply(httplib::Response& res, int status, const nlohmann::json& body) {
  res.status = status;
  // Messages can quote a file's bytes: invalid UTF-8 is replaced, never thrown.
  res.set_content(body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace), kJson);
}

// A run's route length: its manifest's world summary (a finished run, also one made on the
// command line), else its plan's summary (a run started here, before it finishes).
std::optional<double> RouteLengthOf(const nlohmann::json& manifest, const RunRecord& r) {
  const auto world = manifest.find("world");
  if (world != manifest.end() && world->is_object() && world->contains("mission_route_length_m") &&
      (*world)["mission_route_length_m"].is_number()) {
    return (*world)["mission_route_length_m"].get<double>();
  }
  const auto summary = r.parameters.find("summary");
  if (summary != r.parameters.end() && summary->is_object() && summary->contains("length_m") &&
      (*summary)["length_m"].is_number()) {
    return (*summary)["length_m"].get<double>();
  }
  return std::nullopt;
}

// The run folder's manifest.json, or an empty object (none yet, or unreadable).
nlohmann::json ManifestOf(const std::filesystem::path& run_dir) {
  if (std::ifstream in(run_dir / "manifest.json"); in) {
    try {
      return nlohmann::json::parse(in);
    } catch (const nlohmann::json::exception&) {
    }
  }
  return nlohmann::json::object();
}

void Error(httplib::Response& res, int status, const std::string& message) {
  Reply(res, status, {{"error", message}});
}

bool SafeId(const std::string& id) {
  static const std::regex pattern("[A-Za-z0-9][A-Za-z0-9._-]{0,127}");
  return std::regex_match(id, pattern) && id.find("..") == std::string::npos;
}

// A path below root that stays below it (no "..", no absolute path, no symlink out).
std::optional<std::filesystem::path> Inside(const std::filesystem::path& root, const std::string& relative) {
  if (relative.empty() || relative.find('\0') != std::string::npos || relative.front() == '/') return std::nullopt;
  const std::filesystem::path rel(relative);
  for (const auto& part : rel) {
    if (part == ".." || part == ".") return std::nullopt;
  }
  std::error_code ec;
  const auto base = std::filesystem::weakly_canonical(root, ec);
  if (ec) return std::nullopt;
  const auto full = std::filesystem::weakly_canonical(root / rel, ec);
  if (ec) return std::nullopt;
  const auto [b, f] = std::mismatch(base.begin(), base.end(), full.begin(), full.end());
  if (b != base.end()) return std::nullopt;
  return full;
}

std::string ContentType(const std::filesystem::path& p) {
  static const std::map<std::string, std::string> types = {
      {".json", "application/json"}, {".png", "image/png"}, {".glb", "model/gltf-binary"},
      {".tum", "text/plain; charset=utf-8"}, {".yaml", "text/yaml; charset=utf-8"},
      {".txt", "text/plain; charset=utf-8"}, {".ply", "application/octet-stream"},
      {".pcd", "application/octet-stream"}, {".bt", "application/octet-stream"},
      {".psrec", "application/octet-stream"}};
  const auto it = types.find(p.extension().string());
  return it == types.end() ? "application/octet-stream" : it->second;
}

// Streams a file without holding it in memory (maps and recordings run to gigabytes).
void SendFile(httplib::Response& res, const std::filesystem::path& path) {
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (ec || !std::filesystem::is_regular_file(path)) {
    Error(res, 404, "no such file");
    return;
  }
  auto file = std::make_shared<std::ifstream>(path, std::ios::binary);
  res.set_content_provider(
      static_cast<std::size_t>(size), ContentType(path),
      [file](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
        std::vector<char> buffer(std::min<std::size_t>(length, 1 << 16));
        file->seekg(static_cast<std::streamoff>(offset));
        file->read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
        const auto got = file->gcount();
        if (got <= 0) return false;
        sink.write(buffer.data(), static_cast<std::size_t>(got));
        return true;
      });
}

std::string NewRunId(const std::string& world, std::uint64_t seed) {
  static std::mt19937_64 rng(std::random_device{}());
  static std::mutex m;
  std::lock_guard lock(m);
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char stamp[32];
  std::strftime(stamp, sizeof(stamp), "%Y%m%d-%H%M%S", &tm);
  char suffix[8];
  std::snprintf(suffix, sizeof(suffix), "%04x", static_cast<unsigned>(rng() & 0xffff));
  std::string safe_world;
  for (char c : world) safe_world += std::isalnum(static_cast<unsigned char>(c)) ? c : '-';
  return safe_world.substr(0, 40) + "-s" + std::to_string(seed) + "-" + stamp + "-" + suffix;
}

// The body of POST /api/runs: known fields with the right types, or a 400 naming the field.
// A JSON request's body, refused (413) above the JSON limit.
const std::string& JsonBody(const httplib::Request& req, std::size_t max_bytes) {
  if (req.body.size() > max_bytes) {
    throw HttpError(413, "body too large (JSON requests: at most " + std::to_string(max_bytes) + " bytes)");
  }
  return req.body;
}

nlohmann::json ValidateRunRequest(const std::string& body) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(body);
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument(std::string("body: not JSON (") + e.what() + ")");
  }
  if (!j.is_object()) throw std::invalid_argument("body: expected a JSON object");
  static const std::map<std::string, std::string> fields = {
      {"world", "string"}, {"seed", "integer"}, {"lidar", "boolean"}, {"entry", "string"},
      {"exit", "string"}, {"d_max_m", "number"}, {"d_min_m", "number"}, {"speed_m_s", "number"},
      {"noise", "string"}, {"label", "string"}};
  for (auto& [key, value] : j.items()) {
    const auto it = fields.find(key);
    if (it == fields.end()) throw std::invalid_argument(key + ": not a known field");
    const std::string& type = it->second;
    const bool ok = (type == "string" && value.is_string() && value.get<std::string>().size() <= 200) ||
                    (type == "integer" && value.is_number_integer()) ||
                    (type == "boolean" && value.is_boolean()) || (type == "number" && value.is_number());
    if (!ok) throw std::invalid_argument(key + (type == "integer" ? ": expected an " : ": expected a ") + type + (type == "string" ? " (at most 200 characters)" : ""));
  }
  if (!j.contains("world")) throw std::invalid_argument("world: required");
  if (j.contains("seed") && (j["seed"].get<long long>() < 0 || j["seed"].get<long long>() > 2147483647)) {
    throw std::invalid_argument("seed: must be 0 to 2147483647");
  }
  return j;
}

// Equal strings in a time that depends on their lengths only (the token is a secret).
bool SameSecret(const std::string& a, const std::string& b) {
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  const std::size_t n = std::max(a.size(), b.size());
  for (std::size_t i = 0; i < n; ++i) {
    const unsigned char x = i < a.size() ? static_cast<unsigned char>(a[i]) : 0;
    const unsigned char y = i < b.size() ? static_cast<unsigned char>(b[i]) : 0;
    diff |= static_cast<unsigned char>(x ^ y);
  }
  return diff == 0;
}

std::string CookieValue(const httplib::Request& req, const std::string& name) {
  const std::string cookies = req.get_header_value("Cookie");
  std::size_t at = 0;
  while (at < cookies.size()) {
    std::size_t end = cookies.find(';', at);
    if (end == std::string::npos) end = cookies.size();
    std::string pair = cookies.substr(at, end - at);
    const std::size_t first = pair.find_first_not_of(' ');
    pair = first == std::string::npos ? "" : pair.substr(first);
    if (pair.rfind(name + "=", 0) == 0) return pair.substr(name.size() + 1);
    at = end + 1;
  }
  return "";
}

std::string RandomHex(std::size_t bytes) {
  std::random_device device;
  std::string out;
  static const char* digits = "0123456789abcdef";
  for (std::size_t i = 0; i < bytes; ++i) {
    const unsigned v = device() & 0xff;
    out += digits[v >> 4];
    out += digits[v & 15];
  }
  return out;
}

// The host name of a Host header ("127.0.0.1:8080", "[::1]:8080", "localhost").
std::string HostName(const std::string& host) {
  if (!host.empty() && host.front() == '[') {
    const std::size_t close = host.find(']');
    return close == std::string::npos ? host : host.substr(1, close - 1);
  }
  return host.substr(0, host.find(':'));
}

}  // namespace

std::string MaskedToken(const std::string& token) {
  if (token.size() <= 4) return std::string(token.size(), '*');
  return token.substr(0, 2) + std::string(token.size() - 4, '*') + token.substr(token.size() - 2);
}

bool IsWorldName(const std::string& name) {
  static const std::regex pattern("[a-z0-9][a-z0-9_-]{0,39}");
  return std::regex_match(name, pattern);
}

bool IsLoopback(const std::string& host) {
  return host == "127.0.0.1" || host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
}

// Requests in progress per client address, so that no one address can hold every worker. A
// request counts from the pre-routing check until its reply is written (httplib's logger) or,
// when the client went away mid-reply, until httplib is done with the connection: a connection
// is served start to end on one pool thread, which remembers what it counted. An event stream
// counts for as long as it lasts; an idle keep-alive connection does not count.
class RequestsPerAddress {
 public:
  explicit RequestsPerAddress(int cap) : cap_(cap) {}

  // false: `address` has `cap` requests in progress already (nothing counted).
  bool Admit(const std::string& address) {
    Release();  // a connection's requests come one after another
    std::lock_guard<std::mutex> lock(mutex_);
    const auto it = open_.find(address);
    if ((it == open_.end() ? 0 : it->second) >= cap_) return false;
    ++open_[address];
    counted_this_thread_ = {this, address};
    return true;
  }

  void Release() {
    if (counted_this_thread_.first != this) return;
    std::lock_guard<std::mutex> lock(mutex_);
    const auto it = open_.find(counted_this_thread_.second);
    if (it != open_.end() && --it->second <= 0) open_.erase(it);
    counted_this_thread_ = {nullptr, {}};
  }

  int Cap() const { return cap_; }

 private:
  static thread_local std::pair<RequestsPerAddress*, std::string> counted_this_thread_;
  const int cap_;
  std::mutex mutex_;
  std::unordered_map<std::string, int> open_;
};

thread_local std::pair<RequestsPerAddress*, std::string> RequestsPerAddress::counted_this_thread_;

// httplib's pool, with each connection's count released when httplib is done with it.
class CountingThreadPool : public httplib::TaskQueue {
 public:
  CountingThreadPool(std::size_t threads, RequestsPerAddress* counter) : pool_(threads), counter_(counter) {}
  void enqueue(std::function<void()> fn) override {
    pool_.enqueue([fn = std::move(fn), counter = counter_] {
      fn();
      counter->Release();
    });
  }
  void shutdown() override { pool_.shutdown(); }

 private:
  httplib::ThreadPool pool_;
  RequestsPerAddress* counter_;
};

struct WebServer::Impl {
  explicit Impl(int max_requests_per_address) : per_address(max_requests_per_address) {}
  RequestsPerAddress per_address;
  httplib::Server http;
  std::atomic<int> event_streams{0};
  int listen_socket = -1;  // the server's own socket, as httplib made it
  std::atomic<bool> serving{false};
  std::atomic<bool> stop_requested{false};
};

namespace {

// A request's run (matches[1]): 400 for an id that is no run id, 404 for an unknown run.
std::optional<RunRecord> FindRun(RunStore& store, const httplib::Request& req,
                                 httplib::Response& res) {
  const std::string id = req.matches[1];
  if (!SafeId(id)) {
    Error(res, 400, "run id '" + id + "': letters, digits, '.', '_' and '-' only");
    return std::nullopt;
  }
  auto r = store.Get(id);
  if (!r) Error(res, 404, "no run '" + id + "'");
  return r;
}

// What every request is checked against before its route (WebServer::GuardRequests).
struct Guard {
  std::string token, csrf;
  bool loopback = true;
  std::size_t max_body = 0, max_upload = 0;
  RequestsPerAddress* per_address = nullptr;
};

httplib::Server::HandlerResponse GuardRequest(const Guard& guard, const httplib::Request& req,
                                              httplib::Response& res) {
  const std::string& token = guard.token;
  const std::string& csrf = guard.csrf;
  const bool loopback = guard.loopback;
  const std::size_t max_body = guard.max_body, max_upload = guard.max_upload;
  RequestsPerAddress* per_address = guard.per_address;
  using Handler = httplib::Server::HandlerResponse;
  if (!per_address->Admit(req.remote_addr)) {
    res.set_header("Retry-After", "2");
    Error(res, 429,
          req.remote_addr + " has " + std::to_string(per_address->Cap()) +
              " requests in progress already; retry in a few seconds");
    return Handler::Handled;
  }
  const std::string host = req.get_header_value("Host");
  if (loopback && !host.empty() && !IsLoopback(HostName(host))) {
    Error(
        res, 403,
        "Host '" + host.substr(0, 100) + "': this server answers to 127.0.0.1 and localhost only");
    return Handler::Handled;
  }
  if (!token.empty()) {
    const std::string bearer = req.get_header_value("Authorization");
    const bool by_param = req.has_param("token") && SameSecret(req.get_param_value("token"), token);
    const bool ok = SameSecret(bearer, "Bearer " + token) || by_param ||
                    SameSecret(CookieValue(req, "pipeslam_token"), token);
    if (!ok) {
      Error(res, 401, "missing or wrong token (Authorization: Bearer TOKEN, or ?token=TOKEN once)");
      return Handler::Handled;
    }
    // The page's own scripts and images are fetched without the parameter: a cookie carries it.
    if (by_param)
      res.set_header("Set-Cookie",
                     "pipeslam_token=" + token + "; Path=/; HttpOnly; SameSite=Strict");
  }
  const std::string& method = req.method;
  if (method == "PUT" || method == "PATCH") {
    res.set_header("Allow", "GET, POST, DELETE");
    Error(res, 405, method + " " + req.path + ": not allowed (GET, POST and DELETE are)");
    return Handler::Handled;
  }
  if (method == "GET" || method == "HEAD" || method == "OPTIONS") return Handler::Unhandled;
  const std::string origin = req.get_header_value("Origin");
  if (!origin.empty() && origin != "http://" + host) {
    Error(res, 403,
          "Origin '" + origin.substr(0, 100) +
              "' is not this server's: cross-origin requests are refused");
    return Handler::Handled;
  }
  if (!SameSecret(req.get_header_value("X-CSRF-Token"), csrf)) {
    Error(res, 403, "missing or wrong X-CSRF-Token header (GET /api/session gives this server's)");
    return Handler::Handled;
  }
  const std::string type = req.get_header_value("Content-Type");
  const std::string length = req.get_header_value("Content-Length");
  const bool has_body = (!length.empty() && length != "0") || req.has_header("Transfer-Encoding");
  const bool upload = method == "POST" && req.path == "/api/worlds";
  // Sizes before any byte of a body is read: a JSON request far over its limit, an upload over
  // its own, a JSON body of unstated length (httplib would buffer it up to the upload limit).
  if (!length.empty()) {
    char* end = nullptr;
    const unsigned long long declared = std::strtoull(length.c_str(), &end, 10);
    if (*end != '\0' || length.size() > 19) {
      Error(res, 400, "Content-Length '" + length.substr(0, 40) + "' is not a number of bytes");
      return Handler::Handled;
    }
    // A JSON body a little over its limit is read (at most 4 MB, then refused by its handler
    // with a reply the client sees); anything larger is refused unread.
    const unsigned long long json_read_limit = std::max<unsigned long long>(max_body, 4ull << 20);
    if (declared > (upload ? max_upload : json_read_limit)) {
      // The body is never read: the client is told the connection closes after the reply.
      res.set_header("Connection", "close");
      Error(res, 413,
            upload
                ? "model too large (at most " + std::to_string(max_upload) + " bytes)"
                : "body too large (JSON requests: at most " + std::to_string(max_body) + " bytes)");
      return Handler::Handled;
    }
  } else if (has_body && !upload) {
    res.set_header("Connection", "close");
    Error(res, 411, "a JSON request needs a Content-Length");
    return Handler::Handled;
  }
  if (has_body) {
    const std::string wanted = upload ? "application/octet-stream" : "application/json";
    if (type.rfind(wanted, 0) != 0) {
      Error(res, 415,
            "Content-Type '" + type.substr(0, 100) + "': this request's body must be " + wanted);
      return Handler::Handled;
    }
  }
  return Handler::Unhandled;
}

// POST /api/runs: the run planned, queued and recorded (429 when the queue is full).
void CreateRun(const nlohmann::json& request, const ServerServices& svc, RunStore& store,
               RunManager& manager, const std::filesystem::path& runs_dir, httplib::Response& res) {
  const nlohmann::json planned = svc.plan(request);
  RunRecord r;
  r.world = planned.at("world").get<std::string>();
  r.seed = planned.at("seed").get<std::uint64_t>();
  r.id = NewRunId(r.world, r.seed);
  r.status = "queued";
  r.parameters = request;
  r.parameters["summary"] = planned["summary"];
  r.created_at = UtcNow();
  store.Add(r);
  RunJob job{r.id, runs_dir / r.id, planned};
  try {
    manager.Submit(std::move(job));
  } catch (const QueueFull& e) {
    store.Remove(r.id);
    return Error(res, 429, e.what());
  }
  res.set_header("Location", "/api/runs/" + r.id);
  Reply(res, 201, store.Get(r.id)->Json());
}

// GET /api/runs/ID: the run's record with its report, its files and its route's length.
nlohmann::json RunWithReport(const RunRecord& r, const std::filesystem::path& runs_dir) {
  nlohmann::json j = r.Json();
  if (std::ifstream in(runs_dir / r.id / "report.json"); in) {
    try {
      j["report"] = nlohmann::json::parse(in);
    } catch (const nlohmann::json::exception&) {
      j["report"] = nullptr;
    }
  }
  const nlohmann::json manifest = ManifestOf(runs_dir / r.id);
  if (manifest.contains("files") && manifest["files"].is_array()) j["files"] = manifest["files"];
  // For the review's chainage slider (runs made on the command line have no plan summary).
  if (const auto length = RouteLengthOf(manifest, r)) j["route_length_m"] = *length;
  return j;
}

// GET /api/runs/ID/events: the run's live events as server-sent events, from Last-Event-ID on
// (503 beyond max_streams open streams).
void StreamRunEvents(const RunRecord& run, const httplib::Request& req, RunManager& manager,
                     std::atomic<int>* streams, int max_streams, httplib::Response& res) {
  long after = 0;
  const std::string last = req.get_header_value("Last-Event-ID");
  if (!last.empty()) after = std::atol(last.c_str());
  const auto channel = manager.Channel(run.id);
  res.set_header("Cache-Control", "no-cache");
  if (!channel) {
    // A run of an earlier server: one status event and done.
    const std::string event =
        "event: status\ndata: " +
        nlohmann::json({{"status", run.status}, {"message", run.message}, {"figures", run.figures}})
            .dump() +
        "\n\n";
    res.set_content(event, "text/event-stream");
    return;
  }
  if (streams->fetch_add(1) >= max_streams) {
    streams->fetch_sub(1);
    res.set_header("Retry-After", "5");
    res.set_header("Connection", "close");  // the client is asked to go (httplib 0.11 may still
                                            // keep the thread to its keep-alive timeout)
    return Error(
        res, 503,
        std::to_string(max_streams) + " event streams are open already; retry in a few seconds");
  }
  res.set_chunked_content_provider(
      "text/event-stream",
      [channel, after](std::size_t, httplib::DataSink& sink) mutable {
        bool closed = false;
        const auto events = channel->Wait(after, std::chrono::seconds(10), &closed);
        std::string out;
        if (events.empty() && !closed) out = ": keep-alive\n\n";
        for (const LiveEvent& e : events) {
          out += "id: " + std::to_string(e.seq) + "\nevent: " + e.type +
                 "\ndata: " + e.data.dump() + "\n\n";
          after = e.seq;
        }
        if (!out.empty() && !sink.write(out.data(), out.size())) return false;
        if (closed) sink.done();
        return true;
      },
      [streams](bool) { streams->fetch_sub(1); });
}

}  // namespace

WebServer::WebServer(ServerConfig config, ServerServices services)
    : config_(std::move(config)), services_(std::move(services)), impl_(std::make_unique<Impl>(config_.max_requests_per_address)) {
  if (!IsLoopback(config_.host) && config_.token.empty()) {
    throw std::invalid_argument("--host " + config_.host +
                                ": serving beyond this machine needs --token (checked on every request)");
  }
  store_ = std::make_unique<RunStore>(config_.runs_dir);
  const int interrupted = store_->MarkInterrupted();
  const int imported = store_->ImportFolders();
  if (interrupted || imported) {
    std::fprintf(stderr, "run index: %d interrupted run(s) marked, %d run folder(s) imported\n", interrupted, imported);
  }
  manager_ = std::make_unique<RunManager>(*store_, services_.run, config_.run_workers, config_.max_queued_runs);
  if (services_.warm_up) {
    for (const RunRecord& run : store_->List()) {  // newest first
      if (run.status != "finished") continue;
      // Detached: it holds only its own copies (the service and the folder), never the server.
      std::thread([warm = services_.warm_up, dir = config_.runs_dir / run.id] {
        try {
          warm(dir);
        } catch (const std::exception& e) {
          std::fprintf(stderr, "warm-up of %s: %s\n", dir.string().c_str(), e.what());
        }
      }).detach();
      break;
    }
  }

  ConfigureTransport();
  GuardRequests();
  AddWorldRoutes();
  AddPlanRoutes();
  AddRunRoutes();
  AddFileRoutes();
  AddAnnotationRoutes();
  ServeUi();
}

// Threads, limits, timeouts and the listening socket's options.
void WebServer::ConfigureTransport() {
  httplib::Server& http = impl_->http;
  const int threads = config_.http_threads;
  RequestsPerAddress* per_address = &impl_->per_address;
  http.new_task_queue = [threads, per_address] {
    return new CountingThreadPool(static_cast<std::size_t>(threads), per_address);
  };
  http.set_logger([per_address](const httplib::Request&, const httplib::Response&) { per_address->Release(); });
  // httplib has one body limit for all routes: the upload's. JSON bodies are refused above
  // max_body_bytes by their handlers (JsonBody); httplib reads and drops a body over the limit.
  http.set_payload_max_length(std::max(config_.max_body_bytes, config_.max_upload_bytes));
  http.set_keep_alive_max_count(1000);
  http.set_keep_alive_timeout(config_.keep_alive_timeout_s);
  http.set_read_timeout(config_.read_timeout_s, 0);
  http.set_write_timeout(config_.read_timeout_s, 0);
  // Headers and body go out in two writes: without TCP_NODELAY, Nagle and delayed ACKs hold
  // every keep-alive reply for the delayed ACK's tens of milliseconds (the README's HTTP
  // benchmark row).
  http.set_tcp_nodelay(true);
  // httplib's default also sets SO_REUSEPORT, which lets a second server listen on the same
  // port and split the requests with the first: keep SO_REUSEADDR alone (a restart may bind
  // while old connections sit in TIME_WAIT), so that a port in use is refused.
  // httplib calls this for the server's socket only: it is kept for Bind() (the backlog).
  http.set_socket_options([impl = impl_.get()](socket_t sock) {
    int yes = 1;
    setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, reinterpret_cast<char*>(&yes), sizeof(yes));
    impl->listen_socket = sock;
  });
}

void WebServer::GuardRequests() {
  httplib::Server& http = impl_->http;
  // Every request passes, in order: the Host check (a page on another name that resolves to
  // this machine, DNS rebinding, is refused), the token (header, ?token= or the cookie the
  // first ?token= visit sets), and for a request that changes state the Origin, the session's
  // CSRF header and the body's content type. A page of another origin can neither read the
  // CSRF token (no CORS headers are ever sent) nor send a custom header without a preflight
  // this server does not answer.
  Guard guard;
  guard.token = config_.token;
  guard.csrf = csrf_ = RandomHex(16);
  guard.loopback = IsLoopback(config_.host);
  guard.max_body = config_.max_body_bytes;
  guard.max_upload = config_.max_upload_bytes;
  guard.per_address = &impl_->per_address;
  http.set_pre_routing_handler([guard](const httplib::Request& req, httplib::Response& res) {
    return GuardRequest(guard, req, res);
  });
  http.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
    if (!res.body.empty()) return;
    if (res.status == 404) Error(res, 404, "no such route or file: " + req.path);
    else if (res.status == 413) Error(res, 413, "body too large");
    else Error(res, res.status, "request failed");
  });
  http.set_exception_handler([](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
    try {
      std::rethrow_exception(ep);
    } catch (const std::invalid_argument& e) {
      Error(res, 400, e.what());
    } catch (const HttpError& e) {
      Error(res, e.status, e.what());
    } catch (const std::exception& e) {
      Error(res, 500, e.what());
    }
  });
}

// The session and the worlds: list, one world, a CAD model imported as a new world.
void WebServer::AddWorldRoutes() {
  httplib::Server& http = impl_->http;
  const ServerServices& svc = services_;
  const std::string csrf = csrf_;
  const std::size_t max_upload = config_.max_upload_bytes;
  // The session's CSRF token, for the header every state-changing request carries.
  http.Get("/api/session", [csrf](const httplib::Request&, httplib::Response& res) {
    res.set_header("Cache-Control", "no-store");
    Reply(res, 200, {{"csrf_header", "X-CSRF-Token"}, {"csrf", csrf}});
  });
  http.Get("/api/worlds", [&svc](const httplib::Request&, httplib::Response& res) {
    Reply(res, 200, svc.list_worlds());
  });
  http.Get(R"(/api/worlds/([^/]+))", [&svc](const httplib::Request& req, httplib::Response& res) {
    const auto world = svc.world(req.matches[1]);
    if (!world) return Error(res, 404, "no world '" + std::string(req.matches[1]) + "'");
    Reply(res, 200, *world);
  });
  // A CAD model as a new world: the body is the file itself; name, filename, unit and up in
  // the query.
  const std::filesystem::path upload_dir = svc.upload_dir.empty() ? config_.runs_dir : svc.upload_dir;
  http.Post("/api/worlds", [&svc, max_upload, upload_dir](const httplib::Request& req, httplib::Response& res,
                                                          const httplib::ContentReader& content) {
    if (!svc.import_world) return Error(res, 404, "this server imports no worlds");
    for (const auto& [key, value] : req.params) {
      if (key != "name" && key != "filename" && key != "unit" && key != "up" && key != "token") {
        throw std::invalid_argument(key + ": not a known parameter (name, filename, unit, up)");
      }
    }
    WorldUpload upload;
    upload.name = req.get_param_value("name");
    upload.filename = req.get_param_value("filename");
    upload.unit = req.get_param_value("unit");
    upload.up = req.get_param_value("up");
    if (!IsWorldName(upload.name)) {
      throw std::invalid_argument("name: '" + upload.name + "' must be 1 to 40 of a-z, 0-9, '_' and '-', starting with a letter or digit");
    }
    if (upload.filename.empty() || upload.filename.size() > 200) throw std::invalid_argument("filename: required (at most 200 characters)");
    // The body goes to disk as it arrives, a chunk at a time: uploads side by side cost no
    // memory beyond their buffers. Past the limit the read stops and the file goes.
    std::filesystem::create_directories(upload_dir);
    static std::atomic<unsigned> counter{0};
    upload.body_file = upload_dir / (".body-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
    struct Remove {
      std::filesystem::path p;
      ~Remove() {
        std::error_code ec;
        std::filesystem::remove(p, ec);
      }
    } remove{upload.body_file};
    bool too_large = false;
    {
      std::ofstream out(upload.body_file, std::ios::binary | std::ios::trunc);
      if (!out) throw std::runtime_error("cannot stage the upload");
      content([&](const char* data, std::size_t length) {
        if (upload.body_bytes + length > max_upload) {
          too_large = true;
          return false;
        }
        out.write(data, static_cast<std::streamsize>(length));
        upload.body_bytes += length;
        return static_cast<bool>(out);
      });
      if (!out) throw std::runtime_error("cannot stage the upload");
    }
    if (too_large) return Error(res, 413, "model too large (at most " + std::to_string(max_upload) + " bytes)");
    if (upload.body_bytes == 0) return Error(res, 400, "body: empty (send the CAD file itself as the body)");
    const nlohmann::json summary = svc.import_world(upload);
    res.set_header("Location", "/api/worlds/" + upload.name);
    Reply(res, 201, summary);
  });
}

void WebServer::AddPlanRoutes() {
  httplib::Server& http = impl_->http;
  const ServerServices& svc = services_;
  const std::size_t max_body = config_.max_body_bytes;
  // Route length and expected duration of a plan, without starting anything.
  http.Post("/api/plan", [&svc, max_body](const httplib::Request& req, httplib::Response& res) {
    const nlohmann::json request = ValidateRunRequest(JsonBody(req, max_body));
    Reply(res, 200, svc.plan(request)["summary"]);
  });
}

// Runs: list, start, one run, cancel, delete, its live events.
void WebServer::AddRunRoutes() {
  httplib::Server& http = impl_->http;
  RunStore& store = *store_;
  RunManager& manager = *manager_;
  const ServerServices& svc = services_;
  const std::filesystem::path runs_dir = config_.runs_dir;
  const std::size_t max_body = config_.max_body_bytes;
  const auto find_run = [&store](const httplib::Request& req, httplib::Response& res) {
    return FindRun(store, req, res);
  };
  std::atomic<int>* streams = &impl_->event_streams;
  const int max_streams = config_.max_event_streams;
  http.Get("/api/runs", [&store](const httplib::Request&, httplib::Response& res) {
    nlohmann::json runs = nlohmann::json::array();
    for (const RunRecord& r : store.List()) runs.push_back(r.Json());
    Reply(res, 200, runs);
  });
  http.Post("/api/runs", [&svc, &store, &manager, runs_dir, max_body](const httplib::Request& req,
                                                                      httplib::Response& res) {
    CreateRun(ValidateRunRequest(JsonBody(req, max_body)), svc, store, manager, runs_dir, res);
  });
  http.Get(R"(/api/runs/([^/]+))", [find_run, runs_dir](const httplib::Request& req, httplib::Response& res) {
    const auto r = find_run(req, res);
    if (!r) return;
    Reply(res, 200, RunWithReport(*r, runs_dir));
  });
  http.Post(R"(/api/runs/([^/]+)/cancel)", [find_run, &manager](const httplib::Request& req, httplib::Response& res) {
    const auto r = find_run(req, res);
    if (!r) return;
    if (!manager.Cancel(r->id)) return Error(res, 409, "run '" + r->id + "' is " + r->status + ", not queued or running");
    Reply(res, 202, {{"id", r->id}, {"cancelling", true}});
  });
  http.Delete(R"(/api/runs/([^/]+))", [find_run, &manager, &store, runs_dir](
                                          const httplib::Request& req, httplib::Response& res) {
    const auto r = find_run(req, res);
    if (!r) return;
    if (manager.Active(r->id))
      return Error(res, 409, "run '" + r->id + "' is " + r->status + "; cancel it first");
    std::error_code ec;
    std::filesystem::remove_all(runs_dir / r->id, ec);
    if (ec) return Error(res, 500, "cannot delete the run folder: " + ec.message());
    store.Remove(r->id);
    manager.Forget(r->id);
    res.status = 204;
  });
  http.Get(R"(/api/runs/([^/]+)/events)", [find_run, &manager, streams, max_streams](const httplib::Request& req, httplib::Response& res) {
    const auto r = find_run(req, res);
    if (!r) return;
    StreamRunEvents(*r, req, manager, streams, max_streams, res);
  });
}

// What a run wrote: its files, rendered views, the error series, the inspection report.
void WebServer::AddFileRoutes() {
  httplib::Server& http = impl_->http;
  RunStore& store = *store_;
  const ServerServices& svc = services_;
  const std::filesystem::path runs_dir = config_.runs_dir;
  const auto find_run = [&store](const httplib::Request& req, httplib::Response& res) {
    return FindRun(store, req, res);
  };
  http.Get(R"(/api/runs/([^/]+)/files/(.+))", [find_run, runs_dir](const httplib::Request& req, httplib::Response& res) {
    const auto r = find_run(req, res);
    if (!r) return;
    const auto path = Inside(runs_dir / r->id, req.matches[2]);
    if (!path) return Error(res, 400, "file path '" + std::string(req.matches[2]) + "' leaves the run folder");
    SendFile(res, *path);
  });
  http.Get(R"(/api/runs/([^/]+)/snapshot)", [find_run, &svc, runs_dir](const httplib::Request& req, httplib::Response& res) {
    const auto r = find_run(req, res);
    if (!r) return;
    const std::string view = req.has_param("view") ? req.get_param_value("view") : "overview";
    double chainage = 0.0;
    int w = 960, h = 540;
    if (req.has_param("chainage")) {
      char* end = nullptr;
      const std::string text = req.get_param_value("chainage");
      chainage = std::strtod(text.c_str(), &end);
      if (text.empty() || *end != '\0' || !std::isfinite(chainage)) return Error(res, 400, "chainage: expected a number of metres");
    }
    if (req.has_param("size")) {
      const std::string text = req.get_param_value("size");
      char x = 0, extra = 0;
      if (std::sscanf(text.c_str(), "%d%c%d%c", &w, &x, &h, &extra) != 3 || x != 'x' || w < 16 || h < 16 ||
          w > 3840 || h > 2160) {
        return Error(res, 400, "size: expected WxH, 16..3840 by 16..2160");
      }
    }
    const std::string png = svc.snapshot(runs_dir / r->id, view, chainage, w, h);
    res.set_content(png, "image/png");
  });
  http.Get(R"(/api/runs/([^/]+)/ape-series)", [find_run, &svc, runs_dir](const httplib::Request& req, httplib::Response& res) {
    const auto r = find_run(req, res);
    if (!r) return;
    if (!svc.ape_series) return Error(res, 501, "this server gives no error series");
    int points = 1500;
    if (req.has_param("points")) {
      const std::string text = req.get_param_value("points");
      char* end = nullptr;
      const long n = std::strtol(text.c_str(), &end, 10);
      if (text.empty() || *end != '\0' || n < 10 || n > 20000) return Error(res, 400, "points: expected a whole number from 10 to 20 000");
      points = static_cast<int>(n);
    }
    try {
      Reply(res, 200, svc.ape_series(runs_dir / r->id, points));
    } catch (const std::runtime_error& e) {
      return Error(res, 409, "run '" + r->id + "' has no error series: " + e.what());
    }
  });
  // The inspection report (HTML that prints to PDF) and the observations as CSV.
  http.Get(R"(/api/runs/([^/]+)/(report|observations\.csv))", [find_run, &svc, &store, runs_dir](const httplib::Request& req, httplib::Response& res) {
    const auto r = find_run(req, res);
    if (!r) return;
    if (!svc.inspection) return Error(res, 501, "this server makes no inspection reports");
    const bool csv = req.matches[2] == "observations.csv";
    nlohmann::json observations = nlohmann::json::array();
    for (const Annotation& a : store.Annotations(r->id)) observations.push_back(a.Json());
    std::string body;
    try {
      body = svc.inspection(runs_dir / r->id, r->Json(), observations, csv ? "csv" : "html");
    } catch (const std::runtime_error& e) {
      return Error(res, 409, "run '" + r->id + "' has no report: " + e.what());
    }
    if (csv) {
      res.set_header("Content-Disposition", "attachment; filename=\"" + r->id + "-observations.csv\"");
      res.set_content(body, "text/csv; charset=utf-8");
    } else {
      res.set_content(body, "text/html; charset=utf-8");
    }
  });
}

// The operator's annotations of a run: list, add, remove.
void WebServer::AddAnnotationRoutes() {
  httplib::Server& http = impl_->http;
  RunStore& store = *store_;
  const std::filesystem::path runs_dir = config_.runs_dir;
  const std::size_t max_body = config_.max_body_bytes;
  const auto find_run = [&store](const httplib::Request& req, httplib::Response& res) {
    return FindRun(store, req, res);
  };
  http.Get(R"(/api/runs/([^/]+)/annotations)", [find_run, &store](const httplib::Request& req, httplib::Response& res) {
    const auto r = find_run(req, res);
    if (!r) return;
    nlohmann::json list = nlohmann::json::array();
    for (const Annotation& a : store.Annotations(r->id)) list.push_back(a.Json());
    Reply(res, 200, list);
  });
  http.Post(R"(/api/runs/([^/]+)/annotations)", [find_run, &store, max_body, runs_dir](const httplib::Request& req, httplib::Response& res) {
    const auto r = find_run(req, res);
    if (!r) return;
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(JsonBody(req, max_body));
    } catch (const nlohmann::json::exception&) {
      return Error(res, 400, "body: not JSON");
    }
    if (!j.is_object()) return Error(res, 400, "body: expected a JSON object");
    for (auto& [key, value] : j.items()) {
      if (key != "chainage_m" && key != "note") return Error(res, 400, key + ": not a known field");
    }
    // A route is at most 100 km (the world loader's bound on a network).
    if (!j.contains("chainage_m") || !j["chainage_m"].is_number() || !std::isfinite(j["chainage_m"].get<double>()) ||
        j["chainage_m"].get<double>() < 0.0 || j["chainage_m"].get<double>() > 1e5) {
      return Error(res, 400, "chainage_m: required, a number of metres from 0 to 100 000");
    }
    // On the run's own route (half a metre of slack for a mark at the exit).
    if (const auto length = RouteLengthOf(ManifestOf(runs_dir / r->id), *r); length && j["chainage_m"].get<double>() > *length + 0.5) {
      char what[160];
      std::snprintf(what, sizeof(what), "chainage_m: %.1f m is beyond the end of this run's route (%.1f m)",
                    j["chainage_m"].get<double>(), *length);
      return Error(res, 400, what);
    }
    if (!j.contains("note") || !j["note"].is_string() || j["note"].get<std::string>().empty() ||
        j["note"].get<std::string>().size() > 2000) {
      return Error(res, 400, "note: required, 1 to 2000 characters");
    }
    const long id = store.AddAnnotation(r->id, j["chainage_m"], j["note"]);
    for (const Annotation& a : store.Annotations(r->id)) {
      if (a.id == id) return Reply(res, 201, a.Json());
    }
  });
  http.Delete(R"(/api/runs/([^/]+)/annotations/([0-9]+))", [find_run, &store](const httplib::Request& req, httplib::Response& res) {
    const auto r = find_run(req, res);
    if (!r) return;
    if (!store.RemoveAnnotation(r->id, std::atol(std::string(req.matches[2]).c_str()))) {
      return Error(res, 404, "no such annotation");
    }
    res.status = 204;
  });
}

// Any other /api path is a 404; the rest is the browser UI's files.
void WebServer::ServeUi() {
  httplib::Server& http = impl_->http;
  http.Get(R"(/api/.*)", [](const httplib::Request& req, httplib::Response& res) {
    Error(res, 404, "no such route: " + req.path);
  });
  if (!config_.web_dir.empty()) {
    if (std::filesystem::exists(config_.web_dir / "node_modules/three/build")) {
      http.set_mount_point("/vendor/three", (config_.web_dir / "node_modules/three").string());
    }
    http.set_mount_point("/", config_.web_dir.string());
    http.set_file_extension_and_mimetype_mapping("mjs", "text/javascript");
    http.set_file_extension_and_mimetype_mapping("js", "text/javascript");
  }
}

WebServer::~WebServer() {
  Stop();
  manager_.reset();  // cancels and joins the workers before the store goes
}

int WebServer::Bind() {
  int port = config_.port;
  if (port == 0) {
    port = impl_->http.bind_to_any_port(config_.host);
    if (port <= 0) throw std::runtime_error(config_.host + ": cannot bind any port");
  } else if (!impl_->http.bind_to_port(config_.host, port)) {
    throw std::runtime_error(config_.host + ":" + std::to_string(port) + ": cannot bind (in use, or not an address here)");
  }
  // httplib 0.11 listens with a backlog of 5: a burst of connections (a page's parallel requests,
  // two hundred event streams) overflows it and the kernel drops the SYNs, so clients waited
  // whole seconds to connect. listen() again raises it.
  if (impl_->listen_socket >= 0) ::listen(impl_->listen_socket, SOMAXCONN);
  return port;
}

void WebServer::Serve() {
  impl_->serving = true;
  if (!impl_->stop_requested) impl_->http.listen_after_bind();
  impl_->serving = false;
}

void WebServer::Stop() {
  impl_->stop_requested = true;
  // httplib's stop() does nothing before listen has started: wait for it, or a Stop() right
  // after Serve() began would leave the server listening.
  while (impl_->serving && !impl_->http.is_running()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  impl_->http.stop();
}

}  // namespace pipeslam
