// One `run`: both missions with the factor-graph estimator in the loop, the map, the ICP peer,
// report.json, the pictures and the manifest. Shared by `pipeslam run` and the web server's
// background workers, so both write the same run folder.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>

#include "mission_runner.h"

namespace pipeslam {

struct RunSpec {
  std::string world_yaml;     // the world file's text (with any plan applied)
  std::string world_source;   // names the world in messages
  std::filesystem::path out;
  std::uint64_t seed = 1;
  bool lidar = true;
  bool images = true;
  bool overwrite = false;
  // Replay the cooperative recording with the estimator as the paper has it (no wall factor,
  // the entry's fixes only) and with the exit fix (no wall factor): report.json "ablation".
  bool ablation = false;
  bool pcd =
      false;  // also write the map as map/cloud.pcd (PCL's format; cloud.ply is always written)
  // Keep the baseline's sweeps in its recording (for `bench map --mission baseline`); by default
  // they serve its map only and are dropped once it is built.
  bool keep_sweeps = false;
  // Keep the surface mesh's PLY tiles (map/mesh/) once the pictures have written the same
  // surface as the GLB tiles (tiles/); by default it is kept once, as the GLBs. A run without
  // pictures always keeps the PLY tiles: they are its only copy.
  bool mesh_ply = false;
  nlohmann::json parameters = nlohmann::json::object();  // recorded in the manifest
};

struct RunHooks {
  // Mission label ("cooperative", "baseline"), fraction along the route, mission time.
  std::function<void(const std::string&, double, double)> progress;
  // Live state about every 10 s of mission time; false cancels the run.
  std::function<bool(const std::string&, const MissionSnapshot&)> observer;
  // A live map frame was written (path relative to the run folder).
  std::function<void(const std::string&)> live_frame;
  std::function<void(const std::string&)> phase;  // "baseline", "rendering", ... for the UI
};

struct RunOutcome {
  nlohmann::json report;
  bool completed = false;  // both missions reached the exit
  bool cancelled = false;
};

// Throws std::runtime_error for bad input (world, folder) before anything is written.
RunOutcome ExecuteRun(const RunSpec& spec, const RunHooks& hooks);

}  // namespace pipeslam
