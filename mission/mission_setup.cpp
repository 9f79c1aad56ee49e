#include "mission_setup.h"

#include "world/world_loader.h"

namespace pipeslam {

std::unique_ptr<MissionSetup> MissionSetup::Create(const std::string& world_yaml,
                                                  const std::string& source_name,
                                                  const std::filesystem::path& out,
                                                  std::uint64_t seed, bool lidar, bool overwrite) {
  auto setup = std::make_unique<MissionSetup>();
  setup->world = LoadWorldText(world_yaml, source_name);
  setup->seed = seed;
  setup->quiet = true;
  setup->lidar = lidar;
  setup->folder = std::make_unique<RunFolder>(out, overwrite);
  setup->folder->StartNewRun();
  setup->world_yaml = world_yaml;
  setup->folder->WriteText("world.yaml", "world", setup->world_yaml);
  setup->geometry = std::make_unique<WorldGeometry>(WorldGeometry::Build(setup->world));
  return setup;
}

MissionRequest MissionSetup::Request(MissionKind kind, const std::string& label) const {
  MissionRequest request;
  request.world = &world;
  request.world_yaml = world_yaml;
  request.geometry = geometry.get();
  request.options.seed = seed;
  request.options.kind = kind;
  request.options.lidar = lidar;
  request.recording = folder->Path("recording/" + label + ".psrec");
  return request;
}

}  // namespace pipeslam
