// The run index and the operators' annotations, in a SQLite file in the runs folder. A run
// folder is the unit of storage; the database only indexes them, so a folder copied in by hand
// is picked up (ImportFolders) and a lost database is rebuilt from the folders.
#pragma once

#include <filesystem>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

struct sqlite3;

namespace pipeslam {

struct RunRecord {
  std::string id, world, status, message;  // status: queued running finished failed cancelled interrupted
  std::uint64_t seed = 0;
  nlohmann::json parameters = nlohmann::json::object();
  nlohmann::json figures = nlohmann::json::object();  // headline APE figures once finished
  std::string created_at, finished_at;               // ISO 8601, UTC
  nlohmann::json Json() const;
};

// A report's headline figures for the run index: each method's APE rmse ("cooperative",
// "baseline"), the methods that have one.
nlohmann::json HeadlineFigures(const nlohmann::json& report);

struct Annotation {
  long id = 0;
  std::string run_id, note, created_at;
  double chainage_m = 0.0;
  nlohmann::json Json() const;
};

class RunStore {
 public:
  // Opens (creating) runs_dir/pipeslam.sqlite. Throws std::runtime_error("<path>: ...").
  explicit RunStore(std::filesystem::path runs_dir);
  ~RunStore();
  RunStore(const RunStore&) = delete;
  RunStore& operator=(const RunStore&) = delete;

  // Runs left queued or running by a server that died: marked interrupted. Returns how many.
  int MarkInterrupted();
  // Folders with a manifest.json that the index does not know yet. Returns how many.
  int ImportFolders();

  void Add(const RunRecord& run);
  void SetStatus(const std::string& id, const std::string& status, const std::string& message = "",
                 const nlohmann::json& figures = nullptr);
  std::optional<RunRecord> Get(const std::string& id) const;
  std::vector<RunRecord> List() const;
  void Remove(const std::string& id);

  long AddAnnotation(const std::string& run_id, double chainage_m, const std::string& note);
  std::vector<Annotation> Annotations(const std::string& run_id) const;
  bool RemoveAnnotation(const std::string& run_id, long id);

 private:
  void Exec(const std::string& sql) const;
  std::filesystem::path runs_dir_;
  sqlite3* db_ = nullptr;
  mutable std::mutex mutex_;
};

std::string UtcNow();

// A run folder's own status file (status.json: status, message, updated_at), written
// atomically; and read back (nullopt without one, or when it is not such a file).
void WriteRunStatus(const std::filesystem::path& run_dir, const std::string& status, const std::string& message = "");
struct FolderStatus {
  std::string status, message;
};
std::optional<FolderStatus> ReadRunStatus(const std::filesystem::path& run_dir);

}  // namespace pipeslam
