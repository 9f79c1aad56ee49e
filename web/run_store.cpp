#include "run_store.h"

#include <sqlite3.h>

#include <chrono>
#include <ctime>
#include <fstream>
#include <stdexcept>

#include "core/atomic_file.h"
#include "report_sections.h"

namespace pipeslam {

nlohmann::json HeadlineFigures(const nlohmann::json& report) {
  nlohmann::json figures = nlohmann::json::object();
  try {
    const ReportFigures read = ReadReportFigures(report);
    for (const char* m : {"cooperative", "baseline"}) {
      if (const auto it = read.ape.find(m); it != read.ape.end()) figures[m] = it->second.rmse;
    }
  } catch (const std::invalid_argument&) {
    // A folder whose report does not hold its figures is listed without them.
  }
  return figures;
}

namespace {

// A prepared statement that finalises itself.
class Statement {
 public:
  Statement(sqlite3* db, const char* sql) : db_(db) {
    if (sqlite3_prepare_v2(db, sql, -1, &stmt_, nullptr) != SQLITE_OK) {
      throw std::runtime_error(std::string("run index: ") + sqlite3_errmsg(db) + " in " + sql);
    }
  }
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement& Bind(int i, const std::string& v) {
    sqlite3_bind_text(stmt_, i, v.c_str(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
    return *this;
  }
  Statement& Bind(int i, double v) {
    sqlite3_bind_double(stmt_, i, v);
    return *this;
  }
  Statement& Bind(int i, long long v) {
    sqlite3_bind_int64(stmt_, i, v);
    return *this;
  }
  bool Step() {
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    throw std::runtime_error(std::string("run index: ") + sqlite3_errmsg(db_));
  }
  std::string Text(int i) const {
    const unsigned char* t = sqlite3_column_text(stmt_, i);
    return t ? reinterpret_cast<const char*>(t) : "";
  }
  double Double(int i) const { return sqlite3_column_double(stmt_, i); }
  long long Int(int i) const { return sqlite3_column_int64(stmt_, i); }

 private:
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
};

nlohmann::json ParseOr(const std::string& text, nlohmann::json fallback) {
  if (text.empty()) return fallback;
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception&) {
    return fallback;
  }
}

const char* kRunColumns = "id, world, seed, status, message, parameters, figures, created_at, finished_at";

RunRecord ReadRun(const Statement& s) {
  RunRecord r;
  r.id = s.Text(0);
  r.world = s.Text(1);
  r.seed = static_cast<std::uint64_t>(s.Int(2));
  r.status = s.Text(3);
  r.message = s.Text(4);
  r.parameters = ParseOr(s.Text(5), nlohmann::json::object());
  r.figures = ParseOr(s.Text(6), nlohmann::json::object());
  r.created_at = s.Text(7);
  r.finished_at = s.Text(8);
  return r;
}

}  // namespace

std::string UtcNow() {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

nlohmann::json RunRecord::Json() const {
  return {{"id", id}, {"world", world}, {"seed", seed}, {"status", status}, {"message", message},
          {"parameters", parameters}, {"figures", figures}, {"created_at", created_at},
          {"finished_at", finished_at}};
}

nlohmann::json Annotation::Json() const {
  return {{"id", id}, {"run", run_id}, {"chainage_m", chainage_m}, {"note", note}, {"created_at", created_at}};
}

RunStore::RunStore(std::filesystem::path runs_dir) : runs_dir_(std::move(runs_dir)) {
  std::error_code ec;
  std::filesystem::create_directories(runs_dir_, ec);
  if (ec) throw std::runtime_error(runs_dir_.string() + ": cannot create the runs folder: " + ec.message());
  const auto path = runs_dir_ / "pipeslam.sqlite";
  if (sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX,
                      nullptr) != SQLITE_OK) {
    const std::string what = db_ ? sqlite3_errmsg(db_) : "out of memory";
    sqlite3_close(db_);
    db_ = nullptr;
    throw std::runtime_error(path.string() + ": " + what);
  }
  sqlite3_busy_timeout(db_, 2000);
  // WAL: a reader never waits for the writer, and a killed server leaves a consistent file.
  Exec("PRAGMA journal_mode=WAL; PRAGMA synchronous=NORMAL;");
  Exec("CREATE TABLE IF NOT EXISTS runs (id TEXT PRIMARY KEY, world TEXT NOT NULL, seed INTEGER,"
       " status TEXT NOT NULL, message TEXT, parameters TEXT, figures TEXT, created_at TEXT,"
       " finished_at TEXT);"
       "CREATE TABLE IF NOT EXISTS annotations (id INTEGER PRIMARY KEY AUTOINCREMENT,"
       " run_id TEXT NOT NULL, chainage_m REAL NOT NULL, note TEXT NOT NULL, created_at TEXT);"
       "CREATE INDEX IF NOT EXISTS annotations_run ON annotations(run_id);");
}

RunStore::~RunStore() { sqlite3_close(db_); }

void RunStore::Exec(const std::string& sql) const {
  char* error = nullptr;
  if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &error) != SQLITE_OK) {
    const std::string what = error ? error : "unknown error";
    sqlite3_free(error);
    throw std::runtime_error((runs_dir_ / "pipeslam.sqlite").string() + ": " + what);
  }
}

