// A CAD model as a world: the network extracted from its geometry, checked (the robots' size,
// the world loader) and written as world YAML that ray casts against the model itself. Used by
// `pipeslam import` and by the server's upload.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "cad/cad_mesh.h"

namespace pipeslam {

struct WorldTarget {
  std::string name;
  std::filesystem::path mesh_ref;  // the model's path as the world file names it
};

struct CadWorldImport {
  nlohmann::json summary;  // openings, junctions, bends, centreline, pipes with their profiles
  std::string yaml;        // the world, when a target was given
};

// Throws std::runtime_error("<file>: <what is wrong>") for a file that is no usable mesh, has
// no network, is narrower than the robots or gives no valid world.
CadWorldImport ImportCadWorld(const std::filesystem::path& file, const CadImportOptions& options,
                              const std::optional<WorldTarget>& target);

}  // namespace pipeslam
