// What `simulate` and `run` share: the world (loaded before any folder is made, so a bad
// world file leaves nothing behind), the run folder with the world file copied in, the
// derived geometry, and the request for one mission with its recording in the folder.
#pragma once

#include <memory>
#include <string>

#include "mission_runner.h"
#include "run_folder.h"

namespace pipeslam {

struct MissionSetup {
  World world;
  std::string world_yaml;
  std::uint64_t seed = 1;
  bool quiet = false;
  bool lidar = true;
  std::unique_ptr<RunFolder> folder;
  std::unique_ptr<WorldGeometry> geometry;

  // world_yaml: the world file's text (as planned); source_name names it in messages.
  static std::unique_ptr<MissionSetup> Create(const std::string& world_yaml,
                                              const std::string& source_name,
                                              const std::filesystem::path& out, std::uint64_t seed,
                                              bool lidar, bool overwrite);
  // Records to recording/<label>.psrec in the folder.
  MissionRequest Request(MissionKind kind, const std::string& label) const;
};

}  // namespace pipeslam