int RunStore::MarkInterrupted() {
  std::lock_guard lock(mutex_);
  Statement s(db_, "UPDATE runs SET status = 'interrupted', message = 'the server stopped while this "
                   "run was queued or running', finished_at = ? WHERE status IN ('queued', 'running')");
  s.Bind(1, UtcNow()).Step();
  return sqlite3_changes(db_);
}

int RunStore::ImportFolders() {
  int added = 0;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(runs_dir_, ec)) {
    if (!entry.is_directory()) continue;
    const std::string id = entry.path().filename().string();
    if (Get(id) || id.empty() || id[0] == '.') continue;
    // The folder's own status.json says how its run ended; a folder still "running" had its
    // run cut off (no server computes it now). Without one, a manifest says it finished.
    const auto own = ReadRunStatus(entry.path());
    nlohmann::json manifest = nlohmann::json::object();
    if (std::ifstream in(entry.path() / "manifest.json"); in) {
      manifest = ParseOr(std::string(std::istreambuf_iterator<char>(in), {}), nlohmann::json::object());
      if (!manifest.is_object()) manifest = nlohmann::json::object();
    } else if (!own) {
      continue;  // not a run folder; left alone
    }
    RunRecord r;
    r.id = id;
    r.world = manifest.value("world", nlohmann::json::object()).value("name", "?");
    r.seed = manifest.value("seed", 0ull);
    r.status = std::filesystem::exists(entry.path() / "report.json") ? "finished" : "simulated";
    r.message = "found in the runs folder";
    if (own) {
      const bool cut_off = own->status == "running" || own->status == "queued";
      r.status = cut_off ? "interrupted" : own->status;
      r.message = cut_off ? "its run was cut off (found in the runs folder)" : own->message;
    }
    r.parameters = manifest.value("parameters", nlohmann::json::object());
    r.created_at = r.finished_at = UtcNow();
    if (std::ifstream report(entry.path() / "report.json"); report) {
      const auto j = ParseOr(std::string(std::istreambuf_iterator<char>(report), {}), nullptr);
      r.figures = HeadlineFigures(j);
    }
    Add(r);
    ++added;
  }
  return added;
}

void RunStore::Add(const RunRecord& r) {
  std::lock_guard lock(mutex_);
  Statement s(db_, "INSERT INTO runs (id, world, seed, status, message, parameters, figures, created_at,"
                   " finished_at) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)");
  s.Bind(1, r.id).Bind(2, r.world).Bind(3, static_cast<long long>(r.seed)).Bind(4, r.status).Bind(5, r.message);
  s.Bind(6, r.parameters.dump()).Bind(7, r.figures.dump()).Bind(8, r.created_at).Bind(9, r.finished_at);
  s.Step();
}

