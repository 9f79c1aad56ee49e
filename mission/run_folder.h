// A run folder (the public contract of ../DESIGN.md): files are written atomically and listed
// in manifest.json with their kind and size, plus world, seed, parameters and versions.
// Files may be written and registered from several threads.
#pragma once

#include <filesystem>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace pipeslam {

class RunFolder {
 public:
  // Refuses a folder that already holds files unless overwrite is set (nothing is deleted).
  RunFolder(std::filesystem::path root, bool overwrite);

  const std::filesystem::path& Root() const { return root_; }
  std::filesystem::path Path(const std::string& relative) const { return root_ / relative; }
  void WriteText(const std::string& relative, const std::string& kind, const std::string& text);
  // Registers a file some other writer produced (it must exist).
  void Register(const std::string& relative, const std::string& kind);
  // Deletes the registered files whose path starts with `prefix` and drops them from the list.
  void RemoveRegistered(const std::string& prefix);
  void WriteManifest(const nlohmann::json& run_info);
  // A new run in this folder: an earlier run's report.json and manifest.json go first (a run
  // killed early must not leave the folder looking finished with the old seed's report beside
  // the new truth), then status.json says "running".
  void StartNewRun();
  // status.json: the folder's own record of how its run ended (running, finished, cancelled,
  // failed, interrupted), so that an index rebuilt from the folders knows it.
  void WriteStatus(const std::string& status, const std::string& message = "");
  // Registers the files an existing manifest.json lists (those still present) and returns the
  // manifest without its file list, so that a later command can add files and rewrite it.
  nlohmann::json ReadManifest();

 private:
  struct Entry {
    std::string path, kind;
  };
  std::filesystem::path root_;
  std::mutex mutex_;  // guards entries_
  std::vector<Entry> entries_;
};

}  // namespace pipeslam
