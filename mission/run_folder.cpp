#include "run_folder.h"

#include <fstream>
#include <stdexcept>

#include "core/atomic_file.h"
#include "run_store.h"
#include "version.h"

namespace pipeslam {

RunFolder::RunFolder(std::filesystem::path root, bool overwrite) : root_(std::move(root)) {
  std::error_code ec;
  if (std::filesystem::exists(root_, ec)) {
    if (!std::filesystem::is_directory(root_, ec)) {
      throw std::runtime_error(root_.string() + ": exists and is not a folder");
    }
    bool empty = true;  // status.json alone (a queued server run's) counts as empty
    for (const auto& e : std::filesystem::directory_iterator(root_, ec)) empty = empty && e.path().filename() == "status.json";
    if (!empty && !overwrite) {
      throw std::runtime_error(root_.string() +
                               ": folder is not empty; choose a new --out or pass --force to "
                               "overwrite the files a run writes");
    }
  }
  std::filesystem::create_directories(root_, ec);
  if (ec) throw std::runtime_error(root_.string() + ": cannot create folder: " + ec.message());
}

void RunFolder::StartNewRun() {
  std::error_code ec;
  for (const char* stale : {"report.json", "manifest.json"}) std::filesystem::remove(Path(stale), ec);
  RemoveDeadWritersFiles(root_);
  WriteStatus("running");
}

void RunFolder::WriteStatus(const std::string& status, const std::string& message) {
  WriteRunStatus(root_, status, message);
}

void RunFolder::WriteText(const std::string& relative, const std::string& kind,
                          const std::string& text) {
  WriteFileAtomically(Path(relative), text);
  Register(relative, kind);
}

void RunFolder::Register(const std::string& relative, const std::string& kind) {
  if (!std::filesystem::exists(Path(relative))) {
    throw std::logic_error("run folder: registered file missing: " + relative);
  }
  const std::lock_guard<std::mutex> lock(mutex_);
  for (auto& e : entries_) {
    if (e.path == relative) {
      e.kind = kind;
      return;
    }
  }
  entries_.push_back({relative, kind});
}

void RunFolder::RemoveRegistered(const std::string& prefix) {
  const std::lock_guard<std::mutex> lock(mutex_);
  std::vector<Entry> kept;
  for (const auto& e : entries_) {
    if (e.path.rfind(prefix, 0) != 0) {
      kept.push_back(e);
      continue;
    }
    std::error_code ec;
    std::filesystem::remove(Path(e.path), ec);
    if (ec) throw std::runtime_error(Path(e.path).string() + ": cannot remove: " + ec.message());
  }
  entries_ = std::move(kept);
}

void RunFolder::WriteManifest(const nlohmann::json& run_info) {
  nlohmann::json m = run_info;
  m["format"] = "pipeslam-run/1";
  m["pipeslam_version"] = kPipeslamVersion;
  nlohmann::json files = nlohmann::json::array();
  const std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& e : entries_) {
    files.push_back({{"path", e.path},
                     {"kind", e.kind},
                     {"bytes", std::filesystem::file_size(Path(e.path))}});
  }
  m["files"] = files;
  WriteFileAtomically(Path("manifest.json"), m.dump(2) + "\n");
}

nlohmann::json RunFolder::ReadManifest() {
  const std::filesystem::path path = Path("manifest.json");
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path.string() + ": cannot open (not a finished run folder?)");
  nlohmann::json m;
  try {
    m = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(path.string() + ": " + e.what());
  }
  if (!m.is_object() || !m.contains("files") || !m["files"].is_array()) {
    throw std::runtime_error(path.string() + ": no file list");
  }
  for (const auto& f : m["files"]) {
    if (!f.is_object() || !f.contains("path") || !f.contains("kind")) continue;
    const std::string relative = f["path"].get<std::string>();
    if (std::filesystem::exists(Path(relative))) Register(relative, f["kind"].get<std::string>());
  }
  m.erase("files");
  return m;
}

}  // namespace pipeslam