void RunStore::SetStatus(const std::string& id, const std::string& status, const std::string& message,
                         const nlohmann::json& figures) {
  std::lock_guard lock(mutex_);
  const bool final = status != "queued" && status != "running";
  Statement s(db_, figures.is_null()
                       ? "UPDATE runs SET status = ?, message = ?, finished_at = ? WHERE id = ?"
                       : "UPDATE runs SET status = ?, message = ?, finished_at = ?, figures = ? WHERE id = ?");
  s.Bind(1, status).Bind(2, message).Bind(3, final ? UtcNow() : std::string());
  if (figures.is_null()) {
    s.Bind(4, id);
  } else {
    s.Bind(4, figures.dump()).Bind(5, id);
  }
  s.Step();
}

std::optional<RunRecord> RunStore::Get(const std::string& id) const {
  std::lock_guard lock(mutex_);
  Statement s(db_, (std::string("SELECT ") + kRunColumns + " FROM runs WHERE id = ?").c_str());
  s.Bind(1, id);
  if (!s.Step()) return std::nullopt;
  return ReadRun(s);
}

std::vector<RunRecord> RunStore::List() const {
  std::lock_guard lock(mutex_);
  Statement s(db_, (std::string("SELECT ") + kRunColumns + " FROM runs ORDER BY created_at DESC, id").c_str());
  std::vector<RunRecord> runs;
  while (s.Step()) runs.push_back(ReadRun(s));
  return runs;
}

void RunStore::Remove(const std::string& id) {
  std::lock_guard lock(mutex_);
  Statement a(db_, "DELETE FROM annotations WHERE run_id = ?");
  a.Bind(1, id).Step();
  Statement r(db_, "DELETE FROM runs WHERE id = ?");
  r.Bind(1, id).Step();
}

long RunStore::AddAnnotation(const std::string& run_id, double chainage_m, const std::string& note) {
  std::lock_guard lock(mutex_);
  Statement s(db_, "INSERT INTO annotations (run_id, chainage_m, note, created_at) VALUES (?, ?, ?, ?)");
  s.Bind(1, run_id).Bind(2, chainage_m).Bind(3, note).Bind(4, UtcNow()).Step();
  return static_cast<long>(sqlite3_last_insert_rowid(db_));
}

std::vector<Annotation> RunStore::Annotations(const std::string& run_id) const {
  std::lock_guard lock(mutex_);
  Statement s(db_, "SELECT id, run_id, chainage_m, note, created_at FROM annotations WHERE run_id = ?"
                   " ORDER BY chainage_m, id");
  s.Bind(1, run_id);
  std::vector<Annotation> out;
  while (s.Step()) {
    out.push_back({static_cast<long>(s.Int(0)), s.Text(1), s.Text(3), s.Text(4), s.Double(2)});
  }
  return out;
}

bool RunStore::RemoveAnnotation(const std::string& run_id, long id) {
  std::lock_guard lock(mutex_);
  Statement s(db_, "DELETE FROM annotations WHERE run_id = ? AND id = ?");
  s.Bind(1, run_id).Bind(2, static_cast<long long>(id)).Step();
  return sqlite3_changes(db_) > 0;
}

void WriteRunStatus(const std::filesystem::path& run_dir, const std::string& status, const std::string& message) {
  std::filesystem::create_directories(run_dir);
  const nlohmann::json j = {{"status", status}, {"message", message}, {"updated_at", UtcNow()}};
  WriteFileAtomically(run_dir / "status.json", j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n");
}

std::optional<FolderStatus> ReadRunStatus(const std::filesystem::path& run_dir) {
  std::ifstream in(run_dir / "status.json");
  if (!in) return std::nullopt;
  const auto j = ParseOr(std::string(std::istreambuf_iterator<char>(in), {}), nullptr);
  if (!j.is_object() || !j.contains("status") || !j["status"].is_string()) return std::nullopt;
  return FolderStatus{j["status"].get<std::string>(), j.value("message", std::string())};
}

}  // namespace pipeslam
